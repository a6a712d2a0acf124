// Reference-element sampling and shape functions of the kernel cell kinds (tet, hex, wedge;
// a pyramid is a hex with its top face collapsed to the apex). Vertex arrays are v[3*i+k].
#ifndef PBVR_CELL_SHAPE_H
#define PBVR_CELL_SHAPE_H
#include "Portable.h"

#define PBVR_KIND_TETRA 0
#define PBVR_KIND_HEXAHEDRON 1
#define PBVR_KIND_WEDGE 2

PBVR_FN int CellNodeCount(int kind) { return kind == PBVR_KIND_TETRA ? 4 : kind == PBVR_KIND_WEDGE ? 6 : 8; }

// Uniform barycentric coordinates in a tetrahedron from three uniforms (Rocchini-Cignoni folding).
PBVR_FN void SampleUniformTetrahedron(float s, float t, float u, float b[4]) {
  // Folds written as selects (no data-dependent branches: they mispredict half the time).
  int fold = s + t > 1.0f;
  s = fold ? 1.0f - s : s;
  t = fold ? 1.0f - t : t;
  int second = t + u > 1.0f, third = !second && s + t + u > 1.0f;
  float u1 = second ? 1.0f - s - t : (third ? s + t + u - 1.0f : u);
  float t1 = second ? 1.0f - u : t;
  float s1 = third ? 1.0f - t - u : s;
  b[1] = s1; b[2] = t1; b[3] = u1; b[0] = 1.0f - s1 - t1 - u1;
}

// Uniform point (r, s) of the unit right triangle from two uniforms (reflection).
PBVR_FN void SampleUniformTriangle(float u0, float u1, float* r, float* s) {
  if (u0 + u1 > 1.0f) { u0 = 1.0f - u0; u1 = 1.0f - u1; }
  *r = u0; *s = u1;
}

PBVR_FN float Det3(const float a[3], const float b[3], const float c[3]) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// Hexahedron (VTK order) trilinear shape functions N[8] and derivatives dN[8][3] at (r,s,t) in [0,1]^3.
PBVR_FN void HexShape(float r, float s, float t, float N[8], float dN[24]) {
  float rm = 1.0f - r, sm = 1.0f - s, tm = 1.0f - t;
  N[0] = rm * sm * tm; N[1] = r * sm * tm; N[2] = r * s * tm; N[3] = rm * s * tm;
  N[4] = rm * sm * t;  N[5] = r * sm * t;  N[6] = r * s * t;  N[7] = rm * s * t;
  dN[0] = -sm * tm; dN[1] = -rm * tm; dN[2] = -rm * sm;
  dN[3] = sm * tm;  dN[4] = -r * tm;  dN[5] = -r * sm;
  dN[6] = s * tm;   dN[7] = r * tm;   dN[8] = -r * s;
  dN[9] = -s * tm;  dN[10] = rm * tm; dN[11] = -rm * s;
  dN[12] = -sm * t; dN[13] = -rm * t; dN[14] = rm * sm;
  dN[15] = sm * t;  dN[16] = -r * t;  dN[17] = r * sm;
  dN[18] = s * t;   dN[19] = r * t;   dN[20] = r * s;
  dN[21] = -s * t;  dN[22] = rm * t;  dN[23] = rm * s;
}

// Wedge (VTK order: triangle 0,1,2 at t=0, 3,4,5 at t=1) shape functions and derivatives.
PBVR_FN void WedgeShape(float r, float s, float t, float N[6], float dN[18]) {
  float w = 1.0f - r - s, tm = 1.0f - t;
  N[0] = w * tm; N[1] = r * tm; N[2] = s * tm; N[3] = w * t; N[4] = r * t; N[5] = s * t;
  dN[0] = -tm; dN[1] = -tm; dN[2] = -w;
  dN[3] = tm;  dN[4] = 0;   dN[5] = -r;
  dN[6] = 0;   dN[7] = tm;  dN[8] = -s;
  dN[9] = -t;  dN[10] = -t; dN[11] = w;
  dN[12] = t;  dN[13] = 0;  dN[14] = r;
  dN[15] = 0;  dN[16] = t;  dN[17] = s;
}

// Maps reference coordinates xi of a hex or wedge to world x (eq. 10), field value and |det J|.
PBVR_NOINLINE void EvalIsoparametric(int kind, const float* v, const float* sv, float r, float s, float t,
                               float x[3], float* value, float* absDetJ) {
  float N[8], dN[24];
  int n = kind == PBVR_KIND_WEDGE ? 6 : 8;
  if (kind == PBVR_KIND_WEDGE) WedgeShape(r, s, t, N, dN); else HexShape(r, s, t, N, dN);
  float j0[3] = {0, 0, 0}, j1[3] = {0, 0, 0}, j2[3] = {0, 0, 0};
  x[0] = x[1] = x[2] = 0.0f;
  float f = 0.0f;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      float c = v[3 * i + k];
      x[k] += N[i] * c; j0[k] += dN[3 * i] * c; j1[k] += dN[3 * i + 1] * c; j2[k] += dN[3 * i + 2] * c;
    }
    f += N[i] * sv[i];
  }
  *value = f;
  *absDetJ = fabs(Det3(j0, j1, j2));
}

// |det J| of a tetrahedron = 6 |volume|.
PBVR_FN float TetraAbsDetJ(const float* v) {
  float a[3], b[3], c[3];
  for (int k = 0; k < 3; ++k) { a[k] = v[3 + k] - v[k]; b[k] = v[6 + k] - v[k]; c[k] = v[9 + k] - v[k]; }
  return fabs(Det3(a, b, c));
}

// Quadratic 1D Lagrange values at 0, 1/2, 1 -> largest |Bernstein coefficient| (a bound of |f|).
PBVR_FN float BernsteinBound3(float f0, float fh, float f1) {
  float b1 = 2.0f * fh - 0.5f * (f0 + f1);
  return fmax(fabs(f0), fmax(fabs(f1), fabs(b1)));
}

// Upper bound of |det J| over the reference element. det J of a hex is triquadratic, of a wedge
// quadratic in t and linear in (r,s): Bernstein coefficients of the exact polynomial bound it.
PBVR_FN float CellAbsDetJBound(int kind, const float* v) {
  if (kind == PBVR_KIND_TETRA) return TetraAbsDetJ(v);
  if (kind == PBVR_KIND_WEDGE) {
    // det J = sum over the triangle's corners of lambda_c(r, s) q_c(t), q_c quadratic: the bound is
    // the largest Bernstein coefficient of the *signed* q_c (|q_c| is no polynomial where a
    // tangled wedge's det J changes sign, and its three values do not bound it).
    const float rs[6] = {0, 0, 1, 0, 0, 1};
    float bound = 0.0f;
    for (int c = 0; c < 3; ++c) {
      float g[3];
      for (int q = 0; q < 3; ++q) {
        float N[6], dN[18], j0[3] = {0, 0, 0}, j1[3] = {0, 0, 0}, j2[3] = {0, 0, 0};
        WedgeShape(rs[2 * c], rs[2 * c + 1], 0.5f * (float)q, N, dN);
        for (int n = 0; n < 6; ++n)
          for (int a = 0; a < 3; ++a) {
            j0[a] += dN[3 * n] * v[3 * n + a]; j1[a] += dN[3 * n + 1] * v[3 * n + a]; j2[a] += dN[3 * n + 2] * v[3 * n + a];
          }
        g[q] = Det3(j0, j1, j2);
      }
      bound = fmax(bound, BernsteinBound3(g[0], g[1], g[2]));
    }
    return bound;
  }
  // Hex: signed det J at the 27 nodes, then the 1D Lagrange->Bernstein transform along each axis.
  float c[27];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        float N[8], dN[24], j0[3] = {0, 0, 0}, j1[3] = {0, 0, 0}, j2[3] = {0, 0, 0};
        HexShape(0.5f * (float)i, 0.5f * (float)j, 0.5f * (float)k, N, dN);
        for (int n = 0; n < 8; ++n)
          for (int a = 0; a < 3; ++a) {
            j0[a] += dN[3 * n] * v[3 * n + a]; j1[a] += dN[3 * n + 1] * v[3 * n + a]; j2[a] += dN[3 * n + 2] * v[3 * n + a];
          }
        c[9 * i + 3 * j + k] = Det3(j0, j1, j2);
      }
  for (int axis = 0; axis < 3; ++axis) {
    int stride = axis == 0 ? 9 : axis == 1 ? 3 : 1;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        int base = axis == 0 ? 3 * a + b : axis == 1 ? 9 * a + b : 9 * a + 3 * b;
        float f0 = c[base], fh = c[base + stride], f1 = c[base + 2 * stride];
        c[base + stride] = 2.0f * fh - 0.5f * (f0 + f1);
      }
  }
  float bound = 0.0f;
  for (int i = 0; i < 27; ++i) bound = fmax(bound, fabs(c[i]));
  return bound;
}

// Reference-element volume: tet 1/6, wedge 1/2, hex 1.
PBVR_FN float ReferenceVolume(int kind) {
  return kind == PBVR_KIND_TETRA ? (1.0f / 6.0f) : kind == PBVR_KIND_WEDGE ? 0.5f : 1.0f;
}

#endif
