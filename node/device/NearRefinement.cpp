#include "node/device/NearRefinement.h"

#include <algorithm>
#include <atomic>
#include <cmath>

#include "common/ParallelFor.h"

namespace pbvr {
namespace {

struct Piece {
  uint8_t kind;
  int level;
  uint32_t index;  // base-8 digits of the path from the parent, most significant first
  float v[24], s[8];
};

// Reference coordinates of the VTK nodes: hexahedron (r, s, t) and wedge ((r, s) triangle, t).
constexpr float kHexNode[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
// The 4 triangles of the reference triangle's midpoint split (the middle one reversed).
constexpr float kSubTriangle[4][3][2] = {{{0, 0}, {0.5f, 0}, {0, 0.5f}},
                                         {{0.5f, 0}, {1, 0}, {0.5f, 0.5f}},
                                         {{0, 0.5f}, {0.5f, 0.5f}, {0, 1}},
                                         {{0.5f, 0.5f}, {0, 0.5f}, {0.5f, 0}}};

// Child d in [0, 8) of piece p: its nodes are the parent's shape functions at the child's
// reference nodes (an exact restriction: the child's map is the parent's on that part).
Piece ChildOf(const Piece& p, int d) {
  Piece c = p;
  c.level = p.level + 1;
  c.index = p.index * 8u + uint32_t(d);
  if (p.kind == kTetra) {
    device::RefineTetraOnce(d, c.v, c.s);
    return c;
  }
  const int n = NodesOf(p.kind);
  for (int i = 0; i < n; ++i) {
    float r, s, t;
    if (p.kind == kHexahedron) {
      r = 0.5f * (float(d & 1) + kHexNode[i][0]);
      s = 0.5f * (float((d >> 1) & 1) + kHexNode[i][1]);
      t = 0.5f * (float((d >> 2) & 1) + kHexNode[i][2]);
    } else {  // wedge: nodes 0-2 the bottom triangle, 3-5 the top
      r = kSubTriangle[d & 3][i % 3][0];
      s = kSubTriangle[d & 3][i % 3][1];
      t = 0.5f * (float(d >> 2) + float(i / 3));
    }
    float x[3], value, detJ;
    device::EvalIsoparametric(p.kind, p.v, p.s, r, s, t, x, &value, &detJ);
    for (int k = 0; k < 3; ++k) c.v[3 * i + k] = x[k];
    c.s[i] = value;
  }
  return c;
}

// Whether piece p (expecting `expected` candidates per pass under bound wMax) is refined further.
bool Wasteful(double expected, float wMax, float zMax, double minCandidates) {
  return expected >= minCandidates && double(wMax) * double(zMax) * double(zMax) > kNearWaste;
}

}  // namespace

void NearChild(uint8_t kind, const float* v, const float* s, int d, float* cv, float* cs) {
  Piece p{};
  p.kind = kind;
  const int n = NodesOf(kind);
  std::copy(v, v + 3 * n, p.v);
  std::copy(s, s + n, p.s);
  const Piece c = ChildOf(p, d);
  std::copy(c.v, c.v + 3 * n, cv);
  std::copy(c.s, c.s + n, cs);
}

uint32_t NearChildCode(int level, uint32_t index) {
  uint32_t below = 0;  // children of the levels above: 8 + 64 + ... + 8^(level-1)
  for (int l = 1; l < level; ++l) below += 1u << (3 * l);
  return below + index + 1u;
}

int ClippedCellViewBound(const device::ViewParams& view, const float* v, int n, float* wMax, float* zMax) {
  // In double, in view coordinates (a right, b up, z depth), so that the near plane's crossings lie
  // exactly on it.
  double a[8], b[8], z[8];
  double zMin = INFINITY, zHi = -INFINITY, rMax = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d[3] = {double(v[3 * i]) - view.eye[0], double(v[3 * i + 1]) - view.eye[1],
                         double(v[3 * i + 2]) - view.eye[2]};
    z[i] = d[0] * view.dir[0] + d[1] * view.dir[1] + d[2] * view.dir[2];
    a[i] = d[0] * view.right[0] + d[1] * view.right[1] + d[2] * view.right[2];
    b[i] = d[0] * view.up[0] + d[1] * view.up[1] + d[2] * view.up[2];
    zMin = std::min(zMin, z[i]);
    zHi = std::max(zHi, z[i]);
    rMax = std::max(rMax, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
  }
  const double nearZ = view.nearZ, k = view.pixelScale;
  if (!(zHi >= nearZ)) return 0;  // all behind the near plane
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto add = [&](double pa, double pb, double pz) {
    const double sx = view.halfW + pa * k / pz, sy = view.halfH - pb * k / pz;
    x0 = std::min(x0, sx); x1 = std::max(x1, sx);
    y0 = std::min(y0, sy); y1 = std::max(y1, sy);
  };
  for (int i = 0; i < n; ++i) {
    if (z[i] >= nearZ) add(a[i], b[i], z[i]);
    for (int j = i + 1; j < n; ++j) {
      if ((z[i] >= nearZ) == (z[j] >= nearZ)) continue;
      const double t = (nearZ - z[i]) / (z[j] - z[i]);  // the crossing of the near plane
      add(a[i] + t * (a[j] - a[i]), b[i] + t * (b[j] - b[i]), nearZ);
    }
  }
  // A pixel of margin for the float rounding of the kernel's projection.
  if (x1 < -1.0 || y1 < -1.0 || x0 > view.width + 1.0 || y0 > view.height + 1.0) return 0;
  const double zn = std::max(zMin, nearZ);
  *wMax = float(rMax / (zn * zn * zn));
  *zMax = float(zHi);
  return 1;
}

bool NoCellNearTheEye(const device::ViewParams& view, const std::array<float, 6>& box) {
  double zMin = INFINITY, zMax = -INFINITY, rMax = 0.0;
  for (int k = 0; k < 8; ++k) {  // depth is linear and distance convex: both take their extremes at corners
    const double d[3] = {double(box[k & 1]) - view.eye[0], double(box[2 + ((k >> 1) & 1)]) - view.eye[1],
                         double(box[4 + ((k >> 2) & 1)]) - view.eye[2]};
    const double z = d[0] * view.dir[0] + d[1] * view.dir[1] + d[2] * view.dir[2];
    zMin = std::min(zMin, z);
    zMax = std::max(zMax, z);
    rMax = std::max(rMax, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
  }
  if (!(zMin > double(view.nearZ))) return false;
  // A cell's wMax * zMax^2 (each rounded to float) is at most the box's times 1 + 3 ulp.
  return rMax / (zMin * zMin * zMin) * zMax * zMax * (1 + 1e-6) <= kNearWaste;
}

NearRefinement RefineNearCells(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& view,
                               double minCandidates) {
  NearRefinement out;
  out.refined.assign(size_t(mesh.CellCount()), 0);
  out.mesh.origin = mesh.origin;
  out.mesh.cellScalars = mesh.cellScalars;
  out.mesh.scalarRange = mesh.scalarRange;
  if (!view.perspective || cells.visible.empty() || NoCellNearTheEye(view, cells.visibleBounds)) return out;
  const double k2 = double(view.pixelScale) * view.pixelScale;
  const std::vector<uint32_t>& visible = cells.visible;
  // Which cells are refined: the cheap test on each visible cell.
  // Runs of kVisibleChunk cells whose box passes NoCellNearTheEye are skipped as a whole.
  std::vector<uint8_t> refine(visible.size(), 0);
  const bool chunked = cells.visibleChunkBounds.size() == (visible.size() + kVisibleChunk - 1) / kVisibleChunk;
  const size_t chunk = chunked ? kVisibleChunk : visible.size();
  ParallelFor(int64_t((visible.size() + chunk - 1) / chunk), [&](int64_t firstRun, int64_t endRun) {
    for (int64_t run = firstRun; run < endRun; ++run) {
      if (chunked && NoCellNearTheEye(view, cells.visibleChunkBounds[size_t(run)])) continue;
      for (size_t i = size_t(run) * chunk; i < std::min(visible.size(), size_t(run + 1) * chunk); ++i) {
        const uint32_t c = visible[i];
        if ((mesh.globalCellIds[c] >> 40) & 0xFFFFu) continue;
        float v[24], wMax, zMax;
        const int n = mesh.CellPoints(c, v);
        if (!ClippedCellViewBound(view, v, n, &wMax, &zMax)) {
          // Nothing of it in front of the near plane reaches the image, where the plan's own test
          // (CellView.h) must keep a cell with a vertex behind the eye: it is dropped.
          bool behind = false;
          for (int k = 0; k < n; ++k) behind = behind || !device::ProjectPoint(&view, &v[3 * k]).valid;
          refine[i] = behind ? 2 : 0;
          continue;
        }
        refine[i] = Wasteful(k2 * wMax * cells.majorant[c], wMax, zMax, minCandidates) ? 1 : 0;
      }
    }
  }, int64_t(4096 / chunk) + 1);
  std::vector<uint32_t> parents;
  for (size_t i = 0; i < visible.size(); ++i) {
    if (refine[i] == 1) parents.push_back(visible[i]);
    if (refine[i] == 2) out.refined[visible[i]] = 1, ++out.dropped;
  }
  if (parents.empty()) return out;
  // Each parent's children, depth-first: a piece that is still wasteful is split again.
  std::vector<std::vector<Piece>> leaves(parents.size());
  std::vector<uint64_t> counts(parents.size(), 0);
  std::atomic<uint64_t> children{0};  // over all parents: past kMaxNearChildren every parent stops
  std::atomic<bool> tooMany{false};
  ParallelFor(int64_t(parents.size()), [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const uint32_t c = parents[size_t(i)];
      Piece root{};
      root.kind = mesh.kinds[c];
      root.level = 0;
      root.index = 0;
      const int n = mesh.CellPoints(c, root.v);
      const int64_t o = mesh.offsets[c];
      for (int k = 0; k < n; ++k) root.s[k] = mesh.Scalars()[mesh.cellScalars ? c : mesh.connectivity[size_t(o + k)]];
      // tau_max of the parent's range: its constant majorant over its |det J| bound and reference
      // volume, or its line's largest value over its range (LinearMajorant.h) over the bound
      const double jRoot = device::CellAbsDetJBound(root.kind, root.v);
      const float t0 = cells.boundLine[2 * size_t(c)], slope = cells.boundLine[2 * size_t(c) + 1];
      double tauMax = cells.majorant[c] / (jRoot * device::ReferenceVolume(root.kind));
      if (slope != 0) {
        const float lo = *std::min_element(root.s, root.s + n), hi = *std::max_element(root.s, root.s + n);
        tauMax = (double(t0) + std::max(0.0, double(slope) * (double(hi) - lo))) / jRoot;
      }
      std::vector<Piece> stack{root};
      std::vector<Piece>& mine = leaves[size_t(i)];
      while (!stack.empty() && !tooMany.load(std::memory_order_relaxed)) {
        const Piece p = stack.back();
        stack.pop_back();
        for (int d = 7; d >= 0; --d) {
          Piece child = ChildOf(p, d);
          float wMax, zMax;
          if (!ClippedCellViewBound(view, child.v, NodesOf(child.kind), &wMax, &zMax)) continue;  // dropped
          const double expected = k2 * wMax * tauMax * device::CellAbsDetJBound(child.kind, child.v) *
                                  device::ReferenceVolume(child.kind);
          if (child.level < kMaxNearLevels && Wasteful(expected, wMax, zMax, minCandidates)) {
            stack.push_back(child);
          } else {
            mine.push_back(child);
            if (children.fetch_add(1, std::memory_order_relaxed) + 1 > kMaxNearChildren) tooMany = true;
          }
        }
      }
      counts[size_t(i)] = mine.size();
    }
  });
  uint64_t total = 0;
  for (uint64_t n : counts) total += n;
  if (tooMany || total > kMaxNearChildren) {
    out.overflow = true;
    return out;
  }
  out.refined.assign(size_t(mesh.CellCount()), 0);  // the dropped cells again, then the parents
  for (size_t i = 0; i < visible.size(); ++i)
    if (refine[i] == 2) out.refined[visible[i]] = 1;
  out.parents = parents.size();
  MeshPartition& m = out.mesh;
  for (size_t i = 0; i < parents.size(); ++i) {
    const uint32_t c = parents[i];
    out.refined[c] = 1;
    for (const Piece& p : leaves[i]) {
      const int n = NodesOf(p.kind);
      const int32_t first = int32_t(m.points.size() / 3);
      for (int k = 0; k < n; ++k) {
        for (int a = 0; a < 3; ++a) m.points.push_back(p.v[3 * k + a]);
        m.connectivity.push_back(first + k);
        if (!m.cellScalars) m.scalars.push_back(p.s[k]);
      }
      if (m.cellScalars) m.scalars.push_back(p.s[0]);
      m.offsets.push_back(int64_t(m.connectivity.size()));
      m.kinds.push_back(p.kind);
      m.globalCellIds.push_back(mesh.globalCellIds[c] | (uint64_t(NearChildCode(p.level, p.index)) << 40));
    }
  }
  m.bounds = mesh.bounds;  // the children lie inside their parents
  return out;
}

}  // namespace pbvr
