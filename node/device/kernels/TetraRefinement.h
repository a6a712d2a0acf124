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

// Depth-first refinement: the ancestors of the last child are kept, so consecutive children
// re-derive only the levels whose digits change (about 8/7 refinements per child, not `levels`).
typedef struct {
  float v[PBVR_MAX_SUBDIVIDE + 1][12], s[PBVR_MAX_SUBDIVIDE + 1][4];
  pbvr_u32 index;
  int valid;
} RefinementStack;

PBVR_FN void RefinementStart(RefinementStack* st, const float v[12], const float s[4]) {
  for (int i = 0; i < 12; ++i) st->v[0][i] = v[i];
  for (int i = 0; i < 4; ++i) st->s[0][i] = s[i];
  st->index = 0u;
  st->valid = 0;
}

PBVR_FN int ChildDigit(pbvr_u32 index, int levels, int l) { return (int)((index >> (3 * (levels - 1 - l))) & 7u); }

// Leaves child `index` of `levels` in st->v[levels], st->s[levels].
PBVR_FN void RefineTo(RefinementStack* st, pbvr_u32 index, int levels) {
  int keep = 0;
  if (st->valid)
    while (keep < levels && ChildDigit(index, levels, keep) == ChildDigit(st->index, levels, keep)) ++keep;
  for (int l = keep; l < levels; ++l) {
    for (int i = 0; i < 12; ++i) st->v[l + 1][i] = st->v[l][i];
    for (int i = 0; i < 4; ++i) st->s[l + 1][i] = st->s[l][i];
    RefineTetraOnce(ChildDigit(index, levels, l), st->v[l + 1], st->s[l + 1]);
  }
  st->index = index;
  st->valid = 1;
}

#endif
