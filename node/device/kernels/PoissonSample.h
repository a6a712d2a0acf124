// Poisson variates: inversion for small means, Hormann's PTRS transformed rejection otherwise.
#ifndef PBVR_POISSON_SAMPLE_H
#define PBVR_POISSON_SAMPLE_H
#include "PoissonTail.h"
#include "Random.h"

// Inversion of the tail: N > m iff 2^64 - 1 - W < Q(m) 2^64 for a 64-bit uniform W (PoissonTail.h),
// so every count has Q's float probability, at any mean below 10.
PBVR_FN pbvr_u32 SamplePoissonSmall(float lambda, RngStream* rng) {
  return PoissonTailCount(lambda, ~RngUniform64(rng));  // ~W is uniform on [0, 2^64) as W is
}

// PTRS's constants for one mean (a cell draws many counts of the same mean: one per pass).
typedef struct {
  double lambda, loglam, a, b, invalpha, vr, logInvalpha;
} PtrsParams;

PBVR_FN PtrsParams PtrsStart(double lambda) {
  PtrsParams q;
  double slam = sqrt(lambda);
  q.lambda = lambda; q.loglam = log(lambda);
  q.b = 0.931 + 2.53 * slam; q.a = -0.059 + 0.02483 * q.b;
  q.invalpha = 1.1239 + 1.1328 / (q.b - 3.4); q.vr = 0.9277 - 3.6224 / (q.b - 2.0);
  q.logInvalpha = log(q.invalpha);
  return q;
}

// log k! for k >= 10 by Stirling's series (error below 1e-12; Hormann's PTRS uses the same).
PBVR_FN double LogFactorial(double k) {
  double x = k + 1.0, r = 1.0 / x, r2 = r * r;
  return (x - 0.5) * log(x) - x + 0.91893853320467274178 +
         r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (1.0 / 1680.0))));
}

PBVR_NOINLINE pbvr_u32 SamplePoissonPtrsWith(const PtrsParams* q, RngStream* rng) {
  double lambda = q->lambda, a = q->a, b = q->b;
  for (int attempt = 0; attempt < 1000; ++attempt) {
    double U = (double)RngUniform(rng) - 0.5, V = (double)RngUniform(rng);
    double us = 0.5 - fabs(U);
    double k = floor((2.0 * a / us + b) * U + lambda + 0.43);
    if (us >= 0.07 && V <= q->vr) return (pbvr_u32)k;
    if (k < 0.0 || (us < 0.013 && V > us)) continue;
    if (log(V) + q->logInvalpha - log(a / (us * us) + b) <= -lambda + k * q->loglam - LogFactorial(k))
      return (pbvr_u32)k;
  }
  return (pbvr_u32)(lambda + 0.5);
}

PBVR_FN pbvr_u32 SamplePoissonPtrs(double lambda, RngStream* rng) {
  PtrsParams q = PtrsStart(lambda);
  return SamplePoissonPtrsWith(&q, rng);
}

// Poisson(lambda); lambda <= 0 or NaN gives 0.
PBVR_FN pbvr_u32 SamplePoisson(double lambda, RngStream* rng) {
  if (!(lambda > 0.0)) return 0u;
  return lambda < 10.0 ? SamplePoissonSmall((float)lambda, rng) : SamplePoissonPtrs(lambda, rng);
}

#endif
