#include "node/mesh/WorkBalance.h"

#include <algorithm>
#include <vector>

#include "node/model/CellRanges.h"
#include "node/model/LinearMajorant.h"
#include "common/ParallelFor.h"

namespace pbvr {
namespace {

// Expected candidates of visible cell c over the estimate's passes (0 outside the view), with the
// majorant CellSetup gives it (a hexahedron's line where it takes one).
double ExpectedCandidates(const MeshPartition& mesh, int64_t c, const TransferFunction& tf, float lo, float hi,
                          double tauMax, const WorkEstimate& e) {
  float v[24];
  const int n = mesh.CellPoints(c, v);
  float wMax;
  if (!device::CellViewBound(&e.view, v, n, &wMax)) return 0.0;
  const int kind = device::SamplingKind(mesh.kinds[c], v);
  const double jBound = device::SamplingWeightBound(kind, v);
  double majorant = tauMax * jBound * device::SamplingVolume(kind);
  if (MayTakeLinearMajorant(kind, mesh.cellScalars)) {  // its node values gathered for the line
    float s[8];
    for (int k = 0; k < n; ++k) s[k] = mesh.Scalars()[size_t(mesh.connectivity[size_t(mesh.offsets[size_t(c)] + k)])];
    const LinearMajorant line = CellLinearMajorant(tf, kind, false, s, lo, hi, jBound, tauMax);
    if (line.slope != 0) majorant = line.mass;
  }
  return double(e.view.pixelScale) * e.view.pixelScale * wMax * majorant * e.passes;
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
