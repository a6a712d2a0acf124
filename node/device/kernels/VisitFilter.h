// Which cell visits of a batch can have candidates, PBVR_LANES visits at a time, before any cell is
// loaded. Stratified counts in 1 to PBVR_FILTER_BLOCKS blocks of passes (the test per block;
// PassSampling.h): pass g has a candidate iff its
// grid value frac(s + rev(g)/B) lies in the top Q(0) = 1 - exp(-lambda) of [0, 1), so a visit with
// no slot above exp(-lambda) has none (on real meshes most visits of small cells,
// docs/performance.md). Conservative: exp(-lambda) is taken from below (lambda and exp in float
// lanes, a 1e-5 relative and a 2^-20 absolute margin, s to float from the 64-bit S), so a visit is
// dropped only where StratifiedBlock's exact integer test finds no slot either. S is exact: the
// Philox words StratifiedBlock would draw, handed on.
// OpenCL only.
#ifndef PBVR_VISIT_FILTER_H
#define PBVR_VISIT_FILTER_H
#include "CandidateLanes.h"
#include "PassSampling.h"

#define PBVR_FILTER_MARGIN 1e-5f
#define PBVR_FILTER_MAX_MEAN 9.99f  // means from 10 take PTRS counts (LargeMeanBlock): always visited
#define PBVR_FILTER_BLOCKS 4        // batches of up to 4 blocks are filtered (their uniforms ride in a float4)

// PassClamp and FloorSmall per lane.
PBVR_FN intL PassClampLanes(floatL x) { return convert_intL(fmin(fmax(x, 0.0f), (float)PBVR_PASS_BLOCK)); }
PBVR_FN floatL FloorSmallLanes(floatL x) {
  floatL t = convert_floatL(convert_intL(x));
  return select(t, t - 1.0f, t > x);
}

// SlotBits per lane: bits [lo, hi) (0 <= lo, hi <= 64).
PBVR_FN ulongL SlotBitsLanes(intL lo, intL hi) {
  ulongL l = convert_ulongL(lo), h = convert_ulongL(hi);
  ulongL below = select(((ulongL)(1ul) << h) - 1ul, (ulongL)(~0ul), convert_longL(hi) >= 64l);
  return select(below & ~(((ulongL)(1ul) << l) - 1ul), (ulongL)(0ul), convert_longL(lo) >= convert_longL(hi));
}

// RngUniform64 of RngStart(seed, key[1], cell, 0, tag) per lane (words 0 and 1 of its first block).
PBVR_FN ulongL RngUniform64Lanes(const uintL key[2], const uintL ctr[4]) {
  ulongL c[4];
  #pragma unroll
  for (int i = 0; i < 4; ++i) c[i] = convert_ulongL(ctr[i]);
  Philox4x32Lanes(c, convert_ulongL(key[0]), convert_ulongL(key[1]));
  return ((c[0] & 0xFFFFFFFFul) << 32) | (c[1] & 0xFFFFFFFFul);
}

// -1 in the lanes whose visit may have a candidate in the block's slots `slots`: mean lambda per
// pass, stratification uniform S / 2^64. s = its top 24 bits, exact in float: at most 2^-24 below
// S / 2^64, and s + r/B passes 1 exactly where S + r 2^58 passes 2^64 (the wrap slot is exact);
// the absolute margin 2^-20 covers the 2^-24 and the float rounding of F - s.
PBVR_FN intL StratifiedVisitsMayEmit(floatL lambda, ulongL S, ulong slots) {
  const float B = (float)PBVR_PASS_BLOCK;
  floatL s = convert_floatL(convert_uintL(S >> 40)) * (1.0f / 16777216.0f);
  floatL F = exp(-lambda) * (1.0f - PBVR_FILTER_MARGIN) - 0x1p-20f;  // < 1 - Q(0) of PoissonTailStart
  intL wrap = PassClampLanes(ceil(B * (1.0f - s)));  // first slot whose grid value passes 1
  intL lo0 = PassClampLanes(FloorSmallLanes(B * (F - s)) + 1.0f);
  intL lo1 = max(PassClampLanes(FloorSmallLanes(B * (1.0f + F - s)) + 1.0f), wrap);
  ulongL bits = (SlotBitsLanes(lo0, wrap) | SlotBitsLanes(lo1, (intL)(PBVR_PASS_BLOCK))) & slots;
  intL some = convert_intL(convert_longL(bits != 0ul));  // -1 or 0
  return some | ~(lambda < PBVR_FILTER_MAX_MEAN) | isnan(lambda);
}

#endif
