#include "node/device/TileSkip.h"

#include <algorithm>
#include <cmath>

#include "common/ParallelFor.h"

namespace pbvr {

std::vector<TileBox> TileBoxesOf(const WorkPlan& plan, const MeshPartition& mesh, const device::ViewParams& view,
                                 const TileGrid& grid) {
  std::vector<TileBox> boxes(plan.cell.size());
  const TileBox all{0, uint16_t(grid.tilesX - 1), 0, uint16_t(grid.tilesY - 1)};
  auto column = [&](float s, int tiles) {
    return uint16_t(std::clamp(int(std::floor(s)) / grid.tile, 0, tiles - 1));
  };
  ParallelFor(int64_t(plan.cell.size()), [&](int64_t begin, int64_t end) {
    for (int64_t k = begin; k < end; ++k) {
      if (k > begin && plan.cell[size_t(k)] == plan.cell[size_t(k - 1)]) {  // items of one cell: one box
        boxes[size_t(k)] = boxes[size_t(k - 1)];
        continue;
      }
      const uint32_t c = plan.cell[size_t(k)];
      const int n = NodesOf(mesh.kinds[c]);
      const int64_t o = mesh.offsets[c];
      float x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
      bool behind = false;
      for (int v = 0; v < n; ++v) {
        const device::VertexView w =
            device::ViewOfVertex(&view, &mesh.points[3 * size_t(mesh.connectivity[size_t(o + v)])]);
        behind = behind || !w.valid;
        x0 = std::min(x0, w.sx), x1 = std::max(x1, w.sx), y0 = std::min(y0, w.sy), y1 = std::max(y1, w.sy);
      }
      boxes[size_t(k)] = behind || !std::isfinite(x0 + x1 + y0 + y1)
                             ? all
                             : TileBox{column(x0 - 1.0f, grid.tilesX), column(x1 + 1.0f, grid.tilesX),
                                       column(y0 - 1.0f, grid.tilesY), column(y1 + 1.0f, grid.tilesY)};
    }
  });
  return boxes;
}

WorkPlan KeepUnconvergedItems(const WorkPlan& plan, const std::vector<TileBox>& boxes, const TileGrid& grid) {
  WorkPlan kept;
  kept.cellsOutsideView = plan.cellsOutsideView;
  kept.expectedCandidatesPerPass = plan.expectedCandidatesPerPass;
  for (size_t k = 0; k < plan.cell.size(); ++k) {
    const TileBox& b = boxes[k];
    bool open = false;
    for (int ty = b[2]; ty <= b[3] && !open; ++ty)
      for (int tx = b[0]; tx <= b[1] && !open; ++tx) open = !grid.converged[size_t(ty) * grid.tilesX + tx];
    if (!open) continue;
    kept.cell.push_back(plan.cell[k]);
    kept.first.push_back(plan.first[k]);
    kept.last.push_back(plan.last[k]);
    kept.wMax.push_back(plan.wMax[k]);
  }
  return kept;
}

}  // namespace pbvr
