// Piecewise-linear lookups of the transfer tables (extinction tau~(s), colour), clamped at the ends.
#ifndef PBVR_TRANSFER_LOOKUP_H
#define PBVR_TRANSFER_LOOKUP_H
#include "Portable.h"

// Index i with xs[i] <= s < xs[i+1] (n >= 2, xs ascending); clamped to [0, n-2].
PBVR_FN int FindSegment(const PBVR_GLOBAL float* xs, int n, float s) {
  int lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    int mid = (lo + hi) >> 1;
    if (xs[mid] <= s) lo = mid; else hi = mid;
  }
  return lo;
}

// y(s) for breakpoints (xs, ys) with stride `stride` and channel offset `c` in ys.
PBVR_FN float PiecewiseLinear(const PBVR_GLOBAL float* xs, const PBVR_GLOBAL float* ys, int n,
                              int stride, int c, float s) {
  if (n == 1 || s <= xs[0]) return ys[c];
  if (s >= xs[n - 1]) return ys[stride * (n - 1) + c];
  int i = FindSegment(xs, n, s);
  float h = xs[i + 1] - xs[i];
  float w = h > 0.0f ? (s - xs[i]) / h : 0.0f;
  return ys[stride * i + c] + w * (ys[stride * (i + 1) + c] - ys[stride * i + c]);
}

// RGB at s from interleaved colour breakpoints (one segment search for the three channels).
PBVR_FN void PiecewiseLinearRGB(const PBVR_GLOBAL float* xs, const PBVR_GLOBAL float* rgb, int n, float s,
                                float out[3]) {
  int i = 0;
  float w = 0.0f;
  if (n > 1 && s >= xs[n - 1]) { i = n - 1; }
  else if (n > 1 && s > xs[0]) {
    i = FindSegment(xs, n, s);
    float h = xs[i + 1] - xs[i];
    w = h > 0.0f ? (s - xs[i]) / h : 0.0f;
  }
  for (int c = 0; c < 3; ++c) {
    float a = rgb[3 * i + c];
    out[c] = w > 0.0f ? a + w * (rgb[3 * (i + 1) + c] - a) : a;
  }
}

// First i with xs[i] >= s (upper = 0) or xs[i] > s (upper = 1); n when none.
PBVR_FN int BreakpointBound(const PBVR_GLOBAL float* xs, int n, float s, int upper) {
  int lo = 0, hi = n;
  while (lo < hi) {
    int mid = (lo + hi) >> 1;
    if (upper ? xs[mid] <= s : xs[mid] < s) lo = mid + 1; else hi = mid;
  }
  return lo;
}

// Supremum of tau~ over the closed [lo, hi] (lo <= hi): the end values and every breakpoint inside,
// the latter from a sparse range-max table whose row k (at k * n) holds max tauV[i .. i + 2^k - 1].
PBVR_FN float MaxTauOver(const PBVR_GLOBAL float* tauS, const PBVR_GLOBAL float* tauV,
                         const PBVR_GLOBAL float* sparseMax, int n, float lo, float hi) {
  float m = fmax(PiecewiseLinear(tauS, tauV, n, 1, 0, lo), PiecewiseLinear(tauS, tauV, n, 1, 0, hi));
  int i0 = BreakpointBound(tauS, n, lo, 0), i1 = BreakpointBound(tauS, n, hi, 1);
  if (i0 >= i1) return m;
  int k = 0;
  while ((2 << k) <= i1 - i0) ++k;
  return fmax(m, fmax(sparseMax[k * n + i0], sparseMax[k * n + i1 - (1 << k)]));
}

#endif
