// Splits a mesh held whole by every rank (a single-file read) into contiguous cell ranges of equal
// estimated work rather than equal cell count. Work is counted in candidates (one particle drawn):
// a visible cell costs a visit plus its expected candidates for the frame's passes seen from the
// scene's camera (the particles, not the cells, dominate) and, with opacity from rays, its share of
// that pass (a hexahedron far from affine costs it 8 times another's), a subdivided tet its
// children, a cell the transfer function culls only its range check. Ranges depend only on the
// mesh, the transfer function, the view and the rank count, so every rank computes the same split
// without talking.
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

// The opacity pass from rays (node/opacity/ProjectedOpacity.h) in candidates: per tet it integrates
// through, and per ray and tet (docs/performance.md, Opacity from rays: how they were measured).
constexpr double kOpacityTetWork = 9.0;
constexpr double kOpacityRayWork = 0.7;

// The frame the split is for: candidates per cell = pixelScale^2 * perspective bound * majorant *
// passes; with `opacityRays` (rays per pixel side, render.opacity "rays"; 0: none), the opacity
// pass's tets and rays besides, which every new view, field or transfer function pays once.
struct WorkEstimate {
  device::ViewParams view;  // relative to the mesh's origin
  int passes = 1;
  int opacityRays = 0;
};

// Cells [first, last) of rank `rank` of `ranks`; without `estimate`, every visible cell counts as one visit.
std::pair<int64_t, int64_t> CellRangeByWork(const MeshPartition& whole, const TransferFunction& tf, int subdivide,
                                            int rank, int ranks, const WorkEstimate* estimate = nullptr);

}  // namespace pbvr
