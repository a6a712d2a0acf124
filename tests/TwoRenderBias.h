// The squared bias of a noisy render against a reference, from two renders with independent seeds,
// and the noise of one render measured by their difference: statistics whose distribution follows
// from the noise model, for tests that used to hold E (eq. 17) to a fixed multiple of an estimate.
//
// For a pixel value i (one of RGB, 0-1 scale), two independent renders a_i, b_i of the same scene
// and the reference r_i: a_i - r_i = beta_i + n_i, b_i - r_i = beta_i + m_i with n_i, m_i independent,
// zero-mean noise of the same variance sigma_i^2 (beta_i: the render's bias plus the reference's
// own error). Then, exactly and without assuming normal noise,
//   E[(a_i - r_i)(b_i - r_i)] = beta_i^2,   E[(a_i - b_i)^2 / 2] = sigma_i^2,
// so, summed as eq. 17 sums (over RGB, divided by the pixel count P, 0-255 scale),
//   bias2  = 255^2 / P sum_p sum_c (a - r)(b - r)  estimates  B^2 = 255^2 / P sum beta^2,
//   noise2 = 255^2 / P sum_p sum_c (a - b)^2 / 2   estimates  the E^2 of one render against its mean.
// Each is a mean over P per-pixel terms (RGB summed) that are independent to first order (a
// Poisson process of particles is independent over the disjoint pixel footprints; stratified pass
// sampling correlates them only weakly, as the slab tests also assume), so its standard error is
// the terms' spread over sqrt(P) and a z bound holds at the stated rate by the central limit
// theorem over the pixels.
#pragma once
#include <cmath>
#include <stdexcept>
#include <vector>

#include "tests/RenderHarness.h"

namespace pbvr::test {

struct TwoRenderStats {
  double bias2 = 0, bias2Se = 0;    // estimate of B^2 and its standard error (0-255 scale, E^2 units)
  double noise2 = 0, noise2Se = 0;  // estimate of one render's noise E^2 and its standard error
  size_t pixels = 0;
};

inline TwoRenderStats CompareTwoRenders(const Image& a, const Image& b, const Image& ref) {
  if (a.width != b.width || a.height != b.height || a.width != ref.width || a.height != ref.height)
    throw std::invalid_argument("CompareTwoRenders: image sizes differ");
  const size_t P = size_t(a.width) * a.height;
  std::vector<double> cross(P), diff(P);
  for (size_t p = 0; p < P; ++p) {
    double c = 0, d = 0;
    for (int ch = 0; ch < 3; ++ch) {
      const double va = 255.0 * a.px[p * a.channels + ch], vb = 255.0 * b.px[p * b.channels + ch],
                   vr = 255.0 * ref.px[p * ref.channels + ch];
      c += (va - vr) * (vb - vr);
      d += 0.5 * (va - vb) * (va - vb);
    }
    cross[p] = c;
    diff[p] = d;
  }
  const MeanSe sc = Summarize(cross), sd = Summarize(diff);
  TwoRenderStats s;
  s.bias2 = sc.mean;
  s.bias2Se = sc.se;
  s.noise2 = sd.mean;
  s.noise2Se = sd.se;
  s.pixels = P;
  return s;
}

// E (eq. 17, 0-255 scale) between two images, as `pbvr compare` computes it.
inline double E17(const Image& a, const Image& b) {
  const size_t P = size_t(a.width) * a.height;
  double sum = 0;
  for (size_t p = 0; p < P; ++p)
    for (int ch = 0; ch < 3; ++ch) {
      const double d = 255.0 * (a.px[p * a.channels + ch] - b.px[p * b.channels + ch]);
      sum += d * d;
    }
  return std::sqrt(sum / double(P));
}

}  // namespace pbvr::test
