// Splits a mesh held whole by every rank (a single-file read) into contiguous cell ranges of equal
// estimated work rather than equal cell count. Work is counted in candidates (one particle drawn):
// a visible cell costs a visit plus its expected candidates for the frame's passes seen from the
// scene's camera (the particles, not the cells, dominate), a subdivided tet its children, a cell
// the transfer function culls only its range check. Ranges depend only on the mesh, the transfer
// function, the view and the rank count, so every rank computes the same split without talking.
#pragma once
#include <cstdint>
#include <utility>

#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/TransferFunction.h"

namespace pbvr {

constexpr double kVisitWork = 4.0;        // a visible cell's visits, in candidates
constexpr double kChildWork = 0.25;       // a subdivided child's derivation and test, in candidates
constexpr double kCulledCellWork = 0.2;   // a culled cell's range check, in candidates

// The frame the split is for: candidates per cell = pixelScale^2 * perspective bound * majorant * passes.
struct WorkEstimate {
  device::ViewParams view;  // relative to the mesh's origin
  int passes = 1;
};

// Cells [first, last) of rank `rank` of `ranks`; without `estimate`, every visible cell counts as one visit.
std::pair<int64_t, int64_t> CellRangeByWork(const MeshPartition& whole, const TransferFunction& tf, int subdivide,
                                            int rank, int ranks, const WorkEstimate* estimate = nullptr);

}  // namespace pbvr
