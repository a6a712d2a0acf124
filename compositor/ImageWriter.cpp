#include "compositor/ImageWriter.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <OpenImageIO/imagebuf.h>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

std::string Extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

template <typename T>
std::vector<T> Quantize(const AveragedImage& img, double maxValue) {
  std::vector<T> out(size_t(img.width) * img.height * 3);
  for (size_t i = 0; i < out.size() / 3; ++i)
    for (int c = 0; c < 3; ++c) {
      double v = std::clamp(double(img.rgba[4 * i + c]), 0.0, 1.0);
      out[3 * i + c] = T(std::lround(v * maxValue));
    }
  return out;
}

}  // namespace

void CheckImagePath(const std::string& path) {
  const std::string ext = Extension(path);
  if (ext != ".png" && ext != ".tif" && ext != ".tiff" && ext != ".exr")
    throw UsageError(path + ": unsupported image format '" + ext + "' (use .png, .exr or .tif)");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw UsageError(path + ": no such directory '" + dir.string() + "'");
}

void WriteImage(const AveragedImage& img, const std::string& path) {
  const std::string ext = Extension(path);
  OIIO::ImageSpec spec;
  bool ok = false;
  if (ext == ".png") {
    auto px = Quantize<uint8_t>(img, 255.0);
    spec = OIIO::ImageSpec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
    // A preview: fast deflate (higher levels take longer), no row filters (PBVR's pixel noise
    // defeats them: without them the file is smaller and written faster; docs/performance.md).
    spec.attribute("png:compressionLevel", 1);
    spec.attribute("png:filter", 8);  // PNG_FILTER_NONE
    ok = OIIO::ImageBuf(spec, px.data()).write(path);
  } else if (ext == ".tif" || ext == ".tiff") {
    auto px = Quantize<uint16_t>(img, 65535.0);
    spec = OIIO::ImageSpec(img.width, img.height, 3, OIIO::TypeDesc::UINT16);
    ok = OIIO::ImageBuf(spec, px.data()).write(path);
  } else if (ext == ".exr") {
    spec = OIIO::ImageSpec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
    spec.attribute("DateTime", "");   // no timestamp: the same render gives the same bytes
    std::vector<float> px = img.rgba;
    ok = OIIO::ImageBuf(spec, px.data()).write(path, OIIO::TypeDesc::FLOAT);
  } else {
    CheckImagePath(path);
  }
  if (!ok) throw UsageError(path + ": cannot write image");
}

}  // namespace pbvr
