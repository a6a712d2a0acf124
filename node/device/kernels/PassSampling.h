// Which passes of a block of PBVR_PASS_BLOCK passes give a cell its m-th candidate, in work
// proportional to the candidates rather than to the passes. Every pass's count is exactly
// Poisson(lambda) in both schemes, so each pass stays an unbiased PBVR image:
// - independent: counts of different passes are independent (passes with a candidate form a
//   Bernoulli process, enumerated by geometric gaps; the count given >= 1 by inversion);
// - stratified: pass g's count is the Poisson inverse CDF of u_g = frac(s + rev(g)/B) with one
//   uniform s per cell and block and rev the bit reversal of g, so the counts of the block's first
//   2^k passes (any k) sit on an evenly spaced grid: stratified across passes (lower variance of
//   their average). Positions stay independent per pass and candidate: a shared low-discrepancy
//   sequence across passes would move all of a cell's particles rigidly together, correlating the
//   passes' coverage.
// Both compare 64-bit uniforms with the tail Q(m) = P(N > m) (PoissonTail.h), so the probability
// of each count is Q's float value exactly, down to means of 1e-12 per pass and below: s is a 64-bit
// fixed-point number S / 2^64 and the grid values are S + rev(g) 2^58 mod 2^64, in integers.
#ifndef PBVR_PASS_SAMPLING_H
#define PBVR_PASS_SAMPLING_H
#include "PoissonTail.h"
#include "Random.h"

#define PBVR_PASS_BLOCK 64  // a power of two
#define PBVR_PASS_BLOCK_BITS 6
#define PBVR_TAG_BLOCK_COUNT 3u
#define PBVR_TAG_CHILD_COUNT 4u
#define PBVR_MAX_SMALL_COUNT 64u  // inversion cap, as in SamplePoissonSmall
#define PBVR_GOLDEN_64 0x9E3779B97F4A7C15ul  // 2^64 / golden ratio: a child's S turns by it from block to block
#define PBVR_S_CHILD 1  // CellPasses: S given per child (rotated per block)
#define PBVR_S_GIVEN 2  // CellPasses: S given per block (the visit filter's)

// Bit reversal of g in PBVR_PASS_BLOCK_BITS bits: the grid slot of pass g (and the pass of slot r).
// A table: it runs once per candidate.
PBVR_TABLE pbvr_u8 kBitReversed6[PBVR_PASS_BLOCK] = {
    0, 32, 16, 48, 8, 40, 24, 56, 4, 36, 20, 52, 12, 44, 28, 60, 2, 34, 18, 50, 10, 42, 26, 58, 6, 38, 22, 54,
    14, 46, 30, 62, 1, 33, 17, 49, 9, 41, 25, 57, 5, 37, 21, 53, 13, 45, 29, 61, 3, 35, 19, 51, 11, 43, 27, 59,
    7, 39, 23, 55, 15, 47, 31, 63};

PBVR_FN int PassSlot(int g) { return kBitReversed6[g]; }

// Stratified: grid slots r in [0, B) with count > m, in two ranges; slot r belongs to pass PassSlot(r).
typedef struct {
  int lo0, hi0, lo1, hi1;
} PassRanges;

// The slots whose grid value U_r = S + r 2^58 (mod 2^64) lies in the top n / 2^64 of [0, 1), i.e.
// U_r >= T = 2^64 - n: count > m for n = TailMeasure(Q(m)). Slots [0, wrap) do not wrap around
// 2^64 and hold U_r >= T from ceil((T - S) / 2^58) on where T > S; slots [wrap, B) hold U_r - 2^64
// and reach T only where T < S, from ceil((2^64 + T - S) / 2^58) on. Both bounds are d / 2^58 + 1
// for d = T - S - 1 mod 2^64.
PBVR_FN PassRanges StratifiedPassesAbove(pbvr_u64 n, pbvr_u64 S) {
  PassRanges r;
  r.hi0 = (int)(~S >> 58) + 1;  // wrap = ceil((2^64 - S) / 2^58)
  r.hi1 = PBVR_PASS_BLOCK;
  pbvr_u64 T = (pbvr_u64)0 - n;
  int first = (int)((T - S - 1u) >> 58) + 1;
  r.lo0 = n == 0u ? r.hi0 : (T > S ? min(first, r.hi0) : 0);
  r.lo1 = n == 0u || T >= S ? PBVR_PASS_BLOCK : max(first, r.hi0);
  return r;
}

PBVR_FN int PassRangesEmpty(PassRanges r) { return r.lo0 >= r.hi0 && r.lo1 >= r.hi1; }

// Bit r set for the slots r in [lo, hi) (0 <= lo, hi <= 64).
PBVR_FN pbvr_u64 SlotBits(int lo, int hi) {
  if (lo >= hi) return 0u;
  pbvr_u64 below = hi >= 64 ? ~(pbvr_u64)0 : (((pbvr_u64)1 << hi) - 1u);
  return below & ~((((pbvr_u64)1) << lo) - 1u);
}

// The slots of passes [w0, w1) of a block: a batch covering part of a block enumerates only these.
PBVR_FN pbvr_u64 PassSlotMask(int w0, int w1) {
  pbvr_u64 m = 0u;
  for (int g = w0; g < w1; ++g) m |= (pbvr_u64)1 << PassSlot(g);
  return m;
}

// Index of the lowest set bit of x != 0 (clang's builtin where the OpenCL compiler is clang, as
// PoCL's: one instruction; OpenCL 1.2 has no ctz).
PBVR_FN int LowestBit(pbvr_u64 x) {
#if !defined(__OPENCL_VERSION__) || defined(PBVR_CLANG_BUILTINS)
  return __builtin_ctzll(x);
#else
  return 63 - (int)clz(x & (0u - x));
#endif
}

// Stratified, mean below 1/B per pass: the block's grid values are S mod 2^58 + j 2^58, so no pass
// has a candidate unless the top one, U = S mod 2^58 + 63 2^58, reaches 2^64 - TailMeasure(Q(0)),
// i.e. 2^64 - 1 - U < TailMeasure(Q(0)) <= lambda 2^64 (Q(0) <= lambda, with room for expm1's
// rounding). 0 only when no pass can have one; needs no exp.
PBVR_FN int StratifiedBlockMayEmit(float lambda, pbvr_u64 S) {
  const float B = (float)PBVR_PASS_BLOCK;
  if (!(lambda < 1.0f / B)) return 1;
  pbvr_u64 belowTop = ~S & ((((pbvr_u64)1) << 58) - 1u);  // 2^64 - 1 - U
  return belowTop <= (pbvr_u64)(lambda * 1.000001f * 0x1p64f);
}

// Whether some S in [S0, S0 + 2^32) may emit (a subdivided child's S with its high word drawn, the
// low word not yet): belowTop falls as S grows within a stretch of 2^58, so its least value is at
// the top unless the range holds some k 2^58 - 1 (belowTop 0: a candidate whenever lambda > 0).
PBVR_FN int StratifiedBlockMayEmitHigh(float lambda, pbvr_u64 S0) {
  const pbvr_u64 below58 = (((pbvr_u64)1) << 58) - 1u;
  pbvr_u64 top = S0 + 0xFFFFFFFFu;
  if ((top & below58) < (S0 & below58)) return 1;
  return StratifiedBlockMayEmit(lambda, top);
}

// -log(u) of the 64-bit uniform u = (W + 1/2) / 2^64 to float precision, near u = 1 too (where the
// gaps of tiny means come from): -log1p(-(1 - u)) with 1 - u formed in integers.
PBVR_FN float NegLogUniform64(pbvr_u64 W) {
  if (W >> 63) return -log1p(-((float)(~W) + 0.5f) * 0x1p-64f);
  return -log(((float)W + 0.5f) * 0x1p-64f);
}

// Independent: the next pass g (from g0) with count >= 1 and its count; g = PBVR_PASS_BLOCK at the end.
typedef struct {
  RngStream rng;
  float lambda, q1;  // q1 = P(N >= 1)
  int g;
  pbvr_u32 count;
} PassGaps;

PBVR_FN void PassGapsNext(PassGaps* it, int g0) {
  float gap = floor(NegLogUniform64(RngUniform64(&it->rng)) / it->lambda);  // zero passes before the next: geometric
  it->g = gap >= (float)(PBVR_PASS_BLOCK - g0) ? PBVR_PASS_BLOCK : g0 + (int)gap;
  if (it->g >= PBVR_PASS_BLOCK) return;
  float u = RngUniform(&it->rng) * it->q1;  // N given N >= 1: N > m iff u < Q(m)
  PoissonTail c = PoissonTailStart(it->lambda);
  PoissonTailAdvance(&c);
  while (u < c.Q && c.m < PBVR_MAX_SMALL_COUNT) PoissonTailAdvance(&c);
  it->count = c.m;
}

PBVR_FN PassGaps PassGapsStart(pbvr_u32 seed, pbvr_u32 block, pbvr_u64 cellId, float lambda) {
  PassGaps it;
  it.rng = RngStart(seed, block, cellId, 0u, PBVR_TAG_BLOCK_COUNT);
  it.lambda = lambda; it.q1 = -expm1(-lambda);
  it.count = 0u;
  PassGapsNext(&it, 0);
  return it;
}

#endif
