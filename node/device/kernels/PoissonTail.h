// The survival function Q(m) = P(N > m) of N ~ Poisson(lambda), m = 0, 1, ..., as a running sum in
// float, for counts drawn by comparing a 64-bit uniform with Q(m) * 2^64 (PassSampling.h,
// PoissonSample.h). Q(0) = -expm1(-lambda) keeps its relative precision at any mean: 1 - F(0) from
// the CDF F(0) = exp(-lambda) rounds to 0 in float below lambda = 2^-25 and to a multiple of 2^-24
// above, which lost 6-20 % of the particles of cells with means near 1e-6 per pass. Q(m >= 1) comes
// from Q(m-1) - P(N = m), bounded by the next term's geometric series (below): its absolute error
// stays within a few float ulps of Q(0) and does not accumulate into the higher tail.
#ifndef PBVR_POISSON_TAIL_H
#define PBVR_POISSON_TAIL_H
#include "Portable.h"

typedef struct {
  float lambda, p, Q;  // p = P(N = m), Q = P(N > m)
  pbvr_u32 m;
} PoissonTail;

PBVR_FN PoissonTail PoissonTailStart(float lambda) {
  PoissonTail c;
  c.lambda = lambda; c.p = exp(-lambda); c.Q = -expm1(-lambda); c.m = 0u;
  return c;
}

PBVR_FN void PoissonTailAdvance(PoissonTail* c) {
  c->m += 1u;
  c->p *= c->lambda / (float)c->m;
  c->Q = fmax(c->Q - c->p, 0.0f);  // never increases: the sets {N > m} only shrink
  // Q(m) = P(N = m+1) (1 + r + r lambda/(m+3) + ...) <= P(N = m+1) / (1 - r), r = lambda/(m+2): the
  // bound (tight where Q(m) is far below Q(0)) keeps the difference's rounding residue (a few ulps
  // of Q(0)) from lingering on as a false tail into every higher m.
  float k = (float)(c->m + 2u);
  if (c->lambda < k) c->Q = fmin(c->Q, c->p * c->lambda / (float)(c->m + 1u) * k / (k - c->lambda));
}

// Q * 2^64 as an integer: exact for Q >= 2^-40 (a float of 2^24 or more is an integer), and a
// 64-bit uniform W gives P(W < TailMeasure(Q)) = TailMeasure(Q) / 2^64. Q < 1 for means below 10.
PBVR_FN pbvr_u64 TailMeasure(float Q) { return (pbvr_u64)(Q * 0x1p64f); }

// The count N with P(N > m) = TailMeasure(Q(m)) / 2^64 for d uniform on [0, 2^64): N > m iff
// d < TailMeasure(Q(m)) (inversion of the tail; means below 10, capped at 64).
PBVR_FN pbvr_u32 PoissonTailCount(float lambda, pbvr_u64 d) {
  PoissonTail c = PoissonTailStart(lambda);
  while (d < TailMeasure(c.Q) && c.m < 64u) PoissonTailAdvance(&c);
  return c.m;
}

#endif
