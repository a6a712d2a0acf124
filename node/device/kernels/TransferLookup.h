// Piecewise-linear lookups of the transfer tables (extinction tau~(s), colour), clamped at the ends.
#ifndef PBVR_TRANSFER_LOOKUP_H
#define PBVR_TRANSFER_LOOKUP_H
#include "Portable.h"

// Breakpoints xs[0..n) (ascending), optionally with a uniform grid of `cells` cells over
// [xs[0], xs[n-1]] (cells == 0: binary search). Cell k's word is base | m << 24: base interior
// breakpoints xs[1..n-2] lie in cells below k and m in cell k, "in" as GridCell maps them. GridCell
// is monotone in s, so the segment of s (the number of interior breakpoints <= s) is base plus a
// count over the m in its cell: exact, no search.
typedef struct {
  const PBVR_GLOBAL float* xs;
  int n;
  const PBVR_GLOBAL int* grid;
  int cells;
  float lo, invH;
} Breakpoints;

#define PBVR_GRID_BASE_MASK 0xFFFFFF

PBVR_FN Breakpoints PlainBreakpoints(const PBVR_GLOBAL float* xs, int n) {
  Breakpoints b;
  b.xs = xs; b.n = n; b.grid = 0; b.cells = 0; b.lo = 0.0f; b.invH = 0.0f;
  return b;
}

// The grid cell of s (b.cells > 0); NaN and values below the table: cell 0.
PBVR_FN int GridCell(Breakpoints b, float s) {
  float x = (s - b.lo) * b.invH;
  return x > 0.0f ? (x < (float)(b.cells - 1) ? (int)x : b.cells - 1) : 0;
}

// Index i with xs[i] <= s < xs[i+1] (n >= 2, xs ascending); clamped to [0, n-2].
PBVR_FN int FindSegmentIn(Breakpoints b, float s) {
  if (b.cells > 0) {
    if (!(s == s)) return 0;  // NaN: as the binary search
    int word = b.grid[GridCell(b, s)];
    int base = word & PBVR_GRID_BASE_MASK, m = (int)((pbvr_u32)word >> 24), i = base;
    for (int t = 1; t <= m; ++t) i += b.xs[base + t] <= s;
    return i;
  }
  int lo = 0, hi = b.n - 1;
  while (hi - lo > 1) {
    int mid = (lo + hi) >> 1;
    if (b.xs[mid] <= s) lo = mid; else hi = mid;
  }
  return lo;
}

PBVR_FN int FindSegment(const PBVR_GLOBAL float* xs, int n, float s) { return FindSegmentIn(PlainBreakpoints(xs, n), s); }

// y(s) for breakpoints b and values ys with stride `stride` and channel offset `c`.
PBVR_FN float PiecewiseLinearAt(Breakpoints b, const PBVR_GLOBAL float* ys, int stride, int c, float s) {
  const PBVR_GLOBAL float* xs = b.xs;
  int n = b.n;
  if (n == 1 || s <= xs[0]) return ys[c];
  if (s >= xs[n - 1]) return ys[stride * (n - 1) + c];
  int i = FindSegmentIn(b, s);
  float h = xs[i + 1] - xs[i];
  float w = h > 0.0f ? (s - xs[i]) / h : 0.0f;
  return ys[stride * i + c] + w * (ys[stride * (i + 1) + c] - ys[stride * i + c]);
}

PBVR_FN float PiecewiseLinear(const PBVR_GLOBAL float* xs, const PBVR_GLOBAL float* ys, int n,
                              int stride, int c, float s) {
  return PiecewiseLinearAt(PlainBreakpoints(xs, n), ys, stride, c, s);
}

// Channel c of interleaved RGB values between breakpoints i and i + 1, at weight w of the segment.
PBVR_FN float LerpChannel(const PBVR_GLOBAL float* rgb, int i, float w, int c) {
  float a = rgb[3 * i + c];
  return w > 0.0f ? a + w * (rgb[3 * (i + 1) + c] - a) : a;
}

// RGB at s from interleaved colour breakpoints (one segment search for the three channels).
PBVR_FN void PiecewiseLinearRGBAt(Breakpoints b, const PBVR_GLOBAL float* rgb, float s, float out[3]) {
  const PBVR_GLOBAL float* xs = b.xs;
  int n = b.n;
  int i = 0;
  float w = 0.0f;
  if (n > 1 && s >= xs[n - 1]) { i = n - 1; }
  else if (n > 1 && s > xs[0]) {
    i = FindSegmentIn(b, s);
    float h = xs[i + 1] - xs[i];
    w = h > 0.0f ? (s - xs[i]) / h : 0.0f;
  }
  // Written out per channel: a loop here was kept and its stores reloaded at once (a stall).
  out[0] = LerpChannel(rgb, i, w, 0);
  out[1] = LerpChannel(rgb, i, w, 1);
  out[2] = LerpChannel(rgb, i, w, 2);
}

// One segment [x0, x1) of a piecewise-linear table with its end values (colour: three channels),
// and the table's own ends: where lo < s < hi and x0 <= s < x1, PiecewiseLinearAt and
// PiecewiseLinearRGBAt are exactly the lerp over this segment. Empty (x0 = x1) when the table has one point.
typedef struct {
  float x0, x1, lo, hi;
  float y0[3], y1[3];
} TableSegment;

// The segment of s (clamped to the table's first and last segments), channels [0, channels).
PBVR_FN TableSegment SegmentAt(Breakpoints b, const PBVR_GLOBAL float* ys, int channels, float s) {
  TableSegment g;
  g.lo = b.xs[0]; g.hi = b.xs[b.n - 1];
  int i = b.n > 1 ? FindSegmentIn(b, s) : 0;
  int j = b.n > 1 ? i + 1 : 0;
  g.x0 = b.xs[i]; g.x1 = b.xs[j];
  for (int c = 0; c < 3; ++c) {
    g.y0[c] = ys[channels * i + min(c, channels - 1)];
    g.y1[c] = ys[channels * j + min(c, channels - 1)];
  }
  return g;
}

// Two adjacent segments [xa, xb) and [xb, xc) of a one-channel table with the values at their
// ends (one segment: xc = xb, yc = yb), and the table's own ends: where lo < s < hi and
// xa <= s < xc, PiecewiseLinearAt is exactly the lerp over the one of them that holds s.
typedef struct {
  float xa, xb, xc, lo, hi, ya, yb, yc;
} TablePair;

// The segment of s (clamped to the table's first and last segments) and, where [lo, hi] reaches
// past its upper or else its lower end, the neighbour there: a cell that straddles one breakpoint
// (common on real meshes) is covered by its pair.
PBVR_FN TablePair PairAt(Breakpoints b, const PBVR_GLOBAL float* ys, float s, float lo, float hi) {
  TablePair p;
  p.lo = b.xs[0]; p.hi = b.xs[b.n - 1];
  if (b.n < 2) {
    p.xa = p.xb = p.xc = b.xs[0];
    p.ya = p.yb = p.yc = ys[0];
    return p;
  }
  int i = FindSegmentIn(b, s), two = 0;
  if (hi >= b.xs[i + 1] && i + 2 < b.n) two = 1;
  else if (lo < b.xs[i] && i > 0) { --i; two = 1; }
  p.xa = b.xs[i]; p.xb = b.xs[i + 1]; p.xc = b.xs[i + 1 + two];
  p.ya = ys[i]; p.yb = ys[i + 1]; p.yc = ys[i + 1 + two];
  return p;
}

// First i with xs[i] >= s (upper = 0) or xs[i] > s (upper = 1); n when none.
PBVR_FN int BreakpointBoundIn(Breakpoints b, float s, int upper) {
  const PBVR_GLOBAL float* xs = b.xs;
  if (b.n < 2) return (upper ? xs[0] <= s : xs[0] < s) ? b.n : 0;
  int i = FindSegmentIn(b, s);  // xs[i] <= s < xs[i+1] where the data allow: the answer is near
  while (i > 0 && (upper ? xs[i - 1] > s : xs[i - 1] >= s)) --i;
  while (i < b.n && (upper ? xs[i] <= s : xs[i] < s)) ++i;
  return i;
}

// Supremum of tau~ over the closed [lo, hi] (lo <= hi): the end values and every breakpoint inside,
// the latter from a sparse range-max table whose row k (at k * n) holds max tauV[i .. i + 2^k - 1].
PBVR_FN float MaxTauOverAt(Breakpoints b, const PBVR_GLOBAL float* tauV, const PBVR_GLOBAL float* sparseMax,
                           float lo, float hi) {
  int n = b.n;
  float m = fmax(PiecewiseLinearAt(b, tauV, 1, 0, lo), PiecewiseLinearAt(b, tauV, 1, 0, hi));
  int i0 = BreakpointBoundIn(b, lo, 0), i1 = BreakpointBoundIn(b, hi, 1);
  if (i0 >= i1) return m;
  int k = 0;
  while ((2 << k) <= i1 - i0) ++k;
  return fmax(m, fmax(sparseMax[k * n + i0], sparseMax[k * n + i1 - (1 << k)]));
}

PBVR_FN float MaxTauOver(const PBVR_GLOBAL float* tauS, const PBVR_GLOBAL float* tauV,
                         const PBVR_GLOBAL float* sparseMax, int n, float lo, float hi) {
  return MaxTauOverAt(PlainBreakpoints(tauS, n), tauV, sparseMax, lo, hi);
}

#endif
