// Per-cell quantities computed once per mesh and transfer function, valid for every pass and camera:
// the thinning majorant and transfer-function culling (a cell whose scalar range maps to tau = 0
// everywhere costs only this range check). Visible cells are listed along a Morton curve so that
// consecutive work items splat into nearby pixels.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "node/model/CellRanges.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

constexpr size_t kVisibleChunk = 256;  // cells per box of CellSetup::visibleChunkBounds

struct CellSetup {
  std::vector<float> majorant;     // the thinning majorant's mass: candidates per pass per unit weight
                                   // (tau_max(cell's scalar range) * |det J| bound * reference volume,
                                   // or a hexahedron's LinearMajorant mass)
  std::vector<float> boundLine;    // per cell (t0, slope) of its LinearMajorant.h line; slope 0: none
  std::vector<float> tauIntegral;  // integral of tau~ dV (filled only when asked: eq. 9 rounding)
  std::vector<uint32_t> visible;   // cells that can emit particles, in Morton order of their centroids
  std::vector<uint8_t> opaqueRange; // per cell: 1 if tau~ > 0 on its whole scalar range (no part of it,
                                    // e.g. a subdivided child, can be culled; tau_max bounds them all)
  std::array<float, 6> visibleBounds{};  // box of the visible cells (partition coordinates): the
                                         // whole partition is culled when it is outside the view
  // The box of each run of kVisibleChunk consecutive cells of `visible` (close together in Morton
  // order): a view's near-eye refinement tests these before the cells (NearRefinement.h).
  std::vector<std::array<float, 6>> visibleChunkBounds;
  int64_t culledByTransferFunction = 0;
  int64_t degenerate = 0;          // zero-volume cells
};

CellSetup PrepareCells(const MeshPartition& mesh, const TransferFunction& tf, bool withIntegral);
// The same with the per-cell ranges computed once for this mesh and field (CellRanges.h).
CellSetup PrepareCells(const MeshPartition& mesh, const CellRanges& ranges, const TransferFunction& tf,
                       bool withIntegral);

}  // namespace pbvr
