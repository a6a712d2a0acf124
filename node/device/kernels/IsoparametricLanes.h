// SampleCell per lane for the kinds other than tetrahedra (hexahedra, wedges, pyramids; quadratic
// cells arrive as their linear children), so that their candidates run PBVR_LANES at a time like
// tetrahedra's: the same expressions as the scalar HexShape, WedgeShape, EvalIsoparametric and
// SamplePyramid, lane by lane, a lane's kind picking its form by select. A batch computes only the
// forms of the kinds it holds (`kinds`: bit k set for kind k).
// OpenCL only (the host keeps the scalar forms).
#ifndef PBVR_ISOPARAMETRIC_LANES_H
#define PBVR_ISOPARAMETRIC_LANES_H
#include "CandidateLanes.h"
#include "CellShape.h"
#include "PyramidShape.h"

#define PBVR_KIND_BIT(k) (1 << (k))

PBVR_FN floatL Det3Lanes(const floatL a[3], const floatL b[3], const floatL c[3]) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// HexShape per lane, or WedgeShape in the lanes where `wedge` (nodes 6 and 7 then weigh 0).
PBVR_FN void ShapeLanes(floatL r, floatL s, floatL t, intL wedge, int anyHex, int anyWedge, floatL N[8],
                        floatL dN[24]) {
  floatL rm = 1.0f - r, sm = 1.0f - s, tm = 1.0f - t, zero = (floatL)(0.0f);
  if (anyHex) {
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
  if (!anyWedge) return;
  floatL w = 1.0f - r - s, Nw[8], dNw[24];
  Nw[0] = w * tm; Nw[1] = r * tm; Nw[2] = s * tm; Nw[3] = w * t; Nw[4] = r * t; Nw[5] = s * t;
  Nw[6] = zero; Nw[7] = zero;
  dNw[0] = -tm; dNw[1] = -tm; dNw[2] = -w;
  dNw[3] = tm;  dNw[4] = zero; dNw[5] = -r;
  dNw[6] = zero; dNw[7] = tm;  dNw[8] = -s;
  dNw[9] = -t;  dNw[10] = -t; dNw[11] = w;
  dNw[12] = t;  dNw[13] = zero; dNw[14] = r;
  dNw[15] = zero; dNw[16] = t;  dNw[17] = s;
  #pragma unroll
  for (int i = 18; i < 24; ++i) dNw[i] = zero;
  if (!anyHex) {
    #pragma unroll
    for (int i = 0; i < 8; ++i) N[i] = Nw[i];
    #pragma unroll
    for (int i = 0; i < 24; ++i) dN[i] = dNw[i];
    return;
  }
  #pragma unroll
  for (int i = 0; i < 8; ++i) N[i] = select(N[i], Nw[i], wedge);
  #pragma unroll
  for (int i = 0; i < 24; ++i) dN[i] = select(dN[i], dNw[i], wedge);
}

// EvalIsoparametric per lane (v, sv: 8 nodes per lane; a wedge's nodes 6 and 7 are 0).
PBVR_FN void EvalIsoparametricLanes(const floatL v[24], const floatL sv[8], const floatL N[8], const floatL dN[24],
                                    floatL x[3], floatL* value, floatL* absDetJ) {
  floatL j0[3], j1[3], j2[3], f = (floatL)(0.0f);
  #pragma unroll
  for (int k = 0; k < 3; ++k) x[k] = j0[k] = j1[k] = j2[k] = (floatL)(0.0f);
  #pragma unroll
  for (int i = 0; i < 8; ++i) {
    #pragma unroll
    for (int k = 0; k < 3; ++k) {
      floatL c = v[3 * i + k];
      x[k] += N[i] * c; j0[k] += dN[3 * i] * c; j1[k] += dN[3 * i + 1] * c; j2[k] += dN[3 * i + 2] * c;
    }
    f += N[i] * sv[i];
  }
  *value = f;
  *absDetJ = fabs(Det3Lanes(j0, j1, j2));
}

// HexShape's N_i and its derivatives in r, s, t at node i (VTK's order: node i sits at
// (((i + 1) >> 1) & 1, (i >> 1) & 1, i >> 2)), by the products ShapeLanes forms.
PBVR_FN void HexNodeLanes(int i, floatL r, floatL s, floatL t, floatL rm, floatL sm, floatL tm, floatL* N,
                          floatL dN[3]) {
  int a = ((i + 1) >> 1) & 1, b = (i >> 1) & 1, c = i >> 2;
  floatL A = a ? r : rm, B = b ? s : sm, C = c ? t : tm;
  *N = A * B * C;
  dN[0] = (a ? B : -B) * C;
  dN[1] = (b ? A : -A) * C;
  dN[2] = (c ? A : -A) * B;
}

// WedgeShape's N_i and its derivatives in r, s, t at node i (nodes 6 and 7 weigh 0), as ShapeLanes
// forms them (w = 1 - r - s, tm = 1 - t).
PBVR_FN void WedgeNodeLanes(int i, floatL r, floatL s, floatL t, floatL w, floatL tm, floatL* N, floatL dN[3]) {
  floatL zero = (floatL)(0.0f);
  switch (i) {
    case 0: *N = w * tm; dN[0] = -tm; dN[1] = -tm; dN[2] = -w; break;
    case 1: *N = r * tm; dN[0] = tm; dN[1] = zero; dN[2] = -r; break;
    case 2: *N = s * tm; dN[0] = zero; dN[1] = tm; dN[2] = -s; break;
    case 3: *N = w * t; dN[0] = -t; dN[1] = -t; dN[2] = w; break;
    case 4: *N = r * t; dN[0] = t; dN[1] = zero; dN[2] = r; break;
    case 5: *N = s * t; dN[0] = zero; dN[1] = t; dN[2] = s; break;
    default: *N = zero; dN[0] = zero; dN[1] = zero; dN[2] = zero;
  }
}

// Node i's terms of EvalIsoparametricLanes' sums (x, the Jacobian's columns j0..j2, the value f).
PBVR_FN void AddNodeLanes(const floatL v[24], const floatL sv[8], int i, floatL N, const floatL dN[3], floatL x[3],
                          floatL j0[3], floatL j1[3], floatL j2[3], floatL* f) {
  #pragma unroll
  for (int k = 0; k < 3; ++k) {
    floatL c = v[3 * i + k];
    x[k] += N * c; j0[k] += dN[0] * c; j1[k] += dN[1] * c; j2[k] += dN[2] * c;
  }
  *f += N * sv[i];
}

// EvalIsoparametricLanes of a hexahedron, then of a wedge, at (r, s, t), each node's shape values
// formed where they are summed (all 32 held at once go to the stack): the same values, summed in the
// same order.
PBVR_FN void EvalHexahedronLanes(const floatL v[24], const floatL sv[8], floatL r, floatL s, floatL t, floatL x[3],
                                 floatL* value, floatL* absDetJ) {
  floatL rm = 1.0f - r, sm = 1.0f - s, tm = 1.0f - t, j0[3], j1[3], j2[3], f = (floatL)(0.0f);
  #pragma unroll
  for (int k = 0; k < 3; ++k) x[k] = j0[k] = j1[k] = j2[k] = (floatL)(0.0f);
  #pragma unroll
  for (int i = 0; i < 8; ++i) {
    floatL N, dN[3];
    HexNodeLanes(i, r, s, t, rm, sm, tm, &N, dN);
    AddNodeLanes(v, sv, i, N, dN, x, j0, j1, j2, &f);
  }
  *value = f;
  *absDetJ = fabs(Det3Lanes(j0, j1, j2));
}

PBVR_FN void EvalWedgeLanes(const floatL v[24], const floatL sv[8], floatL r, floatL s, floatL t, floatL x[3],
                            floatL* value, floatL* absDetJ) {
  floatL tm = 1.0f - t, w = 1.0f - r - s, j0[3], j1[3], j2[3], f = (floatL)(0.0f);
  #pragma unroll
  for (int k = 0; k < 3; ++k) x[k] = j0[k] = j1[k] = j2[k] = (floatL)(0.0f);
  #pragma unroll
  for (int i = 0; i < 8; ++i) {
    floatL N, dN[3];
    WedgeNodeLanes(i, r, s, t, w, tm, &N, dN);
    AddNodeLanes(v, sv, i, N, dN, x, j0, j1, j2, &f);
  }
  *value = f;
  *absDetJ = fabs(Det3Lanes(j0, j1, j2));
}

// SamplePyramid per lane.
PBVR_FN void SamplePyramidLanes(const floatL v[24], const floatL sv[8], floatL u0, floatL u1, floatL u2, floatL x[3],
                                floatL* value, floatL* weight) {
  floatL t = 1.0f - cbrt(u2), rm = 1.0f - u0, sm = 1.0f - u1, B[3], br[3], bs[3], h[3];
  #pragma unroll
  for (int k = 0; k < 3; ++k) {
    floatL v0 = v[k], v1 = v[3 + k], v2 = v[6 + k], v3 = v[9 + k];
    B[k] = rm * sm * v0 + u0 * sm * v1 + u0 * u1 * v2 + rm * u1 * v3;
    br[k] = sm * (v1 - v0) + u1 * (v2 - v3);
    bs[k] = rm * (v3 - v0) + u0 * (v2 - v1);
    h[k] = v[12 + k] - B[k];
  }
  floatL D = Det3Lanes(br, bs, h);
  #pragma unroll
  for (int k = 0; k < 3; ++k) x[k] = B[k] + t * (v[12 + k] - B[k]);
  floatL S = rm * sm * sv[0] + u0 * sm * sv[1] + u0 * u1 * sv[2] + rm * u1 * sv[3];
  *value = S + t * (sv[4] - S);
  *weight = fabs(D) * (1.0f / 3.0f);
}

// SampleCell per lane for lanes of kind hexahedron, wedge or pyramid (lane kinds `kind`, the batch's
// kinds `kinds`); other lanes' results are unspecified.
PBVR_FN void SampleIsoparametricLanes(const floatL v[24], const floatL sv[8], intL kind, int kinds, floatL u0,
                                      floatL u1, floatL u2, floatL x[3], floatL* value, floatL* weight) {
  int anyHex = (kinds & PBVR_KIND_BIT(PBVR_KIND_HEXAHEDRON)) != 0;
  int anyWedge = (kinds & PBVR_KIND_BIT(PBVR_KIND_WEDGE)) != 0;
  int anyPyramid = (kinds & PBVR_KIND_BIT(PBVR_KIND_PYRAMID)) != 0;
  if (anyHex && !anyWedge) {
    EvalHexahedronLanes(v, sv, u0, u1, u2, x, value, weight);
  } else if (anyWedge && !anyHex) {  // SampleUniformTriangle in every lane
    intL flip = u0 + u1 > 1.0f;
    EvalWedgeLanes(v, sv, select(u0, 1.0f - u0, flip), select(u1, 1.0f - u1, flip), u2, x, value, weight);
  } else if (anyHex || anyWedge) {
    intL wedge = kind == PBVR_KIND_WEDGE;
    floatL r = u0, s = u1;
    if (anyWedge) {  // SampleUniformTriangle in the wedge lanes
      intL flip = wedge & (u0 + u1 > 1.0f);
      r = select(u0, 1.0f - u0, flip);
      s = select(u1, 1.0f - u1, flip);
    }
    floatL N[8], dN[24];
    ShapeLanes(r, s, u2, wedge, anyHex, anyWedge, N, dN);
    EvalIsoparametricLanes(v, sv, N, dN, x, value, weight);
  }
  if (!anyPyramid) return;
  floatL xp[3], sp, wp;
  SamplePyramidLanes(v, sv, u0, u1, u2, xp, &sp, &wp);
  if (!anyHex && !anyWedge) {
    x[0] = xp[0]; x[1] = xp[1]; x[2] = xp[2]; *value = sp; *weight = wp;
    return;
  }
  intL pyr = kind == PBVR_KIND_PYRAMID;
  #pragma unroll
  for (int k = 0; k < 3; ++k) x[k] = select(x[k], xp[k], pyr);
  *value = select(*value, sp, pyr);
  *weight = select(*weight, wp, pyr);
}

#endif
