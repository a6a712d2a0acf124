// The camera as the kernels see it, and the projection of a point to a pixel with the density
// weight that makes one pixel's frustum hold tau particles per unit ray length (eqs. 4-6, sub-pixel 1).
#ifndef PBVR_VIEW_PARAMS_H
#define PBVR_VIEW_PARAMS_H
#include "Portable.h"

typedef struct {
  float eye[3], dir[3], right[3], up[3];  // relative to the partition origin; unit, orthogonal
  float pixelScale;  // perspective: (H/2)/tan(fov/2); parallel: (H/2)/parallel_scale
  float halfW, halfH;
  float nearZ;       // perspective: particles nearer than this view depth are dropped
  int perspective, width, height, pad;
} ViewParams;

typedef struct {
  float sx, sy;   // image coordinates (x right, y down, pixel centres at +0.5)
  float depth;    // view depth along dir
  float weight;   // perspective: |v| / z^3; parallel: 1  (rho = pixelScale^2 * tau * weight)
  int valid;
} Projection;

PBVR_FN Projection ProjectPoint(const PBVR_CONSTANT ViewParams* vp, const float x[3]) {
  Projection p;
  float v[3] = {x[0] - vp->eye[0], x[1] - vp->eye[1], x[2] - vp->eye[2]};
  float z = v[0] * vp->dir[0] + v[1] * vp->dir[1] + v[2] * vp->dir[2];
  float a = v[0] * vp->right[0] + v[1] * vp->right[1] + v[2] * vp->right[2];
  float b = v[0] * vp->up[0] + v[1] * vp->up[1] + v[2] * vp->up[2];
  p.depth = z;
  if (vp->perspective) {
    p.valid = z >= vp->nearZ;
    float inv = p.valid ? 1.0f / z : 0.0f;
    p.sx = vp->halfW + a * vp->pixelScale * inv;
    p.sy = vp->halfH - b * vp->pixelScale * inv;
    p.weight = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * inv * inv * inv;  // 1/(A(z) cos phi)
  } else {
    p.valid = 1;
    p.sx = vp->halfW + a * vp->pixelScale;
    p.sy = vp->halfH - b * vp->pixelScale;
    p.weight = 1.0f;
  }
  return p;
}

// The pixel index of a projected particle, or -1 if it falls outside the image.
PBVR_FN int SplatPixel(const PBVR_CONSTANT ViewParams* vp, Projection p) {
  if (!p.valid || !(p.sx >= 0.0f && p.sy >= 0.0f && p.sx < (float)vp->width && p.sy < (float)vp->height))
    return -1;
  int px = min((int)p.sx, vp->width - 1), py = min((int)p.sy, vp->height - 1);
  return py * vp->width + px;
}

// Hard-core bound of eq. 7 in weight units: rho <= 1/(2r)^3 with 2r the pixel side at depth z.
PBVR_FN float HardCoreWeight(const PBVR_CONSTANT ViewParams* vp, float depth) {
  float side = vp->perspective ? depth / vp->pixelScale : 1.0f / vp->pixelScale;
  return 1.0f / (side * side * side * vp->pixelScale * vp->pixelScale);
}

#endif
