#include "compositor/ImageCompare.h"

#include <cmath>
#include <stdexcept>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "common/SafeOutput.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

OIIO::ImageBuf Load(const std::string& path) {
  OIIO::ImageBuf img(path);
  if (!img.read(0, 0, true, OIIO::TypeDesc::FLOAT))
    throw DataError(path + ": cannot read image: " + img.geterror());
  if (img.nchannels() < 3) throw DataError(path + ": needs at least 3 channels (RGB)");
  return img;
}

// A NaN or infinite value has no error to report (it would print as a perfect match).
void CheckFinite(double v, const std::string& path, int x, int y, int c) {
  if (!std::isfinite(v))
    throw DataError(path + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") channel " +
                    std::to_string(c) + " is " + (std::isnan(v) ? "NaN" : "infinite") + " (compare needs finite values)");
}

}  // namespace

ImageError CompareImages(const std::string& a, const std::string& b, const std::string& diffPath,
                         double diffScale) {
  OIIO::ImageBuf A = Load(a), B = Load(b);
  const OIIO::ROI ra = A.roi(), rb = B.roi();
  if (ra.width() != rb.width() || ra.height() != rb.height())
    throw std::invalid_argument(a + " and " + b + ": sizes differ (" + std::to_string(ra.width()) + "x" +
                                std::to_string(ra.height()) + " vs " + std::to_string(rb.width()) + "x" +
                                std::to_string(rb.height()) + ")");
  ImageError e;
  e.pixels = long(ra.width()) * ra.height();
  double sum = 0;
  for (int y = 0; y < ra.height(); ++y)
    for (int x = 0; x < ra.width(); ++x)
      for (int c = 0; c < 3; ++c) {
        const double va = A.getchannel(ra.xbegin + x, ra.ybegin + y, 0, c),
                     vb = B.getchannel(rb.xbegin + x, rb.ybegin + y, 0, c);
        CheckFinite(va, a, x, y, c);
        CheckFinite(vb, b, x, y, c);
        const double d = 255.0 * (va - vb);
        sum += d * d;
        e.maxError = std::max(e.maxError, std::fabs(d));
      }
  e.e17 = std::sqrt(sum / double(e.pixels));  // eq. 17
  const double mse = sum / (3.0 * double(e.pixels));
  e.psnr = mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : INFINITY;
  if (!diffPath.empty()) {
    OIIO::ImageBuf d = OIIO::ImageBufAlgo::absdiff(A, B, OIIO::ROI(ra.xbegin, ra.xend, ra.ybegin, ra.yend, 0, 1, 0, 3));
    d = OIIO::ImageBufAlgo::mul(d, float(diffScale));
    const std::string why = WriteReplacing(diffPath, [&](const std::string& temp) -> std::string {
      if (d.write(temp)) return "";
      const std::string error = d.geterror();
      return error.empty() ? "write failed" : error.substr(0, error.find('\n'));
    });
    if (!why.empty()) throw UsageError(diffPath + ": cannot write image: " + why);
  }
  return e;
}

}  // namespace pbvr
