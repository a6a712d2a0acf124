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
#ifndef PBVR_PASS_SAMPLING_H
#define PBVR_PASS_SAMPLING_H
#include "Random.h"

#define PBVR_PASS_BLOCK 64  // a power of two
#define PBVR_PASS_BLOCK_BITS 6
#define PBVR_TAG_BLOCK_COUNT 3u
#define PBVR_TAG_CHILD_COUNT 4u
#define PBVR_MAX_SMALL_COUNT 64u  // inversion cap, as in SamplePoissonSmall

// Running Poisson CDF F(m) = P(N <= m) in float (means below 10, as SamplePoissonSmall).
typedef struct {
  float lambda, p, F;
  pbvr_u32 m;
} PoissonCdf;

PBVR_FN PoissonCdf PoissonCdfStart(float lambda) {
  PoissonCdf c;
  c.lambda = lambda; c.p = exp(-lambda); c.F = c.p; c.m = 0u;
  return c;
}

PBVR_FN void PoissonCdfAdvance(PoissonCdf* c) {
  c->m += 1u;
  c->p *= c->lambda / (float)c->m;
  c->F += c->p;
}

// Bit reversal of g in PBVR_PASS_BLOCK_BITS bits: the grid slot of pass g (and the pass of slot r).
// A table: it runs once per candidate.
PBVR_TABLE pbvr_u8 kBitReversed6[PBVR_PASS_BLOCK] = {
    0, 32, 16, 48, 8, 40, 24, 56, 4, 36, 20, 52, 12, 44, 28, 60, 2, 34, 18, 50, 10, 42, 26, 58, 6, 38, 22, 54,
    14, 46, 30, 62, 1, 33, 17, 49, 9, 41, 25, 57, 5, 37, 21, 53, 13, 45, 29, 61, 3, 35, 19, 51, 11, 43, 27, 59,
    7, 39, 23, 55, 15, 47, 31, 63};

PBVR_FN int PassSlot(int g) { return kBitReversed6[g]; }

// Stratified: grid slots r in [0, B) with frac(s + r/B) > F, i.e. count > m for F = F(m), in two
// ranges; slot r belongs to pass PassSlot(r).
typedef struct {
  int lo0, hi0, lo1, hi1;
} PassRanges;

// floor(x) for |x| < 2^31 (the pass grid's arguments lie in [-64, 128]) in a few instructions; the
// device library's floor, exact for every float, costs a dozen (once per candidate index).
PBVR_FN float FloorSmall(float x) {
  float t = (float)(int)x;  // truncated toward zero
  return t > x ? t - 1.0f : t;
}

PBVR_FN int PassClamp(float x) { return x <= 0.0f ? 0 : (x >= (float)PBVR_PASS_BLOCK ? PBVR_PASS_BLOCK : (int)x); }

PBVR_FN PassRanges StratifiedPassesAbove(float F, float s) {
  const float B = (float)PBVR_PASS_BLOCK;
  PassRanges r;
  int wrap = PassClamp(ceil(B * (1.0f - s)));  // first g with s + g/B >= 1
  r.lo0 = PassClamp(FloorSmall(B * (F - s)) + 1.0f);
  r.hi0 = wrap;
  r.lo1 = PassClamp(FloorSmall(B * (1.0f + F - s)) + 1.0f);
  if (r.lo1 < wrap) r.lo1 = wrap;
  r.hi1 = PBVR_PASS_BLOCK;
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

// Stratified, mean below 1/B per pass: the block's grid values are f + j/B (f = s mod 1/B), so no
// pass has a candidate unless the top one, f + (B-1)/B, exceeds F(0) = exp(-lambda) >= 1 - lambda.
// 0 only when no pass can have one (margin 1e-5 over float rounding); needs no exp.
PBVR_FN int StratifiedBlockMayEmit(float lambda, float s) {
  const float B = (float)PBVR_PASS_BLOCK;
  if (!(lambda < 1.0f / B)) return 1;
  float f = s - floor(s * B) / B;
  return f + (B - 1.0f) / B >= 1.0f - lambda - 1e-5f;
}

// Independent: the next pass g (from g0) with count >= 1 and its count; g = PBVR_PASS_BLOCK at the end.
typedef struct {
  RngStream rng;
  float lambda, q0;  // q0 = P(N = 0)
  int g;
  pbvr_u32 count;
} PassGaps;

PBVR_FN void PassGapsNext(PassGaps* it, int g0) {
  float gap = floor(-log(RngUniform(&it->rng)) / it->lambda);  // zero passes before the next: geometric
  it->g = gap >= (float)(PBVR_PASS_BLOCK - g0) ? PBVR_PASS_BLOCK : g0 + (int)gap;
  if (it->g >= PBVR_PASS_BLOCK) return;
  float u = it->q0 + RngUniform(&it->rng) * (1.0f - it->q0);  // N given N >= 1, by inversion
  PoissonCdf c = PoissonCdfStart(it->lambda);
  while (u > c.F && c.m < PBVR_MAX_SMALL_COUNT) PoissonCdfAdvance(&c);
  it->count = c.m > 0u ? c.m : 1u;
}

PBVR_FN PassGaps PassGapsStart(pbvr_u32 seed, pbvr_u32 block, pbvr_u64 cellId, float lambda) {
  PassGaps it;
  it.rng = RngStart(seed, block, cellId, 0u, PBVR_TAG_BLOCK_COUNT);
  it.lambda = lambda; it.q0 = exp(-lambda);
  it.count = 0u;
  PassGapsNext(&it, 0);
  return it;
}

#endif
