// A cell against the view: the bound of the perspective density weight over the cell (a cell lies in
// its vertices' convex hull, where |v|/z^3 is largest at the largest |v| and smallest z) and a
// conservative screen-space cull. Shared by the host's work planning and the kernels.
#ifndef PBVR_CELL_VIEW_H
#define PBVR_CELL_VIEW_H
#include "ViewParams.h"

// Returns 0 when the cell cannot reach the image; else 1 with *wMax set.
PBVR_FN int CellViewBound(const PBVR_CONSTANT ViewParams* vp, const float* v, int n, float* wMax) {
  float zMin = INFINITY, rMax = 0.0f, x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  int behind = 0;
  for (int i = 0; i < n; ++i) {
    Projection p = ProjectPoint(vp, &v[3 * i]);
    float d[3] = {v[3 * i] - vp->eye[0], v[3 * i + 1] - vp->eye[1], v[3 * i + 2] - vp->eye[2]};
    zMin = fmin(zMin, p.depth);
    rMax = fmax(rMax, sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
    behind += p.valid ? 0 : 1;
    x0 = fmin(x0, p.sx); x1 = fmax(x1, p.sx); y0 = fmin(y0, p.sy); y1 = fmax(y1, p.sy);
  }
  int onScreen = !(x1 < 0.0f || y1 < 0.0f || x0 > (float)vp->width || y0 > (float)vp->height);
  if (!vp->perspective) { *wMax = 1.0f; return onScreen; }
  if (behind == n) return 0;
  float z = fmax(zMin, vp->nearZ);
  *wMax = rMax / (z * z * z);
  return behind > 0 ? 1 : onScreen;
}

#endif
