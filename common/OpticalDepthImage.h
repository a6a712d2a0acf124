// The per-pixel optical depth that render.opacity "rays" integrates (node/opacity/ProjectedOpacity.h)
// and the compositor reads (compositor/OpacityCorrection.h, PassAverager's error estimate): one
// fixed-point sum per pixel, and the pass coverage probability it gives.
#pragma once
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

// Per-pixel sums of Lambda in fixed point (kFixedBits fractional bits): every cell's share is
// rounded on its own, so the sums are exact and the same for any split of the cells over ranks or
// threads. Row 0 is the top, as in the image.
struct OpticalDepthImage {
  static constexpr int kFixedBits = 32;
  int width = 0, height = 0;
  std::vector<uint64_t> sum;
  static double LambdaOf(uint64_t fixed) { return double(fixed) * (1.0 / 4294967296.0); }
  // The probability that a pass covers a pixel of optical depth lambda: alpha = 1 - exp(-Lambda).
  static double OpacityOf(double lambda) { return -std::expm1(-lambda); }
  double Lambda(size_t pixel) const { return LambdaOf(sum[pixel]); }
};

}  // namespace pbvr
