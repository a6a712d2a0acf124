#include "node/mesh/WorkBalance.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "node/model/CellRanges.h"
#include "node/model/LinearMajorant.h"
#include "node/opacity/ProjectedOpacity.h"
#include "common/ParallelFor.h"

namespace pbvr {
namespace {

// Twice the image area that cell c's vertices w[0..n) (all in front of the eye) cover: the sum of its
// faces' projected areas, each point of a convex cell's image covered by two faces (VTK orders; a
// pyramid's collapsed face adds nothing).
double TwiceProjectedArea(uint8_t kind, const device::VertexView* w) {
  static constexpr int kTetFaces[4][4] = {{1, 2, 3, 3}, {0, 3, 2, 2}, {0, 1, 3, 3}, {0, 2, 1, 1}};
  static constexpr int kHexFaces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  static constexpr int kWedgeFaces[5][4] = {{0, 1, 2, 2}, {3, 4, 5, 5}, {0, 1, 4, 3}, {1, 2, 5, 4}, {2, 0, 3, 5}};
  const int(*faces)[4] = kind == kTetra ? kTetFaces : kind == kWedge ? kWedgeFaces : kHexFaces;
  const int count = kind == kTetra ? 4 : kind == kWedge ? 5 : 6;
  double sum = 0;
  for (int f = 0; f < count; ++f) {  // a face's area: half the cross product of its diagonals
    const device::VertexView &a = w[faces[f][0]], &b = w[faces[f][1]], &c = w[faces[f][2]], &d = w[faces[f][3]];
    sum += 0.5 * std::fabs(double(c.sx - a.sx) * (d.sy - b.sy) - double(c.sy - a.sy) * (d.sx - b.sx));
  }
  return sum;
}

// The tets a ray through a cell's image meets inside it, on average, by the tets the pass splits the
// cell into (OpacityTetsOf; fitted to the rays AddOpticalDepth counts: docs/performance.md, Opacity
// from rays, The split weighs the opacity pass).
double TetsPerRay(int tets) { return tets == 1 ? 1.0 : tets == 3 ? 1.3 : tets == 6 ? 1.5 : 5.3; }  // 48: octants

// The opacity pass's work for visible cell c (vertices seen as w[0..n)): its tets, and the rays that
// meet them: the cell's image area (its part on the image: the share of its vertices' box there;
// a cell reaching behind the eye: that box) times the tets a ray through it meets on average.
double OpacityWork(const MeshPartition& mesh, int64_t c, const WorkEstimate& e, const device::VertexView* w, int n) {
  float x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  bool behind = false;
  for (int i = 0; i < n; ++i) {
    behind = behind || !w[i].valid;
    if (w[i].valid) x0 = std::min(x0, w[i].sx), x1 = std::max(x1, w[i].sx), y0 = std::min(y0, w[i].sy), y1 = std::max(y1, w[i].sy);
  }
  const double width = std::max(0.0f, std::min(x1, float(e.view.width)) - std::max(x0, 0.0f));
  const double height = std::max(0.0f, std::min(y1, float(e.view.height)) - std::max(y0, 0.0f));
  const double box = double(x1 - x0) * double(y1 - y0);
  double area = width * height;  // on the image
  if (!behind && box > 0) area *= 0.5 * TwiceProjectedArea(mesh.kinds[size_t(c)], w) / box;
  const int tets = OpacityTetsOf(mesh, size_t(c));
  const double rays = area * e.opacityRays * e.opacityRays * TetsPerRay(tets);
  return kOpacityTetWork * tets + kOpacityRayWork * rays;
}

// Expected candidates of visible cell c over the estimate's passes (0 outside the view), with the
// majorant CellSetup gives it (a hexahedron's line where it takes one), and its opacity pass's work.
double ExpectedCandidates(const MeshPartition& mesh, int64_t c, const TransferFunction& tf, float lo, float hi,
                          double tauMax, const WorkEstimate& e) {
  float v[24];
  const int n = mesh.CellPoints(c, v);
  device::VertexView w[8];
  for (int i = 0; i < n; ++i) w[i] = device::ViewOfVertex(&e.view, &v[3 * i]);
  float wMax;
  if (!device::CellViewBoundOf(&e.view, w, n, &wMax)) return 0.0;
  const int kind = device::SamplingKind(mesh.kinds[c], v);
  const double jBound = device::SamplingWeightBound(kind, v);
  double majorant = tauMax * jBound * device::SamplingVolume(kind);
  if (MayTakeLinearMajorant(kind, mesh.cellScalars)) {  // its node values gathered for the line
    float s[8];
    for (int k = 0; k < n; ++k) s[k] = mesh.Scalars()[size_t(mesh.connectivity[size_t(mesh.offsets[size_t(c)] + k)])];
    const LinearMajorant line = CellLinearMajorant(tf, kind, false, s, lo, hi, jBound, tauMax);
    if (line.slope != 0) majorant = line.mass;
  }
  double work = double(e.view.pixelScale) * e.view.pixelScale * wMax * majorant * e.passes;
  if (e.opacityRays > 0) work += OpacityWork(mesh, c, e, w, n);
  return work;
}

}  // namespace

std::pair<int64_t, int64_t> CellRangeByWork(const MeshPartition& whole, const TransferFunction& tf, int subdivide,
                                            int rank, int ranks, const WorkEstimate* estimate) {
  const int64_t n = whole.CellCount();
  const CellRanges ranges = ComputeCellRanges(whole);
  std::vector<double> prefix(size_t(n) + 1, 0.0);
  ParallelFor(n, [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; ++c) {
      const float lo = ranges.lo[size_t(c)], hi = ranges.hi[size_t(c)];
      double work = kCulledCellWork, tauMax = 0;
      if (tf.MayBeVisible(lo, hi) && (tauMax = tf.MaxTau(lo, hi)) > 0) {
        work = whole.kinds[c] == kTetra && subdivide > 0 ? kChildWork * double(int64_t(1) << (3 * subdivide))
                                                         : kVisitWork;
        if (estimate) work += ExpectedCandidates(whole, c, tf, lo, hi, tauMax, *estimate);
      }
      prefix[size_t(c) + 1] = work;
    }
  });
  for (int64_t c = 0; c < n; ++c) prefix[size_t(c) + 1] += prefix[size_t(c)];
  auto cut = [&](int r) -> int64_t {
    if (r <= 0) return 0;
    if (r >= ranks) return n;
    const double target = prefix.back() * r / ranks;
    return int64_t(std::lower_bound(prefix.begin(), prefix.end(), target) - prefix.begin());
  };
  return {std::min(cut(rank), n), std::min(cut(rank + 1), n)};
}

}  // namespace pbvr
