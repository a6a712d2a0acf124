#include "compositor/ImageWriter.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>

#include "common/SafeOutput.h"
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

// Writes `img` to `path` (a new file) as `ext`, or with `memory` into it (`path` then only names
// the format); "" or why it failed.
std::string WriteAs(const AveragedImage& img, const std::string& ext, const std::string& path,
                    OIIO::Filesystem::IOProxy* memory = nullptr) {
  const auto write = [&](OIIO::ImageSpec spec, void* px, OIIO::TypeDesc as) -> std::string {
    OIIO::ImageBuf buf(spec, px);
    if (memory) buf.set_write_ioproxy(memory);
    if (buf.write(path, as)) return "";
    const std::string why = buf.geterror();
    return why.empty() ? "write failed" : why.substr(0, why.find('\n'));
  };
  if (ext == ".png") {
    auto px = Quantize<uint8_t>(img, 255.0);
    OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
    // A preview: fast deflate (higher levels take longer), no row filters (PBVR's pixel noise
    // defeats them: without them the file is smaller and written faster; docs/performance.md).
    spec.attribute("png:compressionLevel", 1);
    spec.attribute("png:filter", 8);  // PNG_FILTER_NONE
    return write(spec, px.data(), OIIO::TypeUnknown);
  }
  if (ext == ".tif" || ext == ".tiff") {
    auto px = Quantize<uint16_t>(img, 65535.0);
    return write(OIIO::ImageSpec(img.width, img.height, 3, OIIO::TypeDesc::UINT16), px.data(), OIIO::TypeUnknown);
  }
  if (ext == ".jpg") {
    auto px = Quantize<uint8_t>(img, 255.0);
    OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("Compression", "jpeg:90");
    return write(spec, px.data(), OIIO::TypeUnknown);
  }
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);  // .exr (CheckImagePath)
  spec.attribute("DateTime", "");   // no timestamp: the same render gives the same bytes
  std::vector<float> px = img.rgba;
  return write(spec, px.data(), OIIO::TypeDesc::FLOAT);
}

}  // namespace

void CheckImagePath(const std::string& path) {
  const std::string ext = Extension(path);
  if (ext != ".png" && ext != ".tif" && ext != ".tiff" && ext != ".exr")
    throw UsageError(path + ": unsupported image format '" + ext + "' (use .png, .exr or .tif)");
  if (const std::string problem = OutputPathProblem(path); !problem.empty()) throw UsageError(path + ": " + problem);
}

// Through a temporary file renamed into place: a failed write leaves the old file as it was.
void WriteImage(const AveragedImage& img, const std::string& path) {
  CheckImagePath(path);
  const std::string ext = Extension(path);
  const std::string why = WriteReplacing(path, [&](const std::string& temp) { return WriteAs(img, ext, temp); });
  if (!why.empty()) throw UsageError(path + ": cannot write image: " + why);
}

std::string EncodeImage(const AveragedImage& img, const std::string& format) {
  if (format != "png" && format != "jpg" && format != "exr")
    throw UsageError("format: '" + format + "' is not one of png, exr, jpg");
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput memory(bytes);
  const std::string why = WriteAs(img, "." + format, "image." + format, &memory);
  if (!why.empty()) throw InternalError("encoding the image as " + format + ": " + why);
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace pbvr
