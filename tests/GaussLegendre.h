// An n-point Gauss-Legendre rule on [0, 1], its nodes by Newton's method on P_n (written here,
// independent of pbvr's own quadrature rules): exact for polynomials of degree 2n - 1.
#pragma once
#include <cmath>
#include <vector>

namespace pbvr::test {

struct GaussRule {
  std::vector<double> x, w;  // nodes in (0, 1) and their weights (summing to 1)
};

inline GaussRule GaussLegendre01(int n) {
  GaussRule r;
  r.x.resize(size_t(n));
  r.w.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    double t = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = t;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * t * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (t * p1 - p0) / (t * t - 1);
      const double step = p1 / dp;
      t -= step;
      if (std::fabs(step) < 1e-16) break;
    }
    r.x[size_t(i)] = 0.5 * (1 - t);
    r.w[size_t(i)] = 1.0 / ((1 - t * t) * dp * dp);  // = 2 / ((1 - t^2) P'^2) / 2
  }
  return r;
}

}  // namespace pbvr::test
