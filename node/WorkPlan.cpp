#include "node/WorkPlan.h"

#include <algorithm>
#include <cmath>

namespace pbvr {

WorkPlan PlanWork(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& view,
                  CountMode mode, int subdivide) {
  WorkPlan plan;
  const double k2 = double(view.pixelScale) * view.pixelScale;
  for (uint32_t c : cells.visible) {
    float v[24];
    const int n = NodesOf(mesh.kinds[c]);
    const int64_t o = mesh.offsets[c];
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = mesh.points[3 * size_t(mesh.connectivity[o + i]) + k];
    float wMax;
    if (!device::CellViewBound(&view, v, n, &wMax)) { ++plan.cellsOutsideView; continue; }
    const double perCell = mode == CountMode::kRounding ? cells.tauIntegral[c] : cells.majorant[c];
    const double expected = k2 * wMax * perCell;
    plan.expectedCandidatesPerPass += expected;
    if (subdivide > 0 && mesh.kinds[c] == PBVR_KIND_TETRA) {
      const uint32_t children = 1u << (3 * subdivide);
      const double byWork = std::ceil(expected / kCandidatesPerItem);
      const uint32_t items = uint32_t(std::clamp(byWork, double((children + kChildrenPerItem - 1) / kChildrenPerItem),
                                                 double(children)));
      for (uint32_t k = 0; k < items; ++k) {
        plan.cell.push_back(c);
        plan.first.push_back(uint32_t(uint64_t(children) * k / items));
        plan.last.push_back(uint32_t(uint64_t(children) * (k + 1) / items));
      }
      continue;
    }
    const double covered = expected + 4.0 * std::sqrt(expected);
    const uint32_t items = uint32_t(std::min(1.0 + std::floor(covered / kCandidatesPerItem), 1e6));
    for (uint32_t k = 0; k < items; ++k) {
      plan.cell.push_back(c);
      plan.first.push_back(k * kCandidatesPerItem);
      plan.last.push_back(k + 1 == items ? UINT32_MAX : (k + 1) * kCandidatesPerItem);
    }
  }
  return plan;
}

}  // namespace pbvr
