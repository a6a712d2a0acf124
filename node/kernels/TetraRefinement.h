// Red refinement of a tetrahedron into 8 of 1/8 its volume (the paper's Table 3 subdivision, done
// while streaming): 4 corner tets and the inner octahedron cut along its m02-m13 diagonal. Values
// at edge midpoints are the averages of the ends, so a linear field is the same field.
#ifndef PBVR_TETRA_REFINEMENT_H
#define PBVR_TETRA_REFINEMENT_H
#include "Portable.h"

#define PBVR_MAX_SUBDIVIDE 5  // 8^5 children per tet; child index bits 40-55 of the global id

// Nodes 0-3 are the vertices, 4-9 the midpoints of edges 01 02 03 12 13 23.
PBVR_TABLE int kRedRefinement[32] = {0, 4, 5, 6, 4, 1, 7, 8, 5, 7, 2, 9, 6, 8, 9, 3,
                                        4, 5, 6, 8, 4, 5, 7, 8, 5, 6, 8, 9, 5, 7, 8, 9};

// Replaces tet (v: 4 xyz, s: 4 values) by its child d in [0, 8).
PBVR_FN void RefineTetraOnce(int d, float v[12], float s[4]) {
  const int a[6] = {0, 0, 0, 1, 1, 2}, b[6] = {1, 2, 3, 2, 3, 3};
  float nv[30], ns[10];
  for (int i = 0; i < 4; ++i) {
    nv[3 * i] = v[3 * i]; nv[3 * i + 1] = v[3 * i + 1]; nv[3 * i + 2] = v[3 * i + 2];
    ns[i] = s[i];
  }
  for (int e = 0; e < 6; ++e) {
    for (int k = 0; k < 3; ++k) nv[3 * (4 + e) + k] = 0.5f * (v[3 * a[e] + k] + v[3 * b[e] + k]);
    ns[4 + e] = 0.5f * (s[a[e]] + s[b[e]]);
  }
  for (int i = 0; i < 4; ++i) {
    int n = kRedRefinement[4 * d + i];
    v[3 * i] = nv[3 * n]; v[3 * i + 1] = nv[3 * n + 1]; v[3 * i + 2] = nv[3 * n + 2];
    s[i] = ns[n];
  }
}

// Child `index` in [0, 8^levels) of a tet refined `levels` times (base-8 digits, most significant
// first).
PBVR_FN void RefineTetra(pbvr_u32 index, int levels, float v[12], float s[4]) {
  for (int l = levels - 1; l >= 0; --l) RefineTetraOnce((int)((index >> (3 * l)) & 7u), v, s);
}

#endif
