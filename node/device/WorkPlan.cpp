#include "node/device/WorkPlan.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/ParallelFor.h"
#include "node/device/ParticleExpectation.h"
#include "node/device/ScreenOrder.h"

namespace pbvr {
namespace {

// The box of the visible cells against the view (the cells lie in its convex hull).
bool PartitionMayBeSeen(const CellSetup& cells, const device::ViewParams& view) {
  if (cells.visible.empty()) return false;
  const std::array<float, 6>& b = cells.visibleBounds;
  float corners[24];
  for (int k = 0; k < 8; ++k) {
    corners[3 * k] = b[k & 1];
    corners[3 * k + 1] = b[2 + ((k >> 1) & 1)];
    corners[3 * k + 2] = b[4 + ((k >> 2) & 1)];
  }
  float wMax;
  return device::CellViewBound(&view, corners, 8, &wMax) != 0;
}

}  // namespace

WorkPlan PlanWork(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& view,
                  CountMode mode, int subdivide, const std::vector<uint8_t>* replaced, const TransferFunction* tf) {
  WorkPlan plan;
  const double k2 = double(view.pixelScale) * view.pixelScale;
  const std::vector<uint32_t>& visible = cells.visible;
  if (!PartitionMayBeSeen(cells, view)) {  // frustum culling of the whole partition
    plan.cellsOutsideView = visible.size();
    return plan;
  }
  std::vector<device::VertexView> vertex(size_t(mesh.PointCount()));  // each point projected once
  ParallelFor(mesh.PointCount(), [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) vertex[size_t(p)] = device::ViewOfVertex(&view, &mesh.points[3 * size_t(p)]);
  });
  std::vector<float> bound(visible.size(), -1.0f);  // < 0: outside the view
  const int tileBits = ScreenTileBits(int(view.width), int(view.height));
  std::vector<uint32_t> tile(visible.size());  // the screen tile of each cell's centre (ScreenOrder.h)
  const bool withParticles = tf != nullptr;
  const bool exactIntegral = cells.tauIntegral.size() == size_t(mesh.CellCount());
  std::vector<CellParticles> particles(withParticles ? visible.size() : 0);
  ParallelFor(int64_t(visible.size()), [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const uint32_t c = visible[size_t(i)];
      const int n = NodesOf(mesh.kinds[c]);
      const int64_t o = mesh.offsets[c];
      device::VertexView w[8];
      for (int k = 0; k < n; ++k) w[k] = vertex[size_t(mesh.connectivity[size_t(o + k)])];
      float wMax;
      if (!device::CellViewBoundOf(&view, w, n, &wMax)) continue;
      bound[size_t(i)] = wMax;
      float x0 = w[0].sx, x1 = w[0].sx, y0 = w[0].sy, y1 = w[0].sy;
      for (int k = 1; k < n; ++k) {
        x0 = std::min(x0, w[k].sx), x1 = std::max(x1, w[k].sx);
        y0 = std::min(y0, w[k].sy), y1 = std::max(y1, w[k].sy);
      }
      tile[size_t(i)] = ScreenTileKey(0.5f * (x0 + x1), 0.5f * (y0 + y1), int(view.width), int(view.height), tileBits);
      if (withParticles)
        particles[size_t(i)] =
            ExpectedCellParticles(view, mesh, c, w, n, wMax, *tf, exactIntegral ? cells.tauIntegral[c] : -1.0f);
    }
  });
  const std::vector<uint32_t> order = OrderByKey(tile, tileBits);  // the visit order (ScreenOrder.h)
  const size_t entries = visible.size() + visible.size() / 8;  // about one per cell
  plan.cell.reserve(entries);
  plan.wMax.reserve(entries);
  plan.first.reserve(entries);
  plan.last.reserve(entries);
  for (const uint32_t i : order) {
    const uint32_t c = visible[i];
    const float wMax = bound[i];
    if (wMax < 0) { ++plan.cellsOutsideView; continue; }
    if (replaced && (*replaced)[c]) continue;
    const double perCell = mode == CountMode::kRounding ? cells.tauIntegral[c] : cells.majorant[c];
    const double expected = k2 * wMax * perCell;
    plan.expectedCandidatesPerPass += expected;
    if (withParticles) {
      plan.expectedParticlesPerPass += particles[i].mean;
      plan.particlesPerPassLo += particles[i].lo;
      plan.particlesPerPassHi += particles[i].hi;
    }
    if (subdivide > 0 && mesh.kinds[c] == PBVR_KIND_TETRA) {
      const uint32_t children = 1u << (3 * subdivide);
      const double byWork = std::ceil(expected / kCandidatesPerItem);
      const uint32_t items = uint32_t(std::clamp(byWork, double((children + kChildrenPerItem - 1) / kChildrenPerItem),
                                                 double(children)));
      plan.entriesNeeded += items;
      if (plan.entriesNeeded > kMaxPlanEntries) plan.overflow = true;
      if (plan.overflow) continue;
      for (uint32_t k = 0; k < items; ++k) {
        plan.cell.push_back(c);
        plan.wMax.push_back(wMax);
        plan.first.push_back(uint32_t(uint64_t(children) * k / items));
        plan.last.push_back(uint32_t(uint64_t(children) * (k + 1) / items));
      }
      continue;
    }
    const double covered = expected + 4.0 * std::sqrt(expected);
    const uint32_t items = uint32_t(std::min(1.0 + std::floor(covered / kCandidatesPerItem), 1e6));
    plan.entriesNeeded += items;
    if (plan.entriesNeeded > kMaxPlanEntries) plan.overflow = true;
    if (plan.overflow) continue;
    for (uint32_t k = 0; k < items; ++k) {
      plan.cell.push_back(c);
      plan.wMax.push_back(wMax);
      plan.first.push_back(k * kCandidatesPerItem);
      plan.last.push_back(k + 1 == items ? UINT32_MAX : (k + 1) * kCandidatesPerItem);
    }
  }
  if (plan.overflow) {  // nothing of it is rendered: release what was stored
    std::vector<uint32_t>().swap(plan.cell);
    std::vector<uint32_t>().swap(plan.first);
    std::vector<uint32_t>().swap(plan.last);
    std::vector<float>().swap(plan.wMax);
  }
  return plan;
}

}  // namespace pbvr
