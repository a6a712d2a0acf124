// Pyramids sampled in their own reference coordinates. The mesh stores a pyramid as a hexahedron
// whose top face is collapsed to the apex (nodes 4..7 equal); its trilinear map is then
// x = (1 - t) B(r, s) + t a (B: the bilinear base, a: the apex), with
// det J = (1 - t)^2 D(r, s), D = det[B_r, B_s, a - B]. Uniform reference points would waste two of
// three candidates on the vanishing (1 - t)^2 near the apex; instead t is drawn with density
// 3 (1 - t)^2 (t = 1 - cbrt(u)), and the candidate's Jacobian weight is |det J| / (3 (1 - t)^2)
// = |D| / 3, a biquadratic in (r, s) with no factor vanishing at the apex. The density integrates
// to 1, so the sampling kind's reference volume is 1 and majorant = tau_max * max |D| / 3.
#ifndef PBVR_PYRAMID_SHAPE_H
#define PBVR_PYRAMID_SHAPE_H
#include "CellShape.h"

#define PBVR_KIND_PYRAMID 3  // a sampling kind only: the mesh's kind is PBVR_KIND_HEXAHEDRON

// The kind a cell is sampled as: a hexahedron whose nodes 4..7 coincide is a pyramid.
PBVR_FN int SamplingKind(int kind, const float* v) {
  if (kind != PBVR_KIND_HEXAHEDRON) return kind;
  for (int i = 5; i < 8; ++i)
    for (int k = 0; k < 3; ++k)
      if (v[3 * i + k] != v[12 + k]) return kind;
  return PBVR_KIND_PYRAMID;
}

// Reference volume of a sampling kind: the mass of its candidate density (1 for the pyramid's).
PBVR_FN float SamplingVolume(int kind) { return kind == PBVR_KIND_PYRAMID ? 1.0f : ReferenceVolume(kind); }

// D(r, s) = det[B_r, B_s, a - B(r, s)] of the pyramid (v: collapsed hexahedron), with B(r, s).
PBVR_FN float PyramidBaseDet(const float* v, float r, float s, float B[3]) {
  float rm = 1.0f - r, sm = 1.0f - s, br[3], bs[3], h[3];
  for (int k = 0; k < 3; ++k) {
    float v0 = v[k], v1 = v[3 + k], v2 = v[6 + k], v3 = v[9 + k];
    B[k] = rm * sm * v0 + r * sm * v1 + r * s * v2 + rm * s * v3;
    br[k] = sm * (v1 - v0) + s * (v2 - v3);
    bs[k] = rm * (v3 - v0) + r * (v2 - v1);
    h[k] = v[12 + k] - B[k];
  }
  return Det3(br, bs, h);
}

// A reference point of the pyramid from uniforms (u0, u1, u2) -> world x, field value, and the
// candidate's Jacobian weight |D| / 3 (see the top of this file).
PBVR_FN void SamplePyramid(const float* v, const float* sv, float u0, float u1, float u2, float x[3], float* value,
                           float* weight) {
  float t = 1.0f - cbrt(u2), B[3];
  float D = PyramidBaseDet(v, u0, u1, B);
  for (int k = 0; k < 3; ++k) x[k] = B[k] + t * (v[12 + k] - B[k]);
  float rm = 1.0f - u0, sm = 1.0f - u1;
  float S = rm * sm * sv[0] + u0 * sm * sv[1] + u0 * u1 * sv[2] + rm * u1 * sv[3];
  *value = S + t * (sv[4] - S);
  *weight = fabs(D) * (1.0f / 3.0f);
}

// Upper bound of |D| / 3: D is biquadratic, so the largest |Bernstein coefficient| of its 3x3
// Lagrange values bounds it.
PBVR_FN float PyramidWeightBound(const float* v) {
  float c[9], B[3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c[3 * i + j] = PyramidBaseDet(v, 0.5f * (float)i, 0.5f * (float)j, B);
  for (int a = 0; a < 3; ++a) {
    c[3 * a + 1] = 2.0f * c[3 * a + 1] - 0.5f * (c[3 * a] + c[3 * a + 2]);  // along s
  }
  for (int b = 0; b < 3; ++b) {
    c[3 + b] = 2.0f * c[3 + b] - 0.5f * (c[b] + c[6 + b]);  // along r
  }
  float bound = 0.0f;
  for (int i = 0; i < 9; ++i) bound = fmax(bound, fabs(c[i]));
  return bound * (1.0f / 3.0f);
}

// The bound of the sampling kind's Jacobian weight (CellAbsDetJBound but for pyramids).
PBVR_FN float SamplingWeightBound(int kind, const float* v) {
  return kind == PBVR_KIND_PYRAMID ? PyramidWeightBound(v) : CellAbsDetJBound(kind, v);
}

#endif
