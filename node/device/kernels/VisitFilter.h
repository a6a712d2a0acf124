// Which cell visits of a batch can have candidates, PBVR_LANES visits at a time, before any cell is
// loaded. Stratified counts in 1 to PBVR_FILTER_BLOCKS blocks of passes (the test per block;
// PassSampling.h): pass g has a candidate iff its
// grid value frac(s + rev(g)/B) exceeds F(0) = exp(-lambda), so a visit with no slot above F(0) has
// none (on real meshes most visits of small cells, docs/performance.md). Conservative:
// F(0) is taken from below (lambda and exp in float lanes, a 1e-5 margin), and a smaller F only
// widens StratifiedPassesAbove's ranges, so a visit is dropped only where StratifiedBlock's first
// step finds no slot either. s is exact: the Philox word StratifiedBlock would draw, handed on.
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

// -1 in the lanes whose visit may have a candidate in the block's slots `slots`: mean lambda per
// pass, stratification uniform s.
PBVR_FN intL StratifiedVisitsMayEmit(floatL lambda, floatL s, ulong slots) {
  const float B = (float)PBVR_PASS_BLOCK;
  floatL F = exp(-lambda) * (1.0f - PBVR_FILTER_MARGIN);  // <= F(0) of PoissonCdfStart
  intL wrap = PassClampLanes(ceil(B * (1.0f - s)));     // as StratifiedPassesAbove
  intL lo0 = PassClampLanes(FloorSmallLanes(B * (F - s)) + 1.0f);
  intL lo1 = max(PassClampLanes(FloorSmallLanes(B * (1.0f + F - s)) + 1.0f), wrap);
  ulongL bits = (SlotBitsLanes(lo0, wrap) | SlotBitsLanes(lo1, (intL)(PBVR_PASS_BLOCK))) & slots;
  intL some = convert_intL(convert_longL(bits != 0ul));  // -1 or 0
  return some | ~(lambda < PBVR_FILTER_MAX_MEAN) | isnan(lambda);
}

#endif
