// PTRS (PoissonSample.h) for PBVR_LANES passes of one cell at once: each pass's first attempt in
// vector lanes, expression by expression as SamplePoissonPtrsWith; the few lanes it rejects are
// redrawn by the scalar sampler from the start of the same stream, so every count is the scalar's.
// OpenCL only.
#ifndef PBVR_POISSON_LANES_H
#define PBVR_POISSON_LANES_H
#include "CandidateLanes.h"
#include "PoissonSample.h"

typedef PBVR_LANE_TYPE(double) doubleL;
#define convert_doubleL PBVR_LANE_TYPE(convert_double)

PBVR_FN doubleL LogFactorialLanes(doubleL k) {  // LogFactorial per lane
  doubleL x = k + 1.0, r = 1.0 / x, r2 = r * r;
  return (x - 0.5) * log(x) - x + 0.91893853320467274178 +
         r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (1.0 / 1680.0))));
}

#define PBVR_PTRS_LANES_MAX_MEAN 1e9  // counts fit an int lane with a wide margin

// Lane k: the count PTRS accepts at its first attempt on the stream RngStart(seed, firstPass + k,
// cellId, 0, PBVR_TAG_COUNT), or -1 where that attempt is rejected (means below
// PBVR_PTRS_LANES_MAX_MEAN).
PBVR_FN intL PtrsFirstAttemptLanes(const PtrsParams* q, uint seed, uint firstPass, ulong cellId) {
  uintL key[2] = {(uintL)(seed), (uintL)(firstPass) + as_uintL(PBVR_LANE_INDEX)};
  uintL ctr[4] = {(uintL)((uint)(cellId & 0xFFFFFFFFul)), (uintL)((uint)(cellId >> 32)), (uintL)(0u),
                  (uintL)(PBVR_TAG_COUNT << 24)};
  UniformBlockLanes u = RngBlockLanes(key, ctr);  // RngUniform's first two draws: words 0 and 1
  doubleL U = convert_doubleL(u.u[0]) - 0.5, V = convert_doubleL(u.u[1]);
  doubleL us = 0.5 - fabs(U);
  doubleL k = floor((2.0 * q->a / us + q->b) * U + q->lambda + 0.43);
  longL quick = (us >= 0.07) & (V <= q->vr);
  longL tested = ~((k < 0.0) | ((us < 0.013) & (V > us)));
  longL below = log(V) + q->logInvalpha - log(q->a / (us * us) + q->b) <=
                -q->lambda + k * q->loglam - LogFactorialLanes(k);
  intL ok = convert_intL(quick | (tested & below));
  return select((intL)(-1), convert_intL(clamp(k, -1.0, 2147483647.0)), ok);
}

#endif
