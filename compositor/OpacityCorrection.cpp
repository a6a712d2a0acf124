#include "compositor/OpacityCorrection.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "pbvr/Error.hpp"

namespace pbvr {

void CorrectOpacity(AveragedImage& image, const OpticalDepthImage& depth, const std::array<double, 3>& background) {
  if (image.width != depth.width || image.height != depth.height)
    throw UsageError("opacity correction: the optical-depth image's size differs from the frame's");
  const int W = image.width, H = image.height;
  const size_t n = size_t(W) * H;
  // Per pixel: the covered passes' colour sum over all passes, A C^ (RGB), and A.
  std::vector<float> covered(4 * n);
  for (size_t i = 0; i < n; ++i) {
    const float* px = &image.rgba[4 * i];
    const double a = px[3];
    for (int k = 0; k < 3; ++k) covered[4 * i + k] = a > 0 ? float(px[k] - (1.0 - a) * background[k]) : 0.0f;
    covered[4 * i + 3] = float(a);
  }
  for (size_t i = 0; i < n; ++i) {
    const double lambda = depth.Lambda(i);
    if (!(lambda > 0)) continue;
    const double alpha = OpticalDepthImage::OpacityOf(lambda);
    double colour[3] = {0, 0, 0}, weight = covered[4 * i + 3];
    for (int k = 0; k < 3; ++k) colour[k] = covered[4 * i + k];
    // Not covered by any pass: the pooled colour of the covered pixels nearest to it.
    const int x = int(i % size_t(W)), y = int(i / size_t(W));
    for (int r = 1; !(weight > 0) && r <= kNeighbourhood; r *= 2) {
      for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
        for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) {
          const float* c = &covered[4 * (size_t(yy) * W + xx)];
          for (int k = 0; k < 3; ++k) colour[k] += c[k];
          weight += c[3];
        }
    }
    if (!(weight > 0)) continue;  // no colour known near it: the background
    float* px = &image.rgba[4 * i];
    for (int k = 0; k < 3; ++k) px[k] = float(alpha * (colour[k] / weight) + (1.0 - alpha) * background[k]);
    px[3] = float(alpha);
  }
}

}  // namespace pbvr
