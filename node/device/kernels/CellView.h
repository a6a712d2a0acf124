// A cell against the view: the bound of the perspective density weight over the cell (a cell lies in
// its vertices' convex hull, where |v|/z^3 is largest at the largest |v| and smallest z) and a
// conservative screen-space cull. Shared by the host's work planning and the kernels.
#ifndef PBVR_CELL_VIEW_H
#define PBVR_CELL_VIEW_H
#include "ViewParams.h"

// One vertex against the view: its projection and distance from the eye. Per point, so that a
// frame's plan projects each mesh point once, not once per cell using it.
typedef struct {
  float sx, sy, depth, r;
  int valid;
} VertexView;

PBVR_FN VertexView ViewOfVertex(const PBVR_CONSTANT ViewParams* vp, const float x[3]) {
  Projection p = ProjectPoint(vp, x);
  float d[3] = {x[0] - vp->eye[0], x[1] - vp->eye[1], x[2] - vp->eye[2]};
  VertexView w = {p.sx, p.sy, p.depth, sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), p.valid};
  return w;
}

// Returns 0 when the cell of vertices w[0..n) cannot reach the image; else 1 with *wMax set.
// (Minima and maxima as comparisons: the host's fmin/fmax are library calls; no value is NaN.)
PBVR_FN int CellViewBoundOf(const PBVR_CONSTANT ViewParams* vp, const VertexView* w, int n, float* wMax) {
  float zMin = INFINITY, rMax = 0.0f, x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  int behind = 0;
  for (int i = 0; i < n; ++i) {
    zMin = w[i].depth < zMin ? w[i].depth : zMin;
    rMax = w[i].r > rMax ? w[i].r : rMax;
    behind += w[i].valid ? 0 : 1;
    x0 = w[i].sx < x0 ? w[i].sx : x0; x1 = w[i].sx > x1 ? w[i].sx : x1;
    y0 = w[i].sy < y0 ? w[i].sy : y0; y1 = w[i].sy > y1 ? w[i].sy : y1;
  }
  int onScreen = !(x1 < 0.0f || y1 < 0.0f || x0 > (float)vp->width || y0 > (float)vp->height);
  if (!vp->perspective) { *wMax = 1.0f; return onScreen; }
  if (behind == n) return 0;
  float z = zMin > vp->nearZ ? zMin : vp->nearZ;
  *wMax = rMax / (z * z * z);
  return behind > 0 ? 1 : onScreen;
}

// CellViewBoundOf the n vertices v[3 i .. 3 i + 2] (n <= 8).
PBVR_FN int CellViewBound(const PBVR_CONSTANT ViewParams* vp, const float* v, int n, float* wMax) {
  VertexView w[8];
  for (int i = 0; i < n; ++i) w[i] = ViewOfVertex(vp, &v[3 * i]);
  return CellViewBoundOf(vp, w, n, wMax);
}

#endif
