// Error-target mode's skipped work (issue 21): the work items of a plan whose cell's screen footprint
// (the box of its projected vertices, one pixel of margin) lies only in converged tiles are not
// visited, as culled cells are not. Their particles could only land in tiles that take no more
// passes; a cell with a vertex behind the eye is always kept.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "common/TileGrid.h"
#include "node/device/DeviceMath.h"
#include "node/device/WorkPlan.h"
#include "node/mesh/MeshPartition.h"

namespace pbvr {

using TileBox = std::array<uint16_t, 4>;  // tile columns [x0, x1], rows [y0, y1], inclusive

// Per work item of `plan`: the tiles its cell's footprint may touch.
std::vector<TileBox> TileBoxesOf(const WorkPlan& plan, const MeshPartition& mesh, const device::ViewParams& view,
                                 const TileGrid& grid);

// The work items of `plan` whose box touches a tile not converged.
WorkPlan KeepUnconvergedItems(const WorkPlan& plan, const std::vector<TileBox>& boxes, const TileGrid& grid);

}  // namespace pbvr
