// Poisson variates: inversion for small means, Hormann's PTRS transformed rejection otherwise.
#ifndef PBVR_POISSON_SAMPLE_H
#define PBVR_POISSON_SAMPLE_H
#include "Random.h"

// Inversion in float: the CDF of a mean below 10 is accurate to ~1e-6, far below the 2^-24 grain
// of the uniform.
PBVR_FN pbvr_u32 SamplePoissonSmall(float lambda, RngStream* rng) {
  float p = exp(-lambda), cdf = p, u = RngUniform(rng);
  pbvr_u32 k = 0;
  while (u > cdf && k < 64u) { k += 1u; p *= lambda / (float)k; cdf += p; }
  return k;
}

PBVR_NOINLINE pbvr_u32 SamplePoissonPtrs(double lambda, RngStream* rng) {
  double slam = sqrt(lambda), loglam = log(lambda);
  double b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  double invalpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2.0);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    double U = (double)RngUniform(rng) - 0.5, V = (double)RngUniform(rng);
    double us = 0.5 - fabs(U);
    double k = floor((2.0 * a / us + b) * U + lambda + 0.43);
    if (us >= 0.07 && V <= vr) return (pbvr_u32)k;
    if (k < 0.0 || (us < 0.013 && V > us)) continue;
    if (log(V) + log(invalpha) - log(a / (us * us) + b) <= -lambda + k * loglam - lgamma(k + 1.0))
      return (pbvr_u32)k;
  }
  return (pbvr_u32)(lambda + 0.5);
}

// Poisson(lambda); lambda <= 0 or NaN gives 0.
PBVR_FN pbvr_u32 SamplePoisson(double lambda, RngStream* rng) {
  if (!(lambda > 0.0)) return 0u;
  return lambda < 10.0 ? SamplePoissonSmall((float)lambda, rng) : SamplePoissonPtrs(lambda, rng);
}

#endif
