// The error estimate's sum over pixels (Compositor::EstimatedError) in parts that add over tiles and
// ranks. `known`: the pixels' own Var(pixel mean), summed over RGB (0-1 scale). With the optical
// depth (render.opacity "rays", PassAverager::UseOpticalDepth) a pixel with fewer than two covered
// passes has no variance of its own: it adds alpha^2 / max(h, 1) to `unpooled`, which takes the
// covered passes' variance pooled over the whole image, `squares` (their squared deviations from
// their pixel's covered mean, summed over RGB and the pixels with h >= 2) over `freedom` (the sum of
// h - 1). Summed over the ranks first, then Total(), the estimate does not depend on the rank count.
#pragma once
#include <cmath>
#include <cstddef>

namespace pbvr {

struct VarianceTerms {
  double known = 0, unpooled = 0, squares = 0, freedom = 0;
  // 3/4 (1/4 per channel, the most a colour in [0, 1] can have) where no pixel has two covered passes.
  double Pool() const { return freedom > 0 ? squares / freedom : 0.75; }
  double Total() const { return known + (unpooled > 0 ? unpooled * Pool() : 0.0); }
  VarianceTerms& operator+=(const VarianceTerms& o) {
    known += o.known, unpooled += o.unpooled, squares += o.squares, freedom += o.freedom;
    return *this;
  }
};

// Eq. 17's expected error (0-255) of `pixels` pixels whose Var(pixel mean) sum to `total`.
inline double ErrorOfVarianceSum(double total, size_t pixels) { return 255.0 * std::sqrt(total / double(pixels)); }

}  // namespace pbvr
