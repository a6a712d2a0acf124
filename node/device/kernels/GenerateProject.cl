// Cell-by-cell particle generation and projection (Algorithm 3, streaming mode), all passes of a
// batch per visit, enumerated per block of PBVR_PASS_BLOCK passes in work proportional to the
// candidates (PassSampling.h). A plan entry is a cell and a range [j0, j1) of its per-pass candidate
// indices (the host splits big cells so work is balanced per particle); a work item runs
// PBVR_ITEMS_PER_WORK consecutive entries, less those VisitFilter.h finds without candidates.
// Particles are never stored: PBVR_LANES at a time they are sampled and projected in vector lanes
// (CandidateLanes.h), and each goes to its pass's z-buffer
// with a 64-bit min (atomic unless the device runs one thread), one batch later, so that its
// prefetched slot has arrived.
#include "CellShape.h"
#include "CandidateLanes.h"
#include "CellView.h"
#include "ColourField.h"
#include "FragmentPack.h"
#include "IsoparametricLanes.h"
#include "GenerateParams.h"
#include "PassSampling.h"
#include "PoissonLanes.h"
#include "PoissonSample.h"
#include "PyramidShape.h"
#include "Random.h"
#include "TetraRefinement.h"
#include "TransferLookup.h"
#include "ViewParams.h"
#include "VisitFilter.h"

#define PBVR_MAX_ATTEMPTS 4096
#define PBVR_STATS_PER_GROUP 8
#ifndef PBVR_ITEMS_PER_WORK
#define PBVR_ITEMS_PER_WORK 1  // plan entries per work item (ClDevice: more on CPU devices)
#endif
#ifdef PBVR_CLANG_PREFETCH
#define PBVR_PREFETCH(p) __builtin_prefetch(p, 1)  // for writing: the line comes exclusive
#define PBVR_PREFETCH_READ(p) __builtin_prefetch(p, 0)
#else
#define PBVR_PREFETCH(p) prefetch(p, 1)
#define PBVR_PREFETCH_READ(p) prefetch(p, 1)
#endif

typedef struct {
  float v[24], sv[8];
  int kind, n;
  float tauConst;   // cell data: tau~ of the cell's value; else -1
  float tetDetJ;
  TablePair tauPair;    // tau~'s segment at the cell's mean value, with its neighbour where the cell reaches it
  TableSegment colSeg;  // the colour table's segment at the cell's mean value (most samples fall there)
  int tauWide;          // the cell's values reach past tauPair: its lanes take the full lookup
  float lo, hi;         // the field's least and largest node value
  float lineT0, lineSlope;  // a hexahedron's or tetrahedron's majorant line t0 + slope (s - lo) (LinearMajorant.h); slope 0: none
#ifdef PBVR_COLOR_FIELD
  float cv[8];          // the colour field at the nodes (ColourField.h)
#endif
} CellData;

typedef struct {
  Breakpoints tau; __global const float* tauV; __global const float* tauMax;
  Breakpoints col; __global const float* colRGB;
} Tables;

PBVR_FN void LoadCell(__global const float* points, __global const float* scalars, int cellScalars,
                     __global const float* colorScalars, __global const long* offsets, __global const int* conn,
                     __global const uchar* kinds, __global const float* boundLine, uint c, Tables t, CellData* cd) {
  int meshKind = kinds[c];
  cd->n = CellNodeCount(meshKind);
  long o = offsets[c];
  for (int i = 0; i < cd->n; ++i) {
    int p = conn[o + i];
    cd->v[3 * i] = points[3 * p]; cd->v[3 * i + 1] = points[3 * p + 1]; cd->v[3 * i + 2] = points[3 * p + 2];
    cd->sv[i] = cellScalars ? scalars[c] : scalars[p];
  }
  cd->kind = SamplingKind(meshKind, cd->v);  // a collapsed hexahedron is sampled as a pyramid
  cd->tauConst = cellScalars ? PiecewiseLinearAt(t.tau, t.tauV, 1, 0, scalars[c]) : -1.0f;
  cd->tetDetJ = cd->kind == PBVR_KIND_TETRA ? TetraAbsDetJ(cd->v) : 0.0f;
  float mean = 0.0f;
  for (int i = 0; i < cd->n; ++i) mean += cd->sv[i];
  mean /= (float)cd->n;
  float lo = cd->sv[0], hi = cd->sv[0];
  for (int i = 1; i < cd->n; ++i) { lo = fmin(lo, cd->sv[i]); hi = fmax(hi, cd->sv[i]); }
  cd->tauPair = PairAt(t.tau, t.tauV, mean, lo, hi);
  cd->lo = lo; cd->hi = hi;
  cd->lineT0 = boundLine[2 * (size_t)c];
  cd->lineSlope = cd->kind == PBVR_KIND_HEXAHEDRON || cd->kind == PBVR_KIND_TETRA ? boundLine[2 * (size_t)c + 1] : 0.0f;
#ifdef PBVR_COLOR_FIELD
  float cmean = 0.0f;
  for (int i = 0; i < cd->n; ++i) {
    cd->cv[i] = PBVR_COLOR_CELLS ? colorScalars[c] : colorScalars[conn[o + i]];
    cmean += cd->cv[i];
  }
  cd->colSeg = SegmentAt(t.col, t.colRGB, 3, cmean / (float)cd->n);
#else
  cd->colSeg = SegmentAt(t.col, t.colRGB, 3, mean);
#endif
  const TablePair* g = &cd->tauPair;
  cd->tauWide = !(lo >= g->xa && hi < g->xc && lo > g->lo && hi < g->hi);
}

// A uniform reference point -> world position, field value, |det J|, colour value cs (ColourField.h:
// the colour field's, else the field value).
PBVR_FN void SampleCell(const CellData* cd, float u0, float u1, float u2, float x[3], float* s, float* detJ,
                        float* cs) {
  if (cd->kind == PBVR_KIND_TETRA) {
    float b[4];
    SampleUniformTetrahedron(u0, u1, u2, b);
    x[0] = x[1] = x[2] = 0.0f; *s = 0.0f;
    for (int i = 0; i < 4; ++i) {
      x[0] += b[i] * cd->v[3 * i]; x[1] += b[i] * cd->v[3 * i + 1]; x[2] += b[i] * cd->v[3 * i + 2];
      *s += b[i] * cd->sv[i];
    }
    *detJ = cd->tetDetJ;
#ifdef PBVR_COLOR_FIELD
    *cs = 0.0f;
    for (int i = 0; i < 4; ++i) *cs += b[i] * cd->cv[i];
#else
    *cs = *s;
#endif
    return;
  }
  if (cd->kind == PBVR_KIND_PYRAMID) {
    SamplePyramid(cd->v, cd->sv, u0, u1, u2, x, s, detJ);
#ifdef PBVR_COLOR_FIELD
    float xc[3], w;
    SamplePyramid(cd->v, cd->cv, u0, u1, u2, xc, cs, &w);
#else
    *cs = *s;
#endif
    return;
  }
  float r = u0, t = u1;
  if (cd->kind == PBVR_KIND_WEDGE) SampleUniformTriangle(u0, u1, &r, &t);
  EvalIsoparametric(cd->kind, cd->v, cd->sv, r, t, u2, x, s, detJ);
#ifdef PBVR_COLOR_FIELD
  *cs = IsoparametricColour(cd->kind, cd->cv, r, t, u2);
#else
  *cs = *s;
#endif
}

// Z-buffers are pixel-major: pass q of pixel i is zbuf[i * stride + q], so the passes of one cell's
// particles share cache lines and pages.
typedef struct {
  __global ulong* zbuf;
  int q;        // pass index within the batch
  uint stride;  // passes in the batch
} PassTarget;

#define PBVR_CANDIDATE_BATCH PBVR_LANES

// Particles written and the range of their pixel indices (so empty image regions need no compositing),
// and the last batch's depth tests, held back one batch so that their prefetched slots arrive meanwhile.
typedef struct {
  uint kept, lo, hi;
  intL keptL;        // CountSplats' share, per lane, reduced once by SplatTotals
  uintL loL, hiL;
  uint epoch;  // the batch's epoch since the z-buffers' last fill (FragmentPack.h)
  int n;
  __global ulong* slot[PBVR_CANDIDATE_BATCH];
  ulong frag[PBVR_CANDIDATE_BATCH];
} Splats;

PBVR_FN void CountSplat(Splats* s, int pixel) {
  s->kept += 1u;
  s->lo = min(s->lo, (uint)pixel);
  s->hi = max(s->hi, (uint)pixel);
}

// CountSplat for the kept lanes of a batch (pixel >= 0 where kept).
PBVR_FN void CountSplats(Splats* s, intL keep, intL pixel) {
  s->keptL -= keep;  // -1 where kept
  s->loL = min(s->loL, select((uintL)(0xFFFFFFFFu), as_uintL(pixel), keep));
  s->hiL = max(s->hiL, select((uintL)(0u), as_uintL(pixel), keep));
}

// The particles written and their pixel range, scalar and lane counts together.
PBVR_FN void SplatTotals(const Splats* s, uint* kept, uint* lo, uint* hi) {
  *kept = s->kept + (uint)SumOfLanes(s->keptL);
  *lo = min(s->lo, MinOfLanes(s->loL));
  *hi = max(s->hi, MaxOfLanes(s->hiL));
}

PBVR_FN __global ulong* PixelSlot(PassTarget z, int pixel) { return &z.zbuf[(long)pixel * z.stride + z.q]; }

PBVR_FN ulong ParticleFragment(Tables t, Projection p, float s, const float dither[3], uint epoch) {
  float col[3];
  PiecewiseLinearRGBAt(t.col, t.colRGB, s, col);
  uint rgb[3];
#ifdef PBVR_COLOR_FIELD
  for (int c = 0; c < 3; ++c) col[c] = NanColourChannel(t.col, t.colRGB, s, col[c], c);
#endif
  for (int c = 0; c < 3; ++c) rgb[c] = Quantize10(col[c], dither[c]);
  return PackFragment(epoch, p.depth, rgb[0], rgb[1], rgb[2]);
}

// The z-test: values only decrease, so a plain read skips most lost tests before the atomic.
// PBVR_SINGLE_WRITER (PoCL on one CPU thread, ClDevice.cpp): no other work item runs meanwhile, so a
// plain min and store, without a branch (the prefetch for writing already made the line exclusive).
PBVR_FN void DepthTest(__global ulong* slot, ulong f, ulong seen) {
#ifdef PBVR_SINGLE_WRITER
  *slot = min(*slot, f);
#else
  if (f < seen) atom_min(slot, f);
#endif
}

PBVR_FN void FlushDepthTests(Splats* s) {
  if (!s->n) return;  // n is 0 or a whole batch
#ifdef PBVR_BENCH_NO_DEPTH_TESTS  // benchmarks only (KernelLimits.h): the kernel without its z-buffer traffic
  s->n = 0;
  return;
#endif
  ulong seen[PBVR_CANDIDATE_BATCH];
#pragma unroll
  for (int k = 0; k < PBVR_CANDIDATE_BATCH; ++k) seen[k] = *s->slot[k];
#pragma unroll
  for (int k = 0; k < PBVR_CANDIDATE_BATCH; ++k) DepthTest(s->slot[k], s->frag[k], seen[k]);
  s->n = 0;
}

// Projects one accepted particle into its pass's z-buffer (if it lands in the image).
PBVR_FN void Splat(__constant const ViewParams* vp, Tables t, Projection p, float s, const float dither[3],
                   PassTarget z, Splats* splats) {
  int pixel = SplatPixel(vp, p);
  if (pixel < 0) return;
  __global ulong* slot = PixelSlot(z, pixel);
  DepthTest(slot, ParticleFragment(t, p, s, dither, splats->epoch), *slot);
  CountSplat(splats, pixel);
}

PBVR_FN float TauAt(const CellData* cd, Tables t, float s) {
  return cd->tauConst >= 0.0f ? cd->tauConst : PiecewiseLinearAt(t.tau, t.tauV, 1, 0, s);
}

typedef struct {  // one cell's share of a block of passes
  ulong gid;
  uint seed, block, w0, w1, j0, j1;  // passes block*B + [w0, w1), candidate indices [j0, j1)
  float lambda, wMax, bound;         // candidates per pass, perspective bound, tau|J| bound
  int qoff;                          // pass block*B + g is pass qoff + g of the batch
  uint stride;                       // passes in the batch
  ulong s;                           // the stratification uniform S / 2^64 where sGiven, else drawn
  ulong slots;                       // stratified: the grid slots of passes [w0, w1)
  int sGiven;
} CellBlock;

PBVR_FN PassTarget PassBuffer(__global ulong* zbuf, const CellBlock* b, int g) {
  PassTarget z = {zbuf, b->qoff + g, b->stride};
  return z;
}

// Candidates are gathered in batches of PBVR_CANDIDATE_BATCH and then processed stage by stage
// (sample, project, thin, splat), lane-parallel (CandidateLanes.h) where the stage allows. Same
// arithmetic, same bytes. A batch holds the candidates of up to PBVR_CANDIDATE_BATCH cells (each
// lane names its cell's slot), so that cells with few candidates share batches: when a cell's first
// candidate joins, its data are copied into the next slot (lane s of each field below), and a batch
// of several cells takes its lanes' data by one permute per field.
typedef struct {
  float v[12][PBVR_LANES], sv[4][PBVR_LANES];  // the cell's nodes 0-3
  float detJ[PBVR_LANES];                      // tetrahedra
#ifdef PBVR_COLOR_FIELD
  float cv[8][PBVR_LANES];                     // the colour field at the nodes (ColourField.h)
#endif
  float tauConst[PBVR_LANES];
  int tauWide[PBVR_LANES];
  float tauPair[8][PBVR_LANES];  // TablePair: xa, xb, xc, lo, hi, ya, yb, yc
  float colSeg[10][PBVR_LANES];  // TableSegment: x0, x1, lo, hi, y0[3], y1[3]
  float bound[PBVR_LANES], wMax[PBVR_LANES];
  uint key1[PBVR_LANES], ctr0[PBVR_LANES], ctr1[PBVR_LANES];  // RngStart's words that vary by cell
  int kind[PBVR_LANES];
  float vHi[12][PBVR_LANES], svHi[4][PBVR_LANES];  // nodes 4-7 (kinds other than tetrahedra)
  float slope[PBVR_LANES], lo[PBVR_LANES];  // a hexahedron's or tetrahedron's majorant line (CellData; bound holds t0)
} CellSlots;

typedef struct {
  int g[PBVR_CANDIDATE_BATCH];     // pass within the batch
  uint m[PBVR_CANDIDATE_BATCH];    // candidate index within the pass
  int slot[PBVR_CANDIDATE_BATCH];  // the lane's cell's slot
  int n, cells, tets;              // lanes filled, slots filled, all slots' cells are tetrahedra
  int kinds;                       // the slots' sampling kinds (bit k: kind k)
  uint key0, ctr3, stride;         // one seed, tag and pass count per visit
  int sequence;                    // stratified: positions from PassSequence.h
  SobolGroups sobol;               // filled where sequence
  CellSlots f;
} CandidateBatch;

// Copies cell (cd, b) into the batch's next slot (the first when no lane is filled). Nothing in a slot
// depends on the block of passes, so a cell keeps its slot from block to block of a visit.
PBVR_FN int InsertCell(CandidateBatch* cb, int n, const CellData* cd, const CellBlock* b) {
  if (n == 0) cb->cells = 0;
  int s = cb->cells++;
  int tet = cd->kind == PBVR_KIND_TETRA;
  cb->tets = (s == 0 || cb->tets) && tet;
  cb->kinds = (s == 0 ? 0 : cb->kinds) | PBVR_KIND_BIT(cd->kind);
  CellSlots* f = &cb->f;
  if (tet) {
#pragma unroll
    for (int i = 0; i < 12; ++i) f->v[i][s] = cd->v[i];
#pragma unroll
    for (int i = 0; i < 4; ++i) f->sv[i][s] = cd->sv[i];
    f->detJ[s] = cd->tetDetJ;
    f->slope[s] = cd->lineSlope;
    f->lo[s] = cd->lo;
  } else {  // all 8 nodes, a wedge's last two as 0 (IsoparametricLanes.h weighs them 0)
#pragma unroll
    for (int i = 0; i < 12; ++i) f->v[i][s] = cd->v[i];
#pragma unroll
    for (int i = 0; i < 4; ++i) f->sv[i][s] = cd->sv[i];
#pragma unroll
    for (int i = 0; i < 12; ++i) f->vHi[i][s] = 12 + i < 3 * cd->n ? cd->v[12 + i] : 0.0f;
#pragma unroll
    for (int i = 0; i < 4; ++i) f->svHi[i][s] = 4 + i < cd->n ? cd->sv[4 + i] : 0.0f;
    f->slope[s] = cd->lineSlope;
    f->lo[s] = cd->lo;
  }
#ifdef PBVR_COLOR_FIELD
#pragma unroll
  for (int i = 0; i < 8; ++i) f->cv[i][s] = i < cd->n ? cd->cv[i] : 0.0f;
#endif
  f->kind[s] = cd->kind;
  f->tauConst[s] = cd->tauConst;
  f->tauWide[s] = cd->tauWide ? -1 : 0;
  StorePair(f->tauPair, s, &cd->tauPair);
  StoreSegment(f->colSeg, s, &cd->colSeg);
  f->bound[s] = b->bound;
  f->wMax[s] = b->wMax;
  RngStream r = RngStart(b->seed, b->block * PBVR_PASS_BLOCK - (uint)b->qoff, b->gid, 0u, PBVR_TAG_PARTICLE);
  f->key1[s] = r.key.v[1]; f->ctr0[s] = r.ctr.v[0]; f->ctr1[s] = r.ctr.v[1];
  cb->key0 = r.key.v[0]; cb->ctr3 = r.ctr.v[3]; cb->stride = b->stride;
  return s;
}

// A batch's cell data per lane, taken from the slots where the lane code uses them (CellV, CellSv,
// ...): a batch of one slot broadcasts its fields, several permute them (SlotLanes). Held as
// vectors for a whole batch, the ~45 fields outnumber the vector registers and go to the stack.
typedef struct {
  const CellSlots* f;
  intL idx;             // the lane's slot (lanes past n: slot 0)
  int one;              // the batch holds one slot (broadcast, no permutes)
  int tets;             // every lane's cell is a tetrahedron (the slots' v, sv, detJ hold them)
  int kinds;            // the batch's sampling kinds (bit k: kind k)
  int lines;            // some lane has a majorant line t0 + slope (s - lo) (a hexahedron's or tetrahedron's)
  uint key0;
  uint stride;
} LaneCells;

#define PBVR_SLOT(c, field) SlotLanes((c)->f->field, (c)->one, (c)->idx)
#define PBVR_SLOT_UINT(c, field) SlotUintLanes((c)->f->field, (c)->one, (c)->idx)
// Node i's coordinate k = i % 3 (i < 24), scalar value and colour value (i < 8): nodes 4-7 only in
// batches not only of tetrahedra.
PBVR_FN floatL CellV(const LaneCells* c, int i) { return i < 12 ? PBVR_SLOT(c, v[i]) : PBVR_SLOT(c, vHi[i - 12]); }
PBVR_FN floatL CellSv(const LaneCells* c, int i) { return i < 4 ? PBVR_SLOT(c, sv[i]) : PBVR_SLOT(c, svHi[i - 4]); }
#ifdef PBVR_COLOR_FIELD
PBVR_FN floatL CellCv(const LaneCells* c, int i) { return PBVR_SLOT(c, cv[i]); }
#endif
PBVR_FN intL CellKind(const LaneCells* c) { return SlotIntLanes(c->f->kind, c->one, c->idx); }
PBVR_FN floatL CellDetJ(const LaneCells* c) { return PBVR_SLOT(c, detJ); }  // tetrahedra
PBVR_FN floatL CellSlope(const LaneCells* c) { return PBVR_SLOT(c, slope); }  // used only where `lines`
PBVR_FN floatL CellLo(const LaneCells* c) { return PBVR_SLOT(c, lo); }
PBVR_FN floatL CellBound(const LaneCells* c) { return PBVR_SLOT(c, bound); }  // tau|J| bound (a line's t0)
PBVR_FN floatL CellWMax(const LaneCells* c) { return PBVR_SLOT(c, wMax); }    // perspective bound
PBVR_FN floatL CellTauConst(const LaneCells* c) { return PBVR_SLOT(c, tauConst); }  // >= 0: tau~ (cell data)

PBVR_FN LaneCells LaneCellsOf(const CandidateBatch* cb, int n, int one) {
  LaneCells c;
  c.f = &cb->f;
  c.idx = select((intL)(0), vloadL(0, cb->slot), PBVR_LANE_INDEX < n);
  c.one = one;
  c.tets = cb->tets;
  c.kinds = cb->kinds;
  c.lines = 0;
  if (c.tets || (c.kinds & (PBVR_KIND_BIT(PBVR_KIND_HEXAHEDRON) | PBVR_KIND_BIT(PBVR_KIND_TETRA))))
    c.lines = one ? cb->f.slope[0] != 0.0f : AnyLanes(CellSlope(&c) != 0.0f);
  c.key0 = cb->key0;
  c.stride = cb->stride;
  return c;
}

// The batch's uniforms per lane (lanes past n take lane 0's pass and index: valid uniforms, never
// splatted): stratified, Sobol' point G of PassSequence.h XORed with RngBlock of RngStart(seed, 0,
// cell, m, PBVR_TAG_SCRAMBLE); independent, RngBlock of RngStart(seed, G, cell, m, PBVR_TAG_PARTICLE).
PBVR_FN UniformBlockLanes UniformLanes(const LaneCells* c, const CandidateBatch* cb, int n) {
  intL live = PBVR_LANE_INDEX < n;
  uintL G = PBVR_SLOT_UINT(c, key1) + as_uintL(select((intL)(cb->g[0]), vloadL(0, cb->g), live));
  uintL m = select((uintL)(cb->m[0]), vloadL(0, cb->m), live);
  if (cb->sequence) {  // PassSequence.h: Sobol' point G, shifted per (cell, m)
    uintL w[4];
    if (c->one && AllLanes(m == (uintL)(cb->m[0]))) {  // one cell and one m: one shift for all lanes
      philox4x32_key_t k = {{c->key0, 0u}};
      philox4x32_ctr_t q = {{c->f->ctr0[0], c->f->ctr1[0], cb->m[0], PBVR_TAG_SCRAMBLE << 24}};
      philox4x32_ctr_t o = philox4x32(q, k);
      #pragma unroll
      for (int i = 0; i < 4; ++i) w[i] = (uintL)(o.v[i]);
    } else {
      uintL key[2] = {(uintL)(c->key0), (uintL)(0u)};
      uintL ctr[4] = {PBVR_SLOT_UINT(c, ctr0), PBVR_SLOT_UINT(c, ctr1), m, (uintL)(PBVR_TAG_SCRAMBLE << 24)};
      RngWordsLanes(key, ctr, w);
    }
    XorSobolWordsLanes(G, w, &cb->sobol);
    return UniformsOfWordsLanes(w);
  }
  uintL key[2] = {(uintL)(c->key0), G};
  uintL ctr[4] = {PBVR_SLOT_UINT(c, ctr0), PBVR_SLOT_UINT(c, ctr1), m, (uintL)(cb->ctr3)};
  return RngBlockLanes(key, ctr);
}

typedef struct {  // a batch's sampled points in lanes
  floatL x0, x1, x2, s, detJ;
  floatL cs;  // the colour value (ColourField.h)
} SampleLanes;

// Node k of the n (at most 8) with probability t_k / sum t, by the uniform u, and u's remainder
// within t_k (a uniform again, for the thinning): the majorant lines' choice of a node.
PBVR_FN intL PickNodeLanes(const floatL* t, int n, floatL u, floatL* rest) {
  floatL acc = t[0];
  #pragma unroll
  for (int k = 1; k < n; ++k) acc += t[k];
  floatL r = u * acc;
  intL node = (intL)(n - 1), chosen = (intL)(0);
  floatL below = (floatL)(0.0f), width = t[n - 1];
  acc = (floatL)(0.0f);
  #pragma unroll
  for (int k = 0; k < n - 1; ++k) {
    floatL next = acc + t[k];
    intL pick = ~chosen & (r < next);
    node = select(node, (intL)(k), pick);
    below = select(below, acc, pick);
    width = select(width, t[k], pick);
    chosen |= pick;
    acc = next;
  }
  below = select(acc, below, chosen);  // the last node: everything below it
  *rest = fmin(fmax((r - below) / width, 0.0f), 0x1.fffffep-1f);
  return node;
}

// Barycentrics lb of the lanes whose tetrahedron has a majorant line (returned mask), drawn with
// density proportional to the line t0 + slope (s - lo) = sum_k b_k t_k, t_k the line at node k
// (s is linear in b): node k with probability t_k / sum t (by u3, whose remainder within t_k stays a
// uniform for the thinning), then b_k = 1 - tau with tau ~ Beta(3, 2), density 12 tau^2 (1 - tau)
// (the density prop. to b_k along the cone from node k), by inverting F(tau) = 4 tau^3 - 3 tau^4 at
// u2 with Newton's method (in e = 1 - tau above u2 = 1/2, where F is flat), and the other three
// nodes tau times a uniform point of the opposite face (by u0, u1). The other lanes' uniforms are
// left as they were.
PBVR_FN intL TetraLineLanes(const LaneCells* c, floatL u[4], floatL lb[4]) {
  floatL slope = CellSlope(c), bound = CellBound(c), lo = CellLo(c);
  intL line = slope != 0.0f;
  if (!c->tets) line &= CellKind(c) == PBVR_KIND_TETRA;
  floatL t[4], rest;
  #pragma unroll
  for (int k = 0; k < 4; ++k) t[k] = fmax(bound + slope * (CellSv(c, k) - lo), 0.0f);
  intL node = PickNodeLanes(t, 4, u[3], &rest);
  u[3] = select(u[3], rest, line);
  // tau ~ Beta(3, 2) from u2: Newton on F(tau) = u2 from cbrt(u2 / 4) below 1/2, on
  // 1 - F = 6 e^2 - 8 e^3 + 3 e^4 = 1 - u2 from sqrt((1 - u2) / 6) above.
  // Each lane iterates only its own side, y = tau or e, by one expression whose operations are, lane
  // by lane, those of its side's step, in the same a b + c forms (fused or not as the compiler
  // contracts them), so the bits are those of iterating both sides and keeping one:
  //   tau: y - (y^2 y (4 - 3 y) - u2) / (12 y^2 (1 - y)),
  //   e:   y - (y^2 ((6 - 8 y) + 3 y^2) - (1 - u2)) / (12 y (1 - y) (1 - y)).
  intL upper = u[2] >= 0.5f;
  floatL y = select(cbrt(u[2] * 0.25f), sqrt((1.0f - u[2]) * (1.0f / 6.0f)), upper);
  floatL c1 = select((floatL)(0.0f), (floatL)(3.0f), upper), c2 = select((floatL)(-3.0f), (floatL)(-8.0f), upper);
  floatL c3 = select((floatL)(4.0f), (floatL)(6.0f), upper), target = select(u[2], 1.0f - u[2], upper);
  #pragma unroll
  for (int i = 0; i < 4; ++i) {
    floatL y2 = y * y, m = 1.0f - y;
    floatL p = c1 * y2 + (c2 * y + c3);  // tau: 0 y^2 + (4 - 3 y), exactly 4 - 3 y
    floatL num = select(y2 * y, y2, upper) * p - target;
    floatL d = 12.0f * select(y2, y, upper) * m;
    d = select(d, d * m, upper);
    y = select(y, y - num / d, d > 0.0f);
  }
  floatL tau = clamp(select(y, 1.0f - y, upper), 0.0f, 1.0f);
  floatL bk = clamp(select(1.0f - tau, y, upper), 0.0f, 1.0f);
  // A uniform point of the face: (1 - a - b, a, b) by folding the unit square.
  intL fold = u[0] + u[1] > 1.0f;
  floatL a = select(u[0], 1.0f - u[0], fold), bb = select(u[1], 1.0f - u[1], fold);
  floatL face[3] = {tau * (1.0f - a - bb), tau * a, tau * bb};
  #pragma unroll
  for (int i = 0; i < 4; ++i) {
    intL j = (i - node + 3) & 3;  // node i's place on the face opposite `node` (3: node itself)
    lb[i] = select(select(select(face[2], face[1], j == 1), face[0], j == 0), bk, j == 3);
  }
  return line;
}

// tline: the lanes whose barycentrics lb TetraLineLanes drew; the others uniform from u0..u2.
PBVR_FN SampleLanes SampleTetraLanes(const LaneCells* c, floatL u0, floatL u1, floatL u2, intL tline,
                                     const floatL lb[4]) {
  floatL b[4];
  SampleUniformTetrahedronLanes(u0, u1, u2, b);
  if (AnyLanes(tline)) {
    #pragma unroll
    for (int i = 0; i < 4; ++i) b[i] = select(b[i], lb[i], tline);
  }
  SampleLanes r;
  r.x0 = r.x1 = r.x2 = r.s = (floatL)(0.0f);
  #pragma unroll
  for (int i = 0; i < 4; ++i) {
    r.x0 += b[i] * CellV(c, 3 * i); r.x1 += b[i] * CellV(c, 3 * i + 1); r.x2 += b[i] * CellV(c, 3 * i + 2);
    r.s += b[i] * CellSv(c, i);
  }
  r.detJ = CellDetJ(c);
#ifdef PBVR_COLOR_FIELD
  r.cs = (floatL)(0.0f);
  #pragma unroll
  for (int i = 0; i < 4; ++i) r.cs += b[i] * CellCv(c, i);
#else
  r.cs = r.s;
#endif
  return r;
}

// Batches not only of tetrahedra: the others by IsoparametricLanes.h, each lane its kind's form.
// Not inlined, and given copies of the nodes, so that the tetrahedra's lane code keeps its registers.
typedef struct {
  floatL v[24], sv[8];
#ifdef PBVR_COLOR_FIELD
  floatL cv[8];
#endif
  intL kind;
  int kinds;
} IsoparametricCells;

PBVR_NOINLINE void SampleMixedLanes(const IsoparametricCells* c, floatL u0, floatL u1, floatL u2, SampleLanes* out) {
  floatL x[3];
  SampleIsoparametricLanes(c->v, c->sv, c->kind, c->kinds, u0, u1, u2, x, &out->s, &out->detJ);
  out->x0 = x[0]; out->x1 = x[1]; out->x2 = x[2];
#ifdef PBVR_COLOR_FIELD
  // The colour field with the same shape functions: the same map with the colour values as nodes.
  floatL xc[3], w;
  SampleIsoparametricLanes(c->v, c->cv, c->kind, c->kinds, u0, u1, u2, xc, &out->cs, &w);
#else
  out->cs = out->s;
#endif
}

// Any kinds: tetrahedra in lanes as above, the other kinds by SampleMixedLanes.
PBVR_FN SampleLanes SampleCellLanes(const LaneCells* c, const floatL uL[3], int n, intL tline, const floatL lb[4]) {
  if (c->tets) return SampleTetraLanes(c, uL[0], uL[1], uL[2], tline, lb);
  IsoparametricCells iso;
  for (int i = 0; i < 24; ++i) iso.v[i] = CellV(c, i);
  for (int i = 0; i < 8; ++i) iso.sv[i] = CellSv(c, i);
#ifdef PBVR_COLOR_FIELD
  for (int i = 0; i < 8; ++i) iso.cv[i] = CellCv(c, i);
#endif
  iso.kind = CellKind(c);
  iso.kinds = c->kinds;
  SampleLanes r;
  SampleMixedLanes(&iso, uL[0], uL[1], uL[2], &r);
  if (c->kinds & PBVR_KIND_BIT(PBVR_KIND_TETRA)) {
    SampleLanes t = SampleTetraLanes(c, uL[0], uL[1], uL[2], tline, lb);
    intL tet = CellKind(c) == PBVR_KIND_TETRA;
    r.x0 = select(r.x0, t.x0, tet); r.x1 = select(r.x1, t.x1, tet); r.x2 = select(r.x2, t.x2, tet);
    r.s = select(r.s, t.s, tet); r.detJ = select(r.detJ, t.detJ, tet); r.cs = select(r.cs, t.cs, tet);
  }
  return r;
}

// tau~ of the lanes: the lane's cell value (cell data), else its cell's tau pair, and the full
// lookup in lanes outside it (or whose cell reaches past it).
PBVR_FN floatL TauLanes(const LaneCells* c, Tables t, floatL s) {
  floatL tauConst = CellTauConst(c);
  intL given = tauConst >= 0.0f;
  if (c->one ? c->f->tauConst[0] >= 0.0f : AllLanes(given)) return tauConst;
  PairLanes pair = PairSlotLanes(c->f->tauPair, c->one, c->idx);
  intL in = InPairLanes(&pair, s) & ~SlotIntLanes(c->f->tauWide, c->one, c->idx);
  floatL tau = PairLerpLanes(&pair, s);
  if (!AllLanes(in | given)) tau = select(PiecewiseLinearAtLanes(t.tau, t.tauV, 1, 0, s), tau, in);
  return select(tau, tauConst, given);
}

// Hexahedra with a majorant line (LinearMajorant.h): the candidate's reference point drawn with density
// proportional to t0 + slope (s(xi) - lo) = sum_k N_k(xi) t_k, t_k the line at node k: node k with
// probability t_k / sum t (by u3, whose remainder within t_k stays a uniform for the thinning), then
// each axis with density 2 xi where node k's coordinate is 1, else 2 (1 - xi): xi = sqrt(u) or
// 1 - sqrt(u). Returns the lanes it applies to; the others' uniforms are left as they were.
PBVR_FN intL LinearMajorantLanes(const LaneCells* c, floatL u[4]) {
  floatL slope = CellSlope(c), bound = CellBound(c), lo = CellLo(c);
  intL line = (CellKind(c) == PBVR_KIND_HEXAHEDRON) & (slope != 0.0f);
  floatL t[8];
  #pragma unroll
  for (int k = 0; k < 8; ++k) t[k] = fmax(bound + slope * (CellSv(c, k) - lo), 0.0f);
  floatL rest;
  intL node = PickNodeLanes(t, 8, u[3], &rest);
  // VTK's node order: node k sits at (((k + 1) >> 1) & 1, (k >> 1) & 1, k >> 2).
  intL bit[3] = {((node + 1) >> 1) & 1, (node >> 1) & 1, node >> 2};
  #pragma unroll
  for (int i = 0; i < 3; ++i) {
    floatL q = sqrt(u[i]);
    u[i] = select(u[i], select(1.0f - q, q, bit[i] != 0), line);
  }
  u[3] = select(u[3], rest, line);
  return line;
}

// The fragments' colour codes: the lane's colour segment, the full lookup in lanes where a lane with
// a pixel is outside it (the others are never used), quantization in lanes.
PBVR_FN void ColourCodes(Tables t, const LaneCells* c, floatL s, intL pixel, const floatL dither[3], uintL rgb[3]) {
  SegmentLanes seg = SegmentSlotLanes(c->f->colSeg, c->one, c->idx);
  intL in = InSegmentLanes(&seg, s) | (pixel < 0);
  floatL col[3], w = SegmentWeightLanes(&seg, s);
  #pragma unroll
  for (int k = 0; k < 3; ++k) col[k] = SegmentLerpRGBLanes(&seg, w, k);
  if (!AllLanes(in)) {
    floatL full[3];
    PiecewiseLinearRGBAtLanes(t.col, t.colRGB, s, full);
    #pragma unroll
    for (int k = 0; k < 3; ++k) col[k] = select(full[k], col[k], in);
  }
#ifdef PBVR_COLOR_FIELD
  intL nan = isnan(s);
  if (AnyLanes(nan)) {
    #pragma unroll
    for (int k = 0; k < 3; ++k) col[k] = select(col[k], (floatL)(t.colRGB[3 * t.col.n + k]), nan);
  }
#endif
  #pragma unroll
  for (int k = 0; k < 3; ++k) rgb[k] = Quantize10Lanes(col[k], dither[k]);
}

// Samples, projects, thins and splats the batch's first n candidates.
PBVR_FN void FlushLanes(__constant const ViewParams* vp, Tables t, const LaneCells* c, int hardCore,
                        __global ulong* zbuf, const CandidateBatch* cb, int n, Splats* splats) {
  UniformBlockLanes u = UniformLanes(c, cb, n);
  intL line = (intL)(0), tline = (intL)(0);
  floatL lb[4] = {(floatL)(0.0f), (floatL)(0.0f), (floatL)(0.0f), (floatL)(0.0f)};
  if (c->lines) {
    if (c->kinds & PBVR_KIND_BIT(PBVR_KIND_TETRA)) tline = TetraLineLanes(c, u.u, lb);
    if (c->kinds & PBVR_KIND_BIT(PBVR_KIND_HEXAHEDRON)) line = LinearMajorantLanes(c, u.u);
    line |= tline;
  }
  SampleLanes x = SampleCellLanes(c, u.u, n, tline, lb);
  ProjectionLanes p = ProjectPointLanes(vp, x.x0, x.x1, x.x2);
  intL pixelL = SplatPixelLanes(vp, p);
  // Kept with probability tau*w*|J| / (tau|J|max * wMax), a hexahedron's line t(s) in place of tau|J|max.
  floatL tw = TauLanes(c, t, x.s) * p.weight;
  if (hardCore) tw = fmin(tw, HardCoreWeightLanes(vp, p.depth));
  floatL bound = CellBound(c);
  if (c->lines) bound = select(bound, bound + CellSlope(c) * (x.s - CellLo(c)), line);
  intL keep = (PBVR_LANE_INDEX < n) & (pixelL >= 0) &
              (u.u[3] * bound * CellWMax(c) < tw * x.detJ);  // thinning, on the image
  pixelL = select((intL)(-1), pixelL, keep);
  // Every lane gets a slot, prefetched now, its depth test one batch later (FlushDepthTests): a
  // dropped lane's is the batch's first slot (pixel 0, pass 0), tested with the empty fragment.
  intL passL = select((intL)(0), vloadL(0, cb->g), keep);  // kept: in [0, stride)
  long index[PBVR_CANDIDATE_BATCH];  // PixelSlot in lanes
  vstoreL(convert_longL(max(pixelL, 0)) * (long)c->stride + convert_longL(passL), 0, index);
#ifdef PBVR_BENCH_CACHED_DEPTH_TESTS  // benchmarks only (KernelLimits.h): every slot in the first 256 KB
  for (int k = 0; k < PBVR_CANDIDATE_BATCH; ++k) index[k] &= 0x7FFF;
#endif
#ifndef PBVR_BENCH_NO_DEPTH_TESTS
  #pragma unroll
  for (int k = 0; k < PBVR_CANDIDATE_BATCH; ++k) PBVR_PREFETCH(zbuf + index[k]);
#endif
  uintL rgb[3];
  ColourCodes(t, c, x.cs, pixelL, u.dither, rgb);
  ulongL frag = (ulongL)(EpochTag(splats->epoch)) | (convert_ulongL(DepthKeyLanes(p.depth)) << 30) |
                convert_ulongL((rgb[0] << 20) | (rgb[1] << 10) | rgb[2]);  // PackFragment in lanes
  frag = select((ulongL)(PBVR_EMPTY_FRAGMENT), frag, convert_longL(keep));
  FlushDepthTests(splats);  // the previous batch's slots have had this batch's time to arrive
  vstoreL(frag, 0, splats->frag);
  #pragma unroll
  for (int k = 0; k < PBVR_CANDIDATE_BATCH; ++k) splats->slot[k] = zbuf + index[k];
  splats->n = PBVR_CANDIDATE_BATCH;
  CountSplats(splats, keep, pixelL);
}

// A batch of one cell (its data broadcast) and a batch of several: two copies of the lane code.
PBVR_NOINLINE void FlushCandidates(__constant const ViewParams* vp, const Tables* t, int hardCore, __global ulong* zbuf,
                                   const CandidateBatch* cb, int n, Splats* splats) {
  LaneCells c = LaneCellsOf(cb, n, 1);
  FlushLanes(vp, *t, &c, hardCore, zbuf, cb, n, splats);
}

PBVR_NOINLINE void FlushCells(__constant const ViewParams* vp, const Tables* t, int hardCore, __global ulong* zbuf,
                              const CandidateBatch* cb, int n, Splats* splats) {
  LaneCells c = LaneCellsOf(cb, n, 0);
  FlushLanes(vp, *t, &c, hardCore, zbuf, cb, n, splats);
}

PBVR_FN void FlushBatch(__constant const ViewParams* vp, const Tables* t, int hardCore, __global ulong* zbuf,
                        const CandidateBatch* cb, int n, Splats* splats) {
  if (cb->cells == 1) FlushCandidates(vp, t, hardCore, zbuf, cb, n, splats);
  else FlushCells(vp, t, hardCore, zbuf, cb, n, splats);
}

// The candidates left in the batch (the end of a work item).
PBVR_FN void FlushPending(__constant const ViewParams* vp, const Tables* t, int hardCore, __global ulong* zbuf,
                          CandidateBatch* cb, Splats* splats) {
  if (cb->n > 0) FlushBatch(vp, t, hardCore, zbuf, cb, cb->n, splats);
  cb->n = cb->cells = 0;
}

// Adds candidate (g, m) of cell block (cd, b) at lane n (g: the pass within the block), the cell
// taking a slot at its first candidate (*slot < 0 until then; it keeps it for its next blocks); a
// full batch is processed at once, and the cell keeps slot 0 if it had it (else it takes a slot
// again at its next candidate). n and slot are the enumerators' registers.
PBVR_FN void PushCandidate(__constant const ViewParams* vp, const Tables* t, const CellData* cd, const CellBlock* b,
                          int hardCore, __global ulong* zbuf, CandidateBatch* cb, int* n, int* slot, int g, uint m,
                          Splats* kept) {
  if (*slot < 0) *slot = InsertCell(cb, *n, cd, b);
  cb->g[*n] = g + b->qoff;
  cb->m[*n] = m;
  cb->slot[*n] = *slot;
  if (++*n < PBVR_CANDIDATE_BATCH) return;
  FlushBatch(vp, t, hardCore, zbuf, cb, PBVR_CANDIDATE_BATCH, kept);
  *n = 0;
  if (*slot == 0) {
    cb->cells = 1;
    cb->tets = cb->f.kind[0] == PBVR_KIND_TETRA;
    cb->kinds = PBVR_KIND_BIT(cb->f.kind[0]);
  } else {
    *slot = -1;
  }
}

// Means of 10 and more (both schemes): each pass's count by PTRS, independently, PBVR_LANES passes
// at a time (PoissonLanes.h).
PBVR_NOINLINE uint LargeMeanBlock(__constant const ViewParams* vp, Tables t, const CellData* cd, const CellBlock* b,
                           int hardCore, __global ulong* zbuf, CandidateBatch* cb, Splats* kept, int* slot) {
  uint n = 0;
  int batched = cb->n;
  PtrsParams q = PtrsStart((double)b->lambda);  // as SamplePoisson's, once for the block's passes
  uint base = b->block * PBVR_PASS_BLOCK;
  for (int g0 = (int)b->w0; g0 < (int)b->w1; g0 += PBVR_LANES) {
    int first[PBVR_LANES];  // < 0: the scalar sampler's
    vstoreL(q.lambda < PBVR_PTRS_LANES_MAX_MEAN ? PtrsFirstAttemptLanes(&q, b->seed, base + (uint)g0, b->gid)
                                                : (intL)(-1), 0, first);
    for (int g = g0; g < min(g0 + PBVR_LANES, (int)b->w1); ++g) {
      uint count = (uint)first[g - g0];
      if (first[g - g0] < 0) {
        RngStream rc = RngStart(b->seed, base + (uint)g, b->gid, 0u, PBVR_TAG_COUNT);
        count = SamplePoissonPtrsWith(&q, &rc);
      }
      for (uint m = b->j0; m < min(count, b->j1); ++m) {
        PushCandidate(vp, &t, cd, b, hardCore, zbuf, cb, &batched, slot, g, m, kept);
        ++n;
      }
    }
  }
  cb->n = batched;  // the block's lanes wait in the batch for the next cells'
  return n;
}

// Stratified counts, mean below 10: candidate m exists in the passes whose grid value exceeds F(m).
PBVR_NOINLINE uint StratifiedBlock(__constant const ViewParams* vp, Tables t, const CellData* cd, const CellBlock* b,
                            int hardCore, __global ulong* zbuf, CandidateBatch* cb, Splats* kept, int* slot) {
  ulong s = b->s;
  if (!b->sGiven) {
    RngStream rs = RngStart(b->seed, b->block, b->gid, 0u, PBVR_TAG_BLOCK_COUNT);
    s = RngUniform64(&rs);
  }
  PoissonTail c = PoissonTailStart(b->lambda);
  while (c.m < b->j0 && c.m < PBVR_MAX_SMALL_COUNT) PoissonTailAdvance(&c);
  uint n = 0;
  int batched = cb->n;
  for (; c.m < b->j1 && c.m < PBVR_MAX_SMALL_COUNT; PoissonTailAdvance(&c)) {
    PassRanges r = StratifiedPassesAbove(TailMeasure(c.Q), s);
    ulong bits = (SlotBits(r.lo0, r.hi0) | SlotBits(r.lo1, r.hi1)) & b->slots;
    if (!bits) break;  // the slots with count > m only shrink as m grows: none of the batch's passes is left
    for (; bits; bits &= bits - 1ul) {
      PushCandidate(vp, &t, cd, b, hardCore, zbuf, cb, &batched, slot, PassSlot(LowestBit(bits)), c.m, kept);
      ++n;
    }
  }
  cb->n = batched;  // the block's lanes wait in the batch for the next cells'
  return n;
}

// Independent counts, mean below 10: passes with candidates by geometric gaps.
PBVR_NOINLINE uint IndependentBlock(__constant const ViewParams* vp, Tables t, const CellData* cd, const CellBlock* b,
                             int hardCore, __global ulong* zbuf, CandidateBatch* cb, Splats* kept, int* slot) {
  uint n = 0;
  int batched = cb->n;
  for (PassGaps it = PassGapsStart(b->seed, b->block, b->gid, b->lambda); it.g < (int)b->w1;
       PassGapsNext(&it, it.g + 1)) {
    if (it.g < (int)b->w0) continue;
    for (uint m = b->j0; m < min(it.count, b->j1); ++m) {
      PushCandidate(vp, &t, cd, b, hardCore, zbuf, cb, &batched, slot, it.g, m, kept);
      ++n;
    }
  }
  cb->n = batched;  // the block's lanes wait in the batch for the next cells'
  return n;
}

// Thinning: each pass's candidates ~ Poisson(majorant), each kept with probability rho|J| / majorant.
PBVR_FN uint PoissonBlock(__constant const ViewParams* vp, Tables t, const CellData* cd, CellBlock* b,
                         float majorant, int stratified, int hardCore, __global ulong* zbuf, CandidateBatch* cb,
                         Splats* kept, int* slot) {
  double lambda = (double)(vp->pixelScale * vp->pixelScale) * (double)b->wMax * (double)majorant;
  if (!(lambda > 0.0)) return 0u;
  b->lambda = (float)lambda;
  // tau_max * |J|_max, or the line's t0 (its candidates' majorant is t0 + slope (s - lo))
  b->bound = cd->lineSlope != 0.0f ? cd->lineT0 : majorant / SamplingVolume(cd->kind);
  if (lambda >= 10.0) return LargeMeanBlock(vp, t, cd, b, hardCore, zbuf, cb, kept, slot);
  if (stratified) return StratifiedBlock(vp, t, cd, b, hardCore, zbuf, cb, kept, slot);
  return IndependentBlock(vp, t, cd, b, hardCore, zbuf, cb, kept, slot);
}

// The paper's scheme: n = eq. 9 rounding of the expected count, positions by rejection against the
// cell's bound of tau|J|, then perspective thinning.
PBVR_NOINLINE uint RoundingPass(__constant const ViewParams* vp, Tables t, const CellData* cd, ulong gid,
                         float majorant, float integral, float wMax, uint seed, uint pass, uint j0,
                         uint j1, int hardCore, PassTarget zbuf, Splats* kept) {
  float k2 = vp->pixelScale * vp->pixelScale;
  float bound = majorant / SamplingVolume(cd->kind);  // tau_max * |J|_max
  if (cd->lineSlope != 0.0f) bound = cd->lineT0 + fmax(cd->lineSlope * (cd->hi - cd->lo), 0.0f);  // the line's top
  RngStream rc = RngStart(seed, pass, gid, 0u, PBVR_TAG_COUNT);
  float expected = k2 * wMax * integral;
  float whole = floor(expected);  // eq. 9, rounding up with probability frac(expected) exactly (64-bit uniform)
  uint n = min((uint)whole + (RngUniform64(&rc) < (ulong)((expected - whole) * 0x1p64f) ? 1u : 0u), j1);
  uint tries = 0;
  for (uint j = j0; j < n; ++j) {
    RngStream rng = RngStart(seed, pass, gid, j, PBVR_TAG_PARTICLE);
    UniformBlock u;
    float x[3], s, detJ, cs;
    int ok = 0;
    for (int a = 0; a < PBVR_MAX_ATTEMPTS && !ok; ++a, ++tries) {
      u = RngBlock(&rng);
      SampleCell(cd, u.u[0], u.u[1], u.u[2], x, &s, &detJ, &cs);
      ok = u.u[3] * bound < TauAt(cd, t, s) * detJ;
    }
    if (!ok) continue;
    Projection p = ProjectPoint(vp, x);
    float keep = p.weight / wMax;
    if (hardCore) keep = fmin(keep, HardCoreWeight(vp, p.depth) / (TauAt(cd, t, s) * wMax));
    UniformBlock v = RngBlock(&rng);
    if (!p.valid || v.u[0] >= keep) continue;  // perspective thinning
    Splat(vp, t, p, cs, u.dither, zbuf, kept);
  }
  return tries;
}

// All blocks of passes [firstPass, firstPass + passCount) of one cell (or subdivided child).
// sMode PBVR_S_CHILD: childS is the cell's own uniform for stratified counts (subdivided children),
// rotated per block; PBVR_S_GIVEN: givenS are the first PBVR_FILTER_BLOCKS blocks', drawn already
// (LiveEntries); else drawn per block.
PBVR_FN void CellPasses(__constant const ViewParams* vp, Tables t, const CellData* cd, ulong gid, float wMax,
                       float majorant, float tauIntegral, ulong childS, ulong4 givenS, int sMode, uint seed,
                       uint firstPass, uint passCount, ulong2 edgeSlots, uint j0, uint j1, int countMode, int stratified, int hardCore,
                       __global ulong* zbuf, CandidateBatch* cb, uint* candidates, Splats* kept) {
  uint end = firstPass + passCount;
  int slot = -1;  // the cell's slot in the candidate batch, kept from block to block
  for (uint block = firstPass / PBVR_PASS_BLOCK; block * PBVR_PASS_BLOCK < end; ++block) {
    uint base = block * PBVR_PASS_BLOCK;
    CellBlock b = {gid, seed, block, firstPass > base ? firstPass - base : 0u, min(end - base, (uint)PBVR_PASS_BLOCK),
                   j0, j1, 0.0f, wMax, 0.0f, (int)base - (int)firstPass, passCount, 0ul, ~0ul, 0};
    if (block == firstPass / PBVR_PASS_BLOCK) b.slots = edgeSlots.x;
    else if (b.w1 < PBVR_PASS_BLOCK) b.slots = edgeSlots.y;
    if (sMode == PBVR_S_CHILD) {
      b.s = childS + (ulong)block * PBVR_GOLDEN_64; b.sGiven = 1;
    } else if (sMode == PBVR_S_GIVEN && block - firstPass / PBVR_PASS_BLOCK < PBVR_FILTER_BLOCKS) {
      ulong given[PBVR_FILTER_BLOCKS] = {givenS.x, givenS.y, givenS.z, givenS.w};
      b.s = given[block - firstPass / PBVR_PASS_BLOCK]; b.sGiven = 1;
    }
    if (countMode == PBVR_COUNT_POISSON) {
      *candidates += PoissonBlock(vp, t, cd, &b, majorant, stratified, hardCore, zbuf, cb, kept, &slot);
      continue;
    }
    for (int g = (int)b.w0; g < (int)b.w1; ++g)
      *candidates += RoundingPass(vp, t, cd, gid, majorant, tauIntegral, wMax, seed, base + (uint)g, j0, j1,
                                  hardCore, PassBuffer(zbuf, &b, g), kept);
  }
}

// Whether a subdivided child (stratification uniform u + [0, 2^32): its high word, rotated per block
// as in CellPasses) may have candidates in passes [firstPass, firstPass + passCount).
PBVR_FN int StratifiedChildMayEmit(__constant const ViewParams* vp, float wMax, float majorant, ulong u,
                                   uint firstPass, uint passCount) {
  double lambda = (double)(vp->pixelScale * vp->pixelScale) * (double)wMax * (double)majorant;  // as PoissonBlock
  if (!(lambda > 0.0)) return 0;
  uint end = firstPass + passCount;
  for (uint block = firstPass / PBVR_PASS_BLOCK; block * PBVR_PASS_BLOCK < end; ++block) {
    if (StratifiedBlockMayEmitHigh((float)lambda, u + (ulong)block * PBVR_GOLDEN_64)) return 1;
  }
  return 0;
}

// Children [c0, c1) of a tet refined `levels` times, never stored, derived depth-first: each is
// culled by its own scalar range and sampled as a cell of its own (global id: child index + 1 in bits
// 40-55), under the parent's perspective bound (a child's bound is never larger; thinning keeps the
// count exact). Stratified counts draw one 64-bit uniform per child from two Philox blocks per 4
// children, rotated by the golden ratio from block to block of passes: the high words decide most
// skips; the low words' block is drawn only for the children that may have candidates.
PBVR_NOINLINE uint SubdividedTetra(__constant const ViewParams* vp, Tables t, const CellData* parent, ulong gid,
                            float wMax, int opaque, int levels, uint c0, uint c1, uint seed, uint firstPass,
                            uint passCount, ulong2 edgeSlots,
                            int stratified, int hardCore, __global ulong* zbuf, CandidateBatch* cb, uint* candidates,
                            Splats* kept) {
  uint culled = 0;
  CellData kid = *parent;  // the batch copies what its candidates need
  kid.tetDetJ = parent->tetDetJ / (float)(1u << (3 * levels));
  kid.lineSlope = 0.0f;  // children take the constant bound of their own range
  RefinementStack st;
  RefinementStart(&st, parent->v, parent->sv);
  // tau~ > 0 on the parent's whole range: no child can be culled, and the parent's tau_max bounds
  // every child's (a looser majorant only means more thinning).
  float parentLo = fmin(fmin(parent->sv[0], parent->sv[1]), fmin(parent->sv[2], parent->sv[3]));
  float parentHi = fmax(fmax(parent->sv[0], parent->sv[1]), fmax(parent->sv[2], parent->sv[3]));
  float parentTauMax = opaque ? (parent->tauConst >= 0.0f ? parent->tauConst
                                                          : MaxTauOverAt(t.tau, t.tauV, t.tauMax, parentLo, parentHi))
                              : 0.0f;
  ulong quad[4], quadLow[4] = {0ul, 0ul, 0ul, 0ul};
  int haveLow = 0;
  for (uint ch = c0; ch < c1; ++ch) {
    if (ch == c0 || (ch & 3u) == 0u) {
      RngStream r = RngStart(seed, 0u, gid, ch >> 2, PBVR_TAG_CHILD_COUNT);
      for (int i = 0; i < 4; ++i) quad[i] = (ulong)RngWord(&r) << 32;
      haveLow = 0;
    }
    float tauMax = parentTauMax;
    if (!opaque) {
      RefineTo(&st, ch, levels);
      float lo = fmin(fmin(st.s[levels][0], st.s[levels][1]), fmin(st.s[levels][2], st.s[levels][3]));
      float hi = fmax(fmax(st.s[levels][0], st.s[levels][1]), fmax(st.s[levels][2], st.s[levels][3]));
      tauMax = parent->tauConst >= 0.0f ? parent->tauConst : MaxTauOverAt(t.tau, t.tauV, t.tauMax, lo, hi);
      if (!(tauMax > 0.0f)) { ++culled; continue; }
    }
    float majorant = tauMax * kid.tetDetJ * ReferenceVolume(PBVR_KIND_TETRA);
    // Most children of a fine subdivision have no candidate in any pass: skip them before deriving them.
    if (stratified && !StratifiedChildMayEmit(vp, wMax, majorant, quad[ch & 3u], firstPass, passCount)) continue;
    if (stratified && !haveLow) {  // the stream's second block
      RngStream r = RngStart(seed, 0u, gid, ch >> 2, PBVR_TAG_CHILD_COUNT);
      r.ctr.v[3] += 1u;
      for (int i = 0; i < 4; ++i) quadLow[i] = RngWord(&r);
      haveLow = 1;
    }
    if (opaque) RefineTo(&st, ch, levels);
    CellData* cd = &kid;
    for (int i = 0; i < 12; ++i) cd->v[i] = st.v[levels][i];
    for (int i = 0; i < 4; ++i) cd->sv[i] = st.s[levels][i];
    CellPasses(vp, t, cd, gid | ((ulong)(ch + 1u) << 40), wMax, majorant, 0.0f, quad[ch & 3u] | quadLow[ch & 3u],
               (ulong4)(0ul), PBVR_S_CHILD, seed,
               firstPass, passCount, edgeSlots, 0u, 0xFFFFFFFFu, PBVR_COUNT_POISSON, stratified, hardCore, zbuf, cb,
               candidates, kept);
  }
  return culled;
}

// A work item's counts into its group's line of counters (zero-initialised; lo as the maximum of
// its complement; skipped: visits LiveEntries dropped). Atomic unless the device runs one thread.
PBVR_FN void AddStats(__global ulong* line, uint candidates, const Splats* splats, uint culled, uint skipped) {
  uint kept, lo, hi;
  SplatTotals(splats, &kept, &lo, &hi);
#ifdef PBVR_SINGLE_WRITER
  line[0] += candidates;
  line[1] += kept;
  line[2] += culled;
  line[3] = max(line[3], (ulong)(0xFFFFFFFFu - lo));
  line[4] = max(line[4], (ulong)hi);
  line[5] += skipped;
#else
  if (candidates) atom_add(&line[0], (ulong)candidates);
  if (kept) {
    atom_add(&line[1], (ulong)kept);
    atom_max(&line[3], (ulong)(0xFFFFFFFFu - lo));
    atom_max(&line[4], (ulong)hi);
  }
  if (culled) atom_add(&line[2], (ulong)culled);
  if (skipped) atom_add(&line[5], (ulong)skipped);
#endif
}

// The plan entries a work item visits: all of [first, end), or, where VisitFilter.h applies (CPU
// devices: a work item runs PBVR_LANES entries or more; stratified Poisson counts in `blocks` =
// 1 .. PBVR_FILTER_BLOCKS blocks of passes, no subdivision), those whose visit may have candidates
// in one of them, with those blocks' uniforms (sGiven; < 0: drawn in StratifiedBlock), w->n of them.
typedef struct {
  uint entry[PBVR_ITEMS_PER_WORK];
  ulong4 sGiven[PBVR_ITEMS_PER_WORK];
  int n, given;  // given: sGiven holds the blocks' uniforms
} WorkEntries;

PBVR_FN void LiveEntries(__constant const ViewParams* vp, __global const ulong* globalIds,
                         __global const uint* workCell, __global const float* workWMax, __global const float* majorant,
                         uint seed, uint firstPass, ulong2 edgeSlots, int blocks, uint first, uint end, WorkEntries* w) {
  w->n = 0;
  w->given = 0;
#if PBVR_ITEMS_PER_WORK >= PBVR_LANES
  if (blocks >= 1 && blocks <= PBVR_FILTER_BLOCKS) {
    uint block = firstPass / PBVR_PASS_BLOCK;
    float k2 = vp->pixelScale * vp->pixelScale;
    for (uint base = first; base < end; base += PBVR_LANES) {
      float lambda[PBVR_LANES];
      uint lo[PBVR_LANES], hi[PBVR_LANES];
      for (int k = 0; k < PBVR_LANES; ++k) {
        uint e = min(base + (uint)k, end - 1u), c = workCell[e];
        ulong gid = globalIds[c];
        lambda[k] = k2 * workWMax[e] * majorant[c];
        lo[k] = (uint)(gid & 0xFFFFFFFFul); hi[k] = (uint)(gid >> 32);
      }
      uintL key[2] = {(uintL)(seed), (uintL)(block)};
      uintL ctr[4] = {vloadL(0, lo), vloadL(0, hi), (uintL)(0u), (uintL)(PBVR_TAG_BLOCK_COUNT << 24)};
      floatL lambdaL = vloadL(0, lambda);
      intL liveL = (intL)(0);
      ulong sk[PBVR_FILTER_BLOCKS][PBVR_LANES];
      for (int j = 0; j < PBVR_FILTER_BLOCKS; ++j) {  // RngUniform64 of RngStart(seed, block + j, gid, 0, tag)
        ulongL sL = (ulongL)(0ul);
        if (j < blocks) {
          sL = RngUniform64Lanes(key, ctr);
          ulong slots = j == 0 ? edgeSlots.x : (j == blocks - 1 ? edgeSlots.y : ~0ul);
          liveL |= StratifiedVisitsMayEmit(lambdaL, sL, slots);
        }
        vstoreL(sL, 0, sk[j]);
        key[1] += 1u;
      }
      int live[PBVR_LANES];
      vstoreL(liveL, 0, live);
      for (int k = 0; k < PBVR_LANES && base + (uint)k < end; ++k)
        if (live[k]) {
          w->entry[w->n] = base + (uint)k;
          w->sGiven[w->n] = (ulong4)(sk[0][k], sk[1][k], sk[2][k], sk[3][k]);
          ++w->n;
        }
    }
    w->given = 1;
    return;
  }
#endif
  for (uint e = first; e < end; ++e) { w->entry[w->n] = e; w->sGiven[w->n] = (ulong4)(0ul); ++w->n; }
}

// Entry k of the work item's visits, and past its last the next work item's first entries (a CPU
// device runs a group's items in order); nWork past the plan's end.
PBVR_FN uint EntryAhead(const WorkEntries* w, int k, uint end, uint nWork) {
  return k < w->n ? w->entry[k] : min(end + (uint)(k - w->n), nWork);
}

// The cell data of the next visits, one link of the chain cell -> offset -> connectivity -> vertices
// per visit ahead (a hint where the device does not run a group's items in order).
PBVR_FN void PrefetchNextCells(__global const float* points, __global const float* scalars, int cellScalars,
                               __global const long* offsets, __global const int* conn,
                               __global const uchar* kinds, __global const ulong* globalIds,
                               __global const float* majorant, __global const float* boundLine,
                               __global const uint* workCell, const WorkEntries* w, int k, uint end, uint nWork) {
  uint e3 = EntryAhead(w, k + 3, end, nWork), e2 = EntryAhead(w, k + 2, end, nWork),
       e1 = EntryAhead(w, k + 1, end, nWork);
  if (e3 < nWork) {
    uint c = workCell[e3];
    PBVR_PREFETCH_READ(&offsets[c]); PBVR_PREFETCH_READ(&kinds[c]);
    PBVR_PREFETCH_READ(&globalIds[c]); PBVR_PREFETCH_READ(&majorant[c]); PBVR_PREFETCH_READ(&boundLine[2 * (size_t)c]);
  }
  if (e2 < nWork) PBVR_PREFETCH_READ(&conn[offsets[workCell[e2]]]);
  if (e1 < nWork) {
    uint c = workCell[e1];
    long o = offsets[c];
    for (int j = 0, n = CellNodeCount(kinds[c]); j < n; ++j) {
      int p = conn[o + j];
      PBVR_PREFETCH_READ(&points[3 * p]);
      if (!cellScalars) PBVR_PREFETCH_READ(&scalars[p]);
    }
  }
}

// What the next work item's LiveEntries reads by cell (a CPU device runs a group's items in order),
// halfway through this one's visits.
PBVR_FN void PrefetchNextEntries(__global const ulong* globalIds, __global const float* majorant,
                                 __global const uint* workCell, uint end, uint nWork) {
  for (uint e = end; e < min(end + (uint)PBVR_ITEMS_PER_WORK, nWork); ++e) {
    uint c = workCell[e];
    PBVR_PREFETCH_READ(&globalIds[c]); PBVR_PREFETCH_READ(&majorant[c]);
  }
}

// The buffers, then the scalar parameters by value (GenerateParams.h). The host sets the buffers from
// one list of these names in this order (ParticleRenderer::kGenerateBufferArgs).
__kernel void GenerateProject(
    __global const float* points, __global const float* scalars, __global const long* offsets,
    __global const int* conn, __global const uchar* kinds, __global const ulong* globalIds,
    __global const uint* workCell, __global const uint* workFirst, __global const uint* workLast,
    __global const float* workWMax, __global const float* majorant, __global const float* boundLine,
    __global const float* tauIntegral, __global const uchar* opaqueRange, __global const float* tauS, __global const float* tauV,
    __global const float* tauMax, __global const int* tauGrid, __global const float* colS,
    __global const float* colRGB, __global const int* colGrid, __constant const ViewParams* vp,
    __global ulong* zbuf, __global ulong* stats, __global const float* colorScalars, GenerateParams params) {
  // The parameters under the names the functions above take them by.
  const uint nWork = params.nWork, seed = params.seed, firstPass = params.firstPass,
             passCount = params.passCount;
  const int cellScalars = params.cellScalars, countMode = params.countMode, stratified = params.stratified,
            hardCore = params.hardCore, subdivide = params.subdivide;
  const ulong2 edgeSlots = (ulong2)(params.edgeSlots[0], params.edgeSlots[1]);
  uint first = get_global_id(0) * PBVR_ITEMS_PER_WORK;  // plan entries [first, end)
  if (first >= nWork) return;
  uint end = min(first + PBVR_ITEMS_PER_WORK, nWork);
  Tables t = {{tauS, params.nTau, tauGrid, params.tauCells, params.tauLo, params.tauInvH}, tauV, tauMax,
              {colS, params.nCol, colGrid, params.colCells, params.colLo, params.colInvH}, colRGB};
  uint candidates = 0, culled = 0;
  Splats kept;  // the last batch's depth tests run on into the next entry
  kept.kept = 0u; kept.lo = 0xFFFFFFFFu; kept.hi = 0u; kept.n = 0; kept.epoch = params.epoch;
  kept.keptL = (intL)(0); kept.loL = (uintL)(0xFFFFFFFFu); kept.hiL = (uintL)(0u);
  CandidateBatch cb;  // a cell's last candidates wait in it for the next cell's
  cb.n = cb.cells = 0;
  cb.sequence = countMode == PBVR_COUNT_POISSON && stratified;
  if (cb.sequence) {  // the lanes' Sobol' indices are the passes [firstPass, firstPass + passCount)
    uint last = firstPass + (passCount - 1u);
    SobolGroupsFill(&cb.sobol, last < firstPass ? 0xFFFFFFFFu : last);
  }
  CellData cell;  // the batch copies what its candidates need
  WorkEntries w;
  int blocks = (int)((firstPass + passCount - 1u) / PBVR_PASS_BLOCK - firstPass / PBVR_PASS_BLOCK) + 1;
  LiveEntries(vp, globalIds, workCell, workWMax, majorant, seed, firstPass, edgeSlots,
              countMode == PBVR_COUNT_POISSON && stratified && subdivide == 0 ? blocks : 0, first, end, &w);
  for (int k = 0; k < w.n; ++k) {
    if (k == w.n >> 1) PrefetchNextEntries(globalIds, majorant, workCell, end, nWork);
    PrefetchNextCells(points, scalars, cellScalars, offsets, conn, kinds, globalIds, majorant, boundLine, workCell, &w,
                      k, end, nWork);
    uint i = w.entry[k], c = workCell[i], j0 = workFirst[i], j1 = workLast[i];
    CellData* cd = &cell;
    LoadCell(points, scalars, cellScalars, colorScalars, offsets, conn, kinds, boundLine, c, t, cd);
    float wMax = workWMax[i];  // the plan's CellViewBound (cells outside the view have no items)
    ulong gid = globalIds[c];
    if (subdivide > 0 && cd->kind == PBVR_KIND_TETRA)  // j0, j1: a range of children
      culled += SubdividedTetra(vp, t, cd, gid, wMax, opaqueRange[c], subdivide, j0, j1, seed, firstPass, passCount,
                                edgeSlots, stratified, hardCore, zbuf, &cb, &candidates, &kept);
    else
      CellPasses(vp, t, cd, gid, wMax, majorant[c], countMode == PBVR_COUNT_POISSON ? 0.0f : tauIntegral[c], 0ul, w.sGiven[k], w.given ? PBVR_S_GIVEN : 0, seed,
                 firstPass, passCount, edgeSlots, j0, j1, countMode, stratified, hardCore, zbuf, &cb, &candidates, &kept);
  }
  FlushPending(vp, &t, hardCore, zbuf, &cb, &kept);
  FlushDepthTests(&kept);
  AddStats(stats + get_group_id(0) * PBVR_STATS_PER_GROUP, candidates, &kept, culled, end - first - (uint)w.n);
}
