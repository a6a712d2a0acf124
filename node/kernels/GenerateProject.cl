// Cell-by-cell particle generation and projection (Algorithm 3, streaming mode), several passes per
// visit. A work item is a cell and a range [j0, j1) of its candidate indices (the host splits big
// cells so work is balanced per particle); particles are never stored: each goes straight to the
// pass's z-buffer with a 64-bit atomic min.
#include "CellShape.h"
#include "CellView.h"
#include "FragmentPack.h"
#include "PoissonSample.h"
#include "Random.h"
#include "TransferLookup.h"
#include "ViewParams.h"

#define PBVR_COUNT_POISSON 0
#define PBVR_COUNT_ROUNDING 1
#define PBVR_MAX_ATTEMPTS 4096

typedef struct {
  float v[24], sv[8];
  int kind, n;
  float tauConst;   // cell data: tau~ of the cell's value; else -1
  float tetDetJ;
} CellData;

typedef struct {
  __global const float* tauS; __global const float* tauV; int nTau;
  __global const float* colS; __global const float* colRGB; int nCol;
} Tables;

inline void LoadCell(__global const float* points, __global const float* scalars, int cellScalars,
                     __global const long* offsets, __global const int* conn,
                     __global const uchar* kinds, uint c, Tables t, CellData* cd) {
  cd->kind = kinds[c];
  cd->n = CellNodeCount(cd->kind);
  long o = offsets[c];
  for (int i = 0; i < cd->n; ++i) {
    int p = conn[o + i];
    cd->v[3 * i] = points[3 * p]; cd->v[3 * i + 1] = points[3 * p + 1]; cd->v[3 * i + 2] = points[3 * p + 2];
    cd->sv[i] = cellScalars ? scalars[c] : scalars[p];
  }
  cd->tauConst = cellScalars ? PiecewiseLinear(t.tauS, t.tauV, t.nTau, 1, 0, scalars[c]) : -1.0f;
  cd->tetDetJ = cd->kind == PBVR_KIND_TETRA ? TetraAbsDetJ(cd->v) : 0.0f;
}

// A uniform reference point -> world position, field value, |det J|.
inline void SampleCell(const CellData* cd, float u0, float u1, float u2, float x[3], float* s, float* detJ) {
  if (cd->kind == PBVR_KIND_TETRA) {
    float b[4];
    SampleUniformTetrahedron(u0, u1, u2, b);
    x[0] = x[1] = x[2] = 0.0f; *s = 0.0f;
    for (int i = 0; i < 4; ++i) {
      x[0] += b[i] * cd->v[3 * i]; x[1] += b[i] * cd->v[3 * i + 1]; x[2] += b[i] * cd->v[3 * i + 2];
      *s += b[i] * cd->sv[i];
    }
    *detJ = cd->tetDetJ;
    return;
  }
  float r = u0, t = u1;
  if (cd->kind == PBVR_KIND_WEDGE) SampleUniformTriangle(u0, u1, &r, &t);
  EvalIsoparametric(cd->kind, cd->v, cd->sv, r, t, u2, x, s, detJ);
}

// Projects one accepted particle into its pass's z-buffer; returns 1 if it landed in the image.
inline int Splat(__constant const ViewParams* vp, Tables t, Projection p, float s, const float dither[3],
                 __global ulong* zbuf) {
  if (!p.valid || !(p.sx >= 0.0f && p.sy >= 0.0f && p.sx < (float)vp->width && p.sy < (float)vp->height))
    return 0;
  int px = min((int)p.sx, vp->width - 1), py = min((int)p.sy, vp->height - 1);
  float col[3];
  PiecewiseLinearRGB(t.colS, t.colRGB, t.nCol, s, col);
  uint rgb[3];
  for (int c = 0; c < 3; ++c) rgb[c] = Quantize10(col[c], dither[c]);
  __global ulong* cell = &zbuf[(long)py * vp->width + px];
  ulong f = PackFragment(p.depth, rgb[0], rgb[1], rgb[2]);
  if (f < *cell) atom_min(cell, f);  // values only decrease: a plain read skips most lost z-tests
  return 1;
}

inline float TauAt(const CellData* cd, Tables t, float s) {
  return cd->tauConst >= 0.0f ? cd->tauConst : PiecewiseLinear(t.tauS, t.tauV, t.nTau, 1, 0, s);
}

// Thinning: candidates ~ Poisson(majorant), each kept with probability rho|J| / majorant.
inline uint PoissonPass(__constant const ViewParams* vp, Tables t, const CellData* cd, ulong gid,
                        float majorant, float wMax, uint seed, uint pass, uint j0, uint j1, int hardCore,
                        __global ulong* zbuf, uint* kept) {
  float k2 = vp->pixelScale * vp->pixelScale;
  RngStream rc = RngStart(seed, pass, gid, 0u, PBVR_TAG_COUNT);
  uint m = min(SamplePoisson((double)k2 * (double)wMax * (double)majorant, &rc), j1);
  float bound = majorant / ReferenceVolume(cd->kind);  // tau_max * |J|_max
  for (uint j = j0; j < m; ++j) {
    RngStream rng = RngStart(seed, pass, gid, j, PBVR_TAG_PARTICLE);
    UniformBlock u = RngBlock(&rng);
    float x[3], s, detJ;
    SampleCell(cd, u.u[0], u.u[1], u.u[2], x, &s, &detJ);
    Projection p = ProjectPoint(vp, x);
    if (!p.valid) continue;
    float tw = TauAt(cd, t, s) * p.weight;
    if (hardCore) tw = fmin(tw, HardCoreWeight(vp, p.depth));
    if (u.u[3] * bound * wMax >= tw * detJ) continue;  // thinning
    *kept += Splat(vp, t, p, s, u.dither, zbuf);
  }
  return m > j0 ? m - j0 : 0u;
}

// The paper's scheme: n = eq. 9 rounding of the expected count, positions by rejection against the
// cell's bound of tau|J|, then perspective thinning.
inline uint RoundingPass(__constant const ViewParams* vp, Tables t, const CellData* cd, ulong gid,
                         float majorant, float integral, float wMax, uint seed, uint pass, uint j0,
                         uint j1, int hardCore, __global ulong* zbuf, uint* kept) {
  float k2 = vp->pixelScale * vp->pixelScale;
  float bound = majorant / ReferenceVolume(cd->kind);  // tau_max * |J|_max
  RngStream rc = RngStart(seed, pass, gid, 0u, PBVR_TAG_COUNT);
  float expected = k2 * wMax * integral;
  uint n = min((uint)floor(expected + RngUniform(&rc) - 0x1.0p-25f), j1);  // eq. 9
  uint tries = 0;
  for (uint j = j0; j < n; ++j) {
    RngStream rng = RngStart(seed, pass, gid, j, PBVR_TAG_PARTICLE);
    UniformBlock u;
    float x[3], s, detJ;
    int ok = 0;
    for (int a = 0; a < PBVR_MAX_ATTEMPTS && !ok; ++a, ++tries) {
      u = RngBlock(&rng);
      SampleCell(cd, u.u[0], u.u[1], u.u[2], x, &s, &detJ);
      ok = u.u[3] * bound < TauAt(cd, t, s) * detJ;
    }
    if (!ok) continue;
    Projection p = ProjectPoint(vp, x);
    float keep = p.weight / wMax;
    if (hardCore) keep = fmin(keep, HardCoreWeight(vp, p.depth) / (TauAt(cd, t, s) * wMax));
    UniformBlock v = RngBlock(&rng);
    if (!p.valid || v.u[0] >= keep) continue;  // perspective thinning
    *kept += Splat(vp, t, p, s, u.dither, zbuf);
  }
  return tries;
}

__kernel void GenerateProject(
    __global const float* points, __global const float* scalars, int cellScalars,
    __global const long* offsets, __global const int* conn, __global const uchar* kinds,
    __global const ulong* globalIds, __global const uint* workCell, __global const uint* workFirst,
    __global const uint* workLast, uint nWork,
    __global const float* majorant, __global const float* tauIntegral,
    __global const float* tauS, __global const float* tauV, int nTau,
    __global const float* colS, __global const float* colRGB, int nCol,
    __constant const ViewParams* vp, uint seed, uint firstPass, uint passCount, int countMode,
    int hardCore, __global ulong* zbuf, __global ulong* stats) {
  uint i = get_global_id(0);
  if (i >= nWork) return;
  uint c = workCell[i], j0 = workFirst[i], j1 = workLast[i];
  Tables t = {tauS, tauV, nTau, colS, colRGB, nCol};
  CellData cd;
  LoadCell(points, scalars, cellScalars, offsets, conn, kinds, c, t, &cd);
  float wMax;
  if (!CellViewBound(vp, cd.v, cd.n, &wMax)) return;  // the host's plan skips these already
  ulong gid = globalIds[c];
  long pixels = (long)vp->width * vp->height;
  uint candidates = 0, kept = 0;
  for (uint q = 0; q < passCount; ++q) {
    __global ulong* zb = zbuf + (long)q * pixels;
    if (countMode == PBVR_COUNT_POISSON)
      candidates += PoissonPass(vp, t, &cd, gid, majorant[c], wMax, seed, firstPass + q, j0, j1, hardCore, zb,
                                &kept);
    else
      candidates += RoundingPass(vp, t, &cd, gid, majorant[c], tauIntegral[c], wMax, seed, firstPass + q,
                                 j0, j1, hardCore, zb, &kept);
  }
  atom_add(&stats[0], (ulong)candidates);
  atom_add(&stats[1], (ulong)kept);
}
