// Eight candidates of one cell side by side in OpenCL vector lanes (float8): the same arithmetic,
// expression by expression, as the scalar RngBlock, SampleUniformTetrahedron, ProjectPoint,
// SplatPixel, HardCoreWeight, Quantize10 and DepthKey, so each lane gives the scalar code's bytes. PoCL does not
// vectorize across work items for this kernel; within one work item these lanes become SIMD.
// OpenCL only (the host keeps the scalar forms).
#ifndef PBVR_CANDIDATE_LANES_H
#define PBVR_CANDIDATE_LANES_H
#include "Portable.h"
#include "Random.h"
#include "TransferLookup.h"
#include "ViewParams.h"

#define PBVR_LANES 8

// Philox4x32-10 (Random123's philox4x32, Salmon et al. 2011) on eight streams: each 32-bit word
// rides in the low half of a 64-bit lane, so each of a round's two multiplies is one 32x32->64
// product per lane. The high halves collect garbage that no multiply and no output reads.
PBVR_FN void Philox4x32Lanes(ulong8 c[4], ulong8 k0, ulong8 k1) {
  #pragma unroll
  for (int r = 0; r < 10; ++r) {
    if (r > 0) { k0 += 0x9E3779B9ul; k1 += 0xBB67AE85ul; }  // the Weyl key schedule
    ulong8 p0 = (c[0] & 0xFFFFFFFFul) * 0xD2511F53ul, p1 = (c[2] & 0xFFFFFFFFul) * 0xCD9E8D57ul;
    ulong8 n0 = (p1 >> 32) ^ c[1] ^ k0, n2 = (p0 >> 32) ^ c[3] ^ k1;
    c[0] = n0; c[1] = p1; c[2] = n2; c[3] = p0;
  }
}

typedef struct {  // RngBlock's uniforms and dithers, lane by lane
  float8 u[4], dither[3];
} UniformLanes8;

// RngBlock on eight streams, keys key[0..1] and counters ctr[0..3] (word i of lane k: ctr[i].sk).
PBVR_FN UniformLanes8 RngBlockLanes(const uint8 key[2], const uint8 ctr[4]) {
  ulong8 c[4];
  #pragma unroll
  for (int i = 0; i < 4; ++i) c[i] = convert_ulong8(ctr[i]);
  Philox4x32Lanes(c, convert_ulong8(key[0]), convert_ulong8(key[1]));
  UniformLanes8 r;
  #pragma unroll
  for (int i = 0; i < 4; ++i) r.u[i] = (convert_float8(convert_uint8(c[i]) >> 8u) + 0.5f) * (1.0f / 16777216.0f);
  #pragma unroll
  for (int i = 0; i < 3; ++i) r.dither[i] = (convert_float8(convert_uint8(c[i]) & 0xFFu) + 0.5f) * (1.0f / 256.0f);
  return r;
}

typedef struct {
  float8 sx, sy, depth, weight;
  int8 valid;  // -1 (true) or 0
} Projection8;

// SampleUniformTetrahedron per lane: barycentric b0..b3 from uniforms (s, t, u).
PBVR_FN void SampleUniformTetrahedron8(float8 s, float8 t, float8 u, float8 b[4]) {
  int8 fold = s + t > 1.0f;
  s = select(s, 1.0f - s, fold);
  t = select(t, 1.0f - t, fold);
  int8 second = t + u > 1.0f;
  int8 third = ~second & (s + t + u > 1.0f);
  float8 u1 = select(select(u, s + t + u - 1.0f, third), 1.0f - s - t, second);
  float8 t1 = select(t, 1.0f - u, second);
  float8 s1 = select(s, 1.0f - t - u, third);
  b[1] = s1; b[2] = t1; b[3] = u1; b[0] = 1.0f - s1 - t1 - u1;
}

// ProjectPoint per lane.
PBVR_FN Projection8 ProjectPoint8(__constant const ViewParams* vp, float8 x0, float8 x1, float8 x2) {
  Projection8 p;
  float8 v0 = x0 - vp->eye[0], v1 = x1 - vp->eye[1], v2 = x2 - vp->eye[2];
  float8 z = v0 * vp->dir[0] + v1 * vp->dir[1] + v2 * vp->dir[2];
  float8 a = v0 * vp->right[0] + v1 * vp->right[1] + v2 * vp->right[2];
  float8 b = v0 * vp->up[0] + v1 * vp->up[1] + v2 * vp->up[2];
  p.depth = z;
  if (vp->perspective) {
    p.valid = z >= vp->nearZ;
    float8 inv = select((float8)(0.0f), 1.0f / z, p.valid);
    p.sx = vp->halfW + a * vp->pixelScale * inv;
    p.sy = vp->halfH - b * vp->pixelScale * inv;
    p.weight = sqrt(v0 * v0 + v1 * v1 + v2 * v2) * inv * inv * inv;
  } else {
    p.valid = (int8)(-1);
    p.sx = vp->halfW + a * vp->pixelScale;
    p.sy = vp->halfH - b * vp->pixelScale;
    p.weight = (float8)(1.0f);
  }
  return p;
}

// SplatPixel per lane: the pixel index, or -1 outside the image.
PBVR_FN int8 SplatPixel8(__constant const ViewParams* vp, Projection8 p) {
  int8 inside = p.valid & (p.sx >= 0.0f) & (p.sy >= 0.0f) & (p.sx < (float)vp->width) & (p.sy < (float)vp->height);
  int8 px = min(convert_int8(p.sx), vp->width - 1), py = min(convert_int8(p.sy), vp->height - 1);
  return select((int8)(-1), py * vp->width + px, inside);
}

PBVR_FN float8 HardCoreWeight8(__constant const ViewParams* vp, float8 depth) {
  float8 side = vp->perspective ? depth / vp->pixelScale : (float8)(1.0f / vp->pixelScale);
  return 1.0f / (side * side * side * vp->pixelScale * vp->pixelScale);
}

PBVR_FN uint8 Quantize10x8(float8 c, float8 u) {
  float8 q = floor(c * 1023.0f + u);
  return convert_uint8(fmin(fmax(q, 0.0f), 1023.0f));
}

PBVR_FN uint8 DepthKey8(float8 z) {
  uint8 b = as_uint8(z);
  return select(b | 0x80000000u, ~b, (b & 0x80000000u) != 0u);
}

// p[i] per lane.
PBVR_FN float8 Gather8(const __global float* p, int8 i) {
  int ik[PBVR_LANES];
  float r[PBVR_LANES];
  vstore8(i, 0, ik);
  #pragma unroll
  for (int k = 0; k < PBVR_LANES; ++k) r[k] = p[ik[k]];
  return vload8(0, r);
}

PBVR_FN int8 GatherInt8(const __global int* p, int8 i) {
  int ik[PBVR_LANES], r[PBVR_LANES];
  vstore8(i, 0, ik);
  #pragma unroll
  for (int k = 0; k < PBVR_LANES; ++k) r[k] = p[ik[k]];
  return vload8(0, r);
}

// FindSegmentIn per lane (the same index): the grid's count, or binary search.
PBVR_FN int8 FindSegment8(Breakpoints b, float8 s) {
  if (b.cells > 0) {
    float8 x = fmin(fmax((s - b.lo) * b.invH, 0.0f), (float)(b.cells - 1));  // GridCell; NaN: cell 0
    int8 word = GatherInt8(b.grid, convert_int8(x));
    int8 base = word & PBVR_GRID_BASE_MASK, m = as_int8(as_uint8(word) >> 24u), i = base;
    int4 m4 = max(m.lo, m.hi);
    int2 m2 = max(m4.lo, m4.hi);
    for (int t = 1, most = max(m2.x, m2.y); t <= most; ++t)  // select: -1 is true
      i -= (t <= m) & (Gather8(b.xs, base + min(m, t)) <= s);
    return select(i, (int8)(0), isnan(s));
  }
  int8 lo = (int8)(0), hi = (int8)(b.n - 1);
  for (int8 open; any(open = hi - lo > 1);) {
    int8 mid = (lo + hi) >> 1;
    int8 right = Gather8(b.xs, mid) <= s;
    lo = select(lo, mid, open & right);
    hi = select(hi, mid, open & ~right);
  }
  return lo;
}

// PiecewiseLinearAt per lane.
PBVR_FN float8 PiecewiseLinearAt8(Breakpoints b, const __global float* ys, int stride, int c, float8 s) {
  if (b.n == 1) return (float8)(ys[c]);
  int8 i = FindSegment8(b, s);
  float8 x0 = Gather8(b.xs, i), h = Gather8(b.xs, i + 1) - x0;
  float8 w = select((float8)(0.0f), (s - x0) / h, h > 0.0f);
  float8 y0 = Gather8(ys, stride * i + c), y1 = Gather8(ys, stride * (i + 1) + c);
  float8 y = y0 + w * (y1 - y0);
  y = select(y, (float8)(ys[stride * (b.n - 1) + c]), s >= b.xs[b.n - 1]);
  return select(y, (float8)(ys[c]), s <= b.xs[0]);
}

// PiecewiseLinearRGBAt per lane: one segment search for the three channels.
PBVR_FN void PiecewiseLinearRGBAt8(Breakpoints b, const __global float* rgb, float8 s, float8 out[3]) {
  int n = b.n;
  int8 i = (int8)(0);
  float8 w = (float8)(0.0f);
  if (n > 1) {
    int8 top = s >= b.xs[n - 1], inside = ~top & (s > b.xs[0]);
    int8 f = FindSegment8(b, s);
    float8 x0 = Gather8(b.xs, f), h = Gather8(b.xs, f + 1) - x0;
    w = select((float8)(0.0f), select((float8)(0.0f), (s - x0) / h, h > 0.0f), inside);
    i = select(select(i, f, inside), (int8)(n - 1), top);
  }
  int8 next = min(i + 1, n - 1);  // read only where w > 0
  #pragma unroll
  for (int c = 0; c < 3; ++c) {
    float8 a = Gather8(rgb, 3 * i + c);
    out[c] = select(a, a + w * (Gather8(rgb, 3 * next + c) - a), w > 0.0f);
  }
}

// Which lanes' s lie inside segment g and strictly inside the table, where the lerp over g is the
// table lookup exactly (TableSegment).
PBVR_FN int8 InSegment8(const TableSegment* g, float8 s) {
  return (s >= g->x0) & (s < g->x1) & (s > g->lo) & (s < g->hi);
}

// The lanes' weights within segment g: (s - x0) / (x1 - x0), as the lookups compute them.
PBVR_FN float8 SegmentWeight8(const TableSegment* g, float8 s) {
  float h = g->x1 - g->x0;
  return (s - g->x0) / h;
}

// PiecewiseLinearAt on the lanes inside g (InSegment8), at weights w = SegmentWeight8(g, s).
PBVR_FN float8 SegmentLerp8(const TableSegment* g, float8 w) {
  return g->y0[0] + w * (g->y1[0] - g->y0[0]);
}

// PiecewiseLinearRGBAt's channel c on the lanes inside g, at weights w = SegmentWeight8(g, s).
PBVR_FN float8 SegmentLerpRGB8(const TableSegment* g, float8 w, int c) {
  return select((float8)(g->y0[c]), g->y0[c] + w * (g->y1[c] - g->y0[c]), w > 0.0f);
}

#endif
