// PBVR_LANES (8 or 16; ClDevice picks) candidates of one cell side by side in OpenCL vector lanes
// (floatL): the same arithmetic, expression by expression, as the scalar RngBlock,
// SampleUniformTetrahedron, ProjectPoint, SplatPixel, HardCoreWeight, Quantize10 and DepthKey, so
// each lane gives the scalar code's bytes, at either width. PoCL does not vectorize across work
// items for this kernel; within one work item these lanes become SIMD.
// OpenCL only (the host keeps the scalar forms).
#ifndef PBVR_CANDIDATE_LANES_H
#define PBVR_CANDIDATE_LANES_H
#include "Portable.h"
#include "PassSequence.h"
#include "Random.h"
#include "TransferLookup.h"
#include "ViewParams.h"

#ifndef PBVR_LANES
#define PBVR_LANES 8
#endif
#if PBVR_LANES == 16
#define PBVR_LANE_TYPE(t) t##16
#define PBVR_LANE_INDEX (intL)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)
#elif PBVR_LANES == 8
#define PBVR_LANE_TYPE(t) t##8
#define PBVR_LANE_INDEX (intL)(0, 1, 2, 3, 4, 5, 6, 7)
#else
#error "PBVR_LANES must be 8 or 16"
#endif
typedef PBVR_LANE_TYPE(float) floatL;
typedef PBVR_LANE_TYPE(int) intL;
typedef PBVR_LANE_TYPE(uint) uintL;
typedef PBVR_LANE_TYPE(long) longL;
typedef PBVR_LANE_TYPE(ulong) ulongL;
#define vloadL PBVR_LANE_TYPE(vload)
#define vstoreL PBVR_LANE_TYPE(vstore)
#define as_intL PBVR_LANE_TYPE(as_int)
#define as_uintL PBVR_LANE_TYPE(as_uint)
#define as_floatL PBVR_LANE_TYPE(as_float)
#define convert_floatL PBVR_LANE_TYPE(convert_float)
#define convert_intL PBVR_LANE_TYPE(convert_int)
#define convert_uintL PBVR_LANE_TYPE(convert_uint)
#define convert_longL PBVR_LANE_TYPE(convert_long)
#define convert_ulongL PBVR_LANE_TYPE(convert_ulong)

// Reductions over the lanes, by halves.
#if PBVR_LANES == 16
#define PBVR_TO_EIGHT(f, v) f((v).lo, (v).hi)
#else
#define PBVR_TO_EIGHT(f, v) (v)
#endif
PBVR_FN int8 AddInt8(int8 a, int8 b) { return a + b; }
PBVR_FN uint MaxOfLanes(uintL v) {
  uint8 a = PBVR_TO_EIGHT(max, v);
  uint4 b = max(a.lo, a.hi);
  uint2 c = max(b.lo, b.hi);
  return max(c.x, c.y);
}
PBVR_FN uint MinOfLanes(uintL v) { return ~MaxOfLanes(~v); }  // ~ reverses the unsigned order
// any() and all() of a lane mask by halves, without branches (PoCL tests OpenCL's lane by lane).
PBVR_FN int8 OrInt8(int8 a, int8 b) { return a | b; }
PBVR_FN int8 AndInt8(int8 a, int8 b) { return a & b; }
PBVR_FN int AnyLanes(intL m) {
  int8 a = PBVR_TO_EIGHT(OrInt8, m);
  int4 b = a.lo | a.hi;
  int2 c = b.lo | b.hi;
  return (c.x | c.y) < 0;
}
PBVR_FN int AllLanes(intL m) {
  int8 a = PBVR_TO_EIGHT(AndInt8, m);
  int4 b = a.lo & a.hi;
  int2 c = b.lo & b.hi;
  return (c.x & c.y) < 0;
}
PBVR_FN int SumOfLanes(intL v) {
  int8 a = PBVR_TO_EIGHT(AddInt8, v);
  int4 b = a.lo + a.hi;
  int2 c = b.lo + b.hi;
  return c.x + c.y;
}

// Lane k of the result is x's lane idx[k] (0 <= idx < PBVR_LANES): one vpermd where the compiler
// is clang on x86 with AVX-512 (16 lanes) or AVX2 (8); else OpenCL's shuffle, which PoCL expands
// element by element. Floats permute as their bits.
#if defined(PBVR_CLANG_BUILTINS) && PBVR_LANES == 16 && defined(__AVX512F__)
typedef int PbvrPermI __attribute__((__vector_size__(64)));
#define PBVR_PERMUTE_I __builtin_ia32_permvarsi512
#elif defined(PBVR_CLANG_BUILTINS) && PBVR_LANES == 8 && defined(__AVX2__)
typedef int PbvrPermI __attribute__((__vector_size__(32)));
#define PBVR_PERMUTE_I __builtin_ia32_permvarsi256
#endif
PBVR_FN intL PermuteIntLanes(intL x, intL idx) {
#ifdef PBVR_PERMUTE_I
  PbvrPermI xv, iv, r;
  __builtin_memcpy(&xv, &x, sizeof xv);
  __builtin_memcpy(&iv, &idx, sizeof iv);
  r = PBVR_PERMUTE_I(xv, iv);
  intL out;
  __builtin_memcpy(&out, &r, sizeof out);
  return out;
#else
  return shuffle(x, as_uintL(idx));
#endif
}
PBVR_FN floatL PermuteLanes(floatL x, intL idx) { return as_floatL(PermuteIntLanes(as_intL(x), idx)); }

// Philox4x32-10 (Random123's philox4x32, Salmon et al. 2011) on PBVR_LANES streams: each 32-bit word
// rides in the low half of a 64-bit lane, so each of a round's two multiplies is one 32x32->64
// product per lane. The high halves collect garbage that no multiply and no output reads.
PBVR_FN void Philox4x32Lanes(ulongL c[4], ulongL k0, ulongL k1) {
  #pragma unroll
  for (int r = 0; r < 10; ++r) {
    if (r > 0) { k0 += 0x9E3779B9ul; k1 += 0xBB67AE85ul; }  // the Weyl key schedule
    ulongL p0 = (c[0] & 0xFFFFFFFFul) * 0xD2511F53ul, p1 = (c[2] & 0xFFFFFFFFul) * 0xCD9E8D57ul;
    ulongL n0 = (p1 >> 32) ^ c[1] ^ k0, n2 = (p0 >> 32) ^ c[3] ^ k1;
    c[0] = n0; c[1] = p1; c[2] = n2; c[3] = p0;
  }
}

typedef struct {  // RngBlock's uniforms and dithers, lane by lane
  floatL u[4], dither[3];
} UniformBlockLanes;

// RngBlock's uniforms and dithers of four words per lane.
PBVR_FN UniformBlockLanes UniformsOfWordsLanes(const uintL w[4]) {
  UniformBlockLanes r;
  #pragma unroll
  for (int i = 0; i < 4; ++i) r.u[i] = (convert_floatL(w[i] >> 8u) + 0.5f) * (1.0f / 16777216.0f);
  #pragma unroll
  for (int i = 0; i < 3; ++i) r.dither[i] = (convert_floatL(w[i] & 0xFFu) + 0.5f) * (1.0f / 256.0f);
  return r;
}

// The four words of one Philox block per lane.
PBVR_FN void RngWordsLanes(const uintL key[2], const uintL ctr[4], uintL w[4]) {
  ulongL c[4];
  #pragma unroll
  for (int i = 0; i < 4; ++i) c[i] = convert_ulongL(ctr[i]);
  Philox4x32Lanes(c, convert_ulongL(key[0]), convert_ulongL(key[1]));
  #pragma unroll
  for (int i = 0; i < 4; ++i) w[i] = convert_uintL(c[i]);
}

// RngBlock on PBVR_LANES streams, keys key[0..1] and counters ctr[0..3] (stream k's word i in lane k of ctr[i]).
PBVR_FN UniformBlockLanes RngBlockLanes(const uintL key[2], const uintL ctr[4]) {
  uintL w[4];
  RngWordsLanes(key, ctr, w);
  return UniformsOfWordsLanes(w);
}

// SobolWord (PassSequence.h) of dimensions 2-5 at index G per lane, XORed into w. The words are
// linear in G's bits (XOR), so where a permute looks up PBVR_LANES entries in one instruction
// (PBVR_PERMUTE_I) they are looked up by groups of log2(PBVR_LANES) bits of G in SobolGroups's
// tables (one permute per group and dimension); elsewhere one step per bit of the lanes' largest G.
#ifdef PBVR_PERMUTE_I
#define PBVR_SOBOL_GROUP_BITS (PBVR_LANES == 16 ? 4 : 3)
#define PBVR_SOBOL_GROUPS ((32 + PBVR_SOBOL_GROUP_BITS - 1) / PBVR_SOBOL_GROUP_BITS)
typedef struct {
  uint t[4][PBVR_SOBOL_GROUPS][PBVR_LANES];  // entry v of group k: the XOR of the directions of v's bits
} SobolGroups;

// The groups that indices up to maxG have (the lanes' G never exceed it).
PBVR_FN void SobolGroupsFill(SobolGroups* s, uint maxG) {
  for (uint top = maxG, k = 0; top; top >>= PBVR_SOBOL_GROUP_BITS, ++k)
    for (int d = 0; d < 4; ++d) {
      uintL t = (uintL)(0u);
      #pragma unroll
      for (int b = 0; b < PBVR_SOBOL_GROUP_BITS; ++b) {
        uint j = k * PBVR_SOBOL_GROUP_BITS + (uint)b;
        if (j < 32u) t ^= select((uintL)(0u), (uintL)(kSobolDirections[d][j]), ((PBVR_LANE_INDEX >> b) & 1) != 0);
      }
      vstoreL(t, 0, s->t[d][k]);
    }
}

PBVR_FN void XorSobolWordsLanes(uintL G, uintL w[4], const SobolGroups* s) {
  for (uint top = MaxOfLanes(G), k = 0; top; top >>= PBVR_SOBOL_GROUP_BITS, G >>= PBVR_SOBOL_GROUP_BITS, ++k) {
    intL v = as_intL(G & (uint)(PBVR_LANES - 1));
    #pragma unroll
    for (int d = 0; d < 4; ++d) w[d] ^= as_uintL(PermuteIntLanes(as_intL(vloadL(0, s->t[d][k])), v));
  }
}
#else
typedef struct {
  int unused;
} SobolGroups;

PBVR_FN void SobolGroupsFill(SobolGroups* s, uint maxG) { s->unused = (int)maxG; }

PBVR_FN void XorSobolWordsLanes(uintL G, uintL w[4], const SobolGroups* s) {
  int j = 0;
  for (uint top = MaxOfLanes(G); top; top >>= 1u, G >>= 1u, ++j) {
    uintL bit = (uintL)(0u) - (G & 1u);
    #pragma unroll
    for (int d = 0; d < 4; ++d) w[d] ^= bit & kSobolDirections[d][j];
  }
}
#endif

typedef struct {
  floatL sx, sy, depth, weight;
  intL valid;  // -1 (true) or 0
} ProjectionLanes;

// SampleUniformTetrahedron per lane: barycentric b0..b3 from uniforms (s, t, u).
PBVR_FN void SampleUniformTetrahedronLanes(floatL s, floatL t, floatL u, floatL b[4]) {
  intL fold = s + t > 1.0f;
  s = select(s, 1.0f - s, fold);
  t = select(t, 1.0f - t, fold);
  intL second = t + u > 1.0f;
  intL third = ~second & (s + t + u > 1.0f);
  floatL u1 = select(select(u, s + t + u - 1.0f, third), 1.0f - s - t, second);
  floatL t1 = select(t, 1.0f - u, second);
  floatL s1 = select(s, 1.0f - t - u, third);
  b[1] = s1; b[2] = t1; b[3] = u1; b[0] = 1.0f - s1 - t1 - u1;
}

// ProjectPoint per lane.
PBVR_FN ProjectionLanes ProjectPointLanes(__constant const ViewParams* vp, floatL x0, floatL x1, floatL x2) {
  ProjectionLanes p;
  floatL v0 = x0 - vp->eye[0], v1 = x1 - vp->eye[1], v2 = x2 - vp->eye[2];
  floatL z = v0 * vp->dir[0] + v1 * vp->dir[1] + v2 * vp->dir[2];
  floatL a = v0 * vp->right[0] + v1 * vp->right[1] + v2 * vp->right[2];
  floatL b = v0 * vp->up[0] + v1 * vp->up[1] + v2 * vp->up[2];
  p.depth = z;
  if (vp->perspective) {
    p.valid = z >= vp->nearZ;
    floatL inv = select((floatL)(0.0f), 1.0f / z, p.valid);
    p.sx = vp->halfW + a * vp->pixelScale * inv;
    p.sy = vp->halfH - b * vp->pixelScale * inv;
    p.weight = sqrt(v0 * v0 + v1 * v1 + v2 * v2) * inv * inv * inv;
  } else {
    p.valid = (intL)(-1);
    p.sx = vp->halfW + a * vp->pixelScale;
    p.sy = vp->halfH - b * vp->pixelScale;
    p.weight = (floatL)(1.0f);
  }
  return p;
}

// SplatPixel per lane: the pixel index, or -1 outside the image.
PBVR_FN intL SplatPixelLanes(__constant const ViewParams* vp, ProjectionLanes p) {
  intL inside = p.valid & (p.sx >= 0.0f) & (p.sy >= 0.0f) & (p.sx < (float)vp->width) & (p.sy < (float)vp->height);
  intL px = min(convert_intL(p.sx), vp->width - 1), py = min(convert_intL(p.sy), vp->height - 1);
  return select((intL)(-1), py * vp->width + px, inside);
}

PBVR_FN floatL HardCoreWeightLanes(__constant const ViewParams* vp, floatL depth) {
  floatL side = vp->perspective ? depth / vp->pixelScale : (floatL)(1.0f / vp->pixelScale);
  return 1.0f / (side * side * side * vp->pixelScale * vp->pixelScale);
}

PBVR_FN uintL Quantize10Lanes(floatL c, floatL u) {
  floatL q = floor(c * 1023.0f + u);
  return convert_uintL(fmin(fmax(q, 0.0f), 1023.0f));
}

PBVR_FN uintL DepthKeyLanes(floatL z) {
  uintL b = as_uintL(z);
  return select(b | 0x80000000u, ~b, (b & 0x80000000u) != 0u);
}

// p[i] per lane.
PBVR_FN floatL GatherLanes(const __global float* p, intL i) {
  int ik[PBVR_LANES];
  float r[PBVR_LANES];
  vstoreL(i, 0, ik);
  #pragma unroll
  for (int k = 0; k < PBVR_LANES; ++k) r[k] = p[ik[k]];
  return vloadL(0, r);
}

PBVR_FN intL GatherIntLanes(const __global int* p, intL i) {
  int ik[PBVR_LANES], r[PBVR_LANES];
  vstoreL(i, 0, ik);
  #pragma unroll
  for (int k = 0; k < PBVR_LANES; ++k) r[k] = p[ik[k]];
  return vloadL(0, r);
}

// FindSegmentIn per lane (the same index): the grid's count, or binary search.
PBVR_FN intL FindSegmentLanes(Breakpoints b, floatL s) {
  if (b.cells > 0) {
    floatL x = fmin(fmax((s - b.lo) * b.invH, 0.0f), (float)(b.cells - 1));  // GridCell; NaN: cell 0
    intL word = GatherIntLanes(b.grid, convert_intL(x));
    intL base = word & PBVR_GRID_BASE_MASK, m = as_intL(as_uintL(word) >> 24u), i = base;
    for (int t = 1, most = (int)MaxOfLanes(as_uintL(m)); t <= most; ++t)  // m >= 0; select: -1 is true
      i -= (t <= m) & (GatherLanes(b.xs, base + min(m, t)) <= s);
    return select(i, (intL)(0), isnan(s));
  }
  intL lo = (intL)(0), hi = (intL)(b.n - 1);
  for (intL open; AnyLanes(open = hi - lo > 1);) {
    intL mid = (lo + hi) >> 1;
    intL right = GatherLanes(b.xs, mid) <= s;
    lo = select(lo, mid, open & right);
    hi = select(hi, mid, open & ~right);
  }
  return lo;
}

// PiecewiseLinearAt per lane.
PBVR_FN floatL PiecewiseLinearAtLanes(Breakpoints b, const __global float* ys, int stride, int c, floatL s) {
  if (b.n == 1) return (floatL)(ys[c]);
  intL i = FindSegmentLanes(b, s);
  floatL x0 = GatherLanes(b.xs, i), h = GatherLanes(b.xs, i + 1) - x0;
  floatL w = select((floatL)(0.0f), (s - x0) / h, h > 0.0f);
  floatL y0 = GatherLanes(ys, stride * i + c), y1 = GatherLanes(ys, stride * (i + 1) + c);
  floatL y = y0 + w * (y1 - y0);
  y = select(y, (floatL)(ys[stride * (b.n - 1) + c]), s >= b.xs[b.n - 1]);
  return select(y, (floatL)(ys[c]), s <= b.xs[0]);
}

// PiecewiseLinearRGBAt per lane: one segment search for the three channels.
PBVR_FN void PiecewiseLinearRGBAtLanes(Breakpoints b, const __global float* rgb, floatL s, floatL out[3]) {
  int n = b.n;
  intL i = (intL)(0);
  floatL w = (floatL)(0.0f);
  if (n > 1) {
    intL top = s >= b.xs[n - 1], inside = ~top & (s > b.xs[0]);
    intL f = FindSegmentLanes(b, s);
    floatL x0 = GatherLanes(b.xs, f), h = GatherLanes(b.xs, f + 1) - x0;
    w = select((floatL)(0.0f), select((floatL)(0.0f), (s - x0) / h, h > 0.0f), inside);
    i = select(select(i, f, inside), (intL)(n - 1), top);
  }
  intL next = min(i + 1, n - 1);  // read only where w > 0
  #pragma unroll
  for (int c = 0; c < 3; ++c) {
    floatL a = GatherLanes(rgb, 3 * i + c);
    out[c] = select(a, a + w * (GatherLanes(rgb, 3 * next + c) - a), w > 0.0f);
  }
}

// A table segment per lane (TableSegment): a batch may hold several cells' candidates.
typedef struct {
  floatL x0, x1, lo, hi, y0[3], y1[3];
} SegmentLanes;

// A batch's cells sit in slots: slot s of a field is element s of an array of PBVR_LANES, and a
// lane takes its cell's slot by one permute per field.
// Segment g into slot s of the ten arrays f (x0, x1, lo, hi, y0[3], y1[3]).
PBVR_FN void StoreSegment(float f[10][PBVR_LANES], int s, const TableSegment* g) {
  f[0][s] = g->x0; f[1][s] = g->x1; f[2][s] = g->lo; f[3][s] = g->hi;
#pragma unroll
  for (int c = 0; c < 3; ++c) { f[4 + c][s] = g->y0[c]; f[7 + c][s] = g->y1[c]; }
}

// Slot field f in the lanes: broadcast of slot 0 (one cell), or lane k from slot slot[k].
PBVR_FN floatL SlotLanes(const float* f, int one, intL idx) {
  return one ? (floatL)(f[0]) : PermuteLanes(vloadL(0, f), idx);
}
PBVR_FN intL SlotIntLanes(const int* f, int one, intL idx) {
  return one ? (intL)(f[0]) : PermuteIntLanes(vloadL(0, f), idx);
}
PBVR_FN uintL SlotUintLanes(const uint* f, int one, intL idx) {
  return one ? (uintL)(f[0]) : as_uintL(PermuteIntLanes(as_intL(vloadL(0, f)), idx));
}

// The segments of the lanes' slots (StoreSegment's arrays).
PBVR_FN SegmentLanes SegmentSlotLanes(const float f[10][PBVR_LANES], int one, intL idx) {
  SegmentLanes g;
  g.x0 = SlotLanes(f[0], one, idx); g.x1 = SlotLanes(f[1], one, idx);
  g.lo = SlotLanes(f[2], one, idx); g.hi = SlotLanes(f[3], one, idx);
#pragma unroll
  for (int c = 0; c < 3; ++c) { g.y0[c] = SlotLanes(f[4 + c], one, idx); g.y1[c] = SlotLanes(f[7 + c], one, idx); }
  return g;
}

// A table pair per lane (TablePair), its slots as for segments: xa, xb, xc, lo, hi, ya, yb, yc.
typedef struct {
  floatL xa, xb, xc, lo, hi, ya, yb, yc;
} PairLanes;

PBVR_FN void StorePair(float f[8][PBVR_LANES], int s, const TablePair* p) {
  f[0][s] = p->xa; f[1][s] = p->xb; f[2][s] = p->xc; f[3][s] = p->lo;
  f[4][s] = p->hi; f[5][s] = p->ya; f[6][s] = p->yb; f[7][s] = p->yc;
}

PBVR_FN PairLanes PairSlotLanes(const float f[8][PBVR_LANES], int one, intL idx) {
  PairLanes p;
  p.xa = SlotLanes(f[0], one, idx); p.xb = SlotLanes(f[1], one, idx); p.xc = SlotLanes(f[2], one, idx);
  p.lo = SlotLanes(f[3], one, idx); p.hi = SlotLanes(f[4], one, idx);
  p.ya = SlotLanes(f[5], one, idx); p.yb = SlotLanes(f[6], one, idx); p.yc = SlotLanes(f[7], one, idx);
  return p;
}

// Which lanes' s lie inside their pair and strictly inside the table (TablePair).
PBVR_FN intL InPairLanes(const PairLanes* p, floatL s) {
  return (s >= p->xa) & (s < p->xc) & (s > p->lo) & (s < p->hi);
}

// PiecewiseLinearAt on the lanes inside p (InPairLanes): the lerp over the pair's segment holding s.
PBVR_FN floatL PairLerpLanes(const PairLanes* p, floatL s) {
  intL upper = s >= p->xb;
  floatL x0 = select(p->xa, p->xb, upper), x1 = select(p->xb, p->xc, upper);
  floatL y0 = select(p->ya, p->yb, upper), y1 = select(p->yb, p->yc, upper);
  floatL w = (s - x0) / (x1 - x0);
  return y0 + w * (y1 - y0);
}

// Which lanes' s lie inside their segment and strictly inside the table, where the lerp over the
// segment is the table lookup exactly (TableSegment).
PBVR_FN intL InSegmentLanes(const SegmentLanes* g, floatL s) {
  return (s >= g->x0) & (s < g->x1) & (s > g->lo) & (s < g->hi);
}

// The lanes' weights within their segments: (s - x0) / (x1 - x0), as the lookups compute them.
PBVR_FN floatL SegmentWeightLanes(const SegmentLanes* g, floatL s) {
  floatL h = g->x1 - g->x0;
  return (s - g->x0) / h;
}

// PiecewiseLinearRGBAt's channel c on the lanes inside g, at weights w = SegmentWeightLanes(g, s).
PBVR_FN floatL SegmentLerpRGBLanes(const SegmentLanes* g, floatL w, int c) {
  return select(g->y0[c], g->y0[c] + w * (g->y1[c] - g->y0[c]), w > 0.0f);
}

#endif
