// Cells near the eye, refined per view so that the thinning majorant follows the particles. A cell's
// perspective bound is taken at its nearest depth (CellView.h: |v|/z^3), so a cell that spans a wide
// range of depths, or crosses the near plane, draws almost all of its candidates for nothing. Such a
// cell is replaced, for this view only, by its 8 children (tets: red refinement; hexes and pyramids:
// the 2x2x2 boxes of the reference cube; wedges: 4 triangles x 2 layers), each an exact restriction of
// the parent's shape functions, recursively, so each child gets its own bound and its own cull against
// the image (the part in front of the near plane). The children are an ordinary partition: the kernel
// samples each as a cell of its own with its own global id (the parent's with bits 40-55 = the child's
// code), so the expected particles per parent are unchanged (a Poisson process restricted to the
// parts of a partition of the cell).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/model/CellSetup.h"

namespace pbvr {

constexpr int kMaxNearLevels = 5;          // 8^5 children per cell at most: codes fit bits 40-55
constexpr double kNearWaste = 8.0;         // refine where the bound exceeds the weight at the far end 8x
constexpr double kNearMinCandidates = 16;  // ... and the cell expects at least this many candidates per pass
constexpr uint64_t kMaxNearChildren = uint64_t(1) << 21;  // per rank; past it the frame is refused

struct NearRefinement {
  MeshPartition mesh;            // the children: same origin, field layout and kinds as the parent mesh
  std::vector<uint8_t> refined;  // per parent cell: 1 where the children (or, dropped, nothing) replace it
  uint64_t parents = 0;          // cells refined
  uint64_t dropped = 0;          // cells crossing the near plane whose part in front misses the image
  bool overflow = false;         // more than kMaxNearChildren children were needed (none are kept)
};

// The 16-bit code (bits 40-55 of a child's global id) of child `index` in [0, 8^level) at `level` in
// [1, kMaxNearLevels]: distinct over all levels and indices, never 0.
uint32_t NearChildCode(int level, uint32_t index);

// Child d in [0, 8) of a cell of `kind` (nodes v[3 i ..], values s[i]) into cv, cs: the parent's
// shape functions at the child's reference nodes.
void NearChild(uint8_t kind, const float* v, const float* s, int d, float* cv, float* cs);

// Perspective views only (a parallel view's weight is constant: nothing to refine); none for cells
// whose global id uses bits 40-55. `minCandidates` per pass: cells expecting fewer stay whole.
NearRefinement RefineNearCells(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& view,
                               double minCandidates = kNearMinCandidates);

// The weight bound of the part of a cell (vertices v[3 i ..], n <= 8, in the view's coordinates) in
// front of the near plane, and whether that part may reach the image: the vertices in front and the
// crossings of the near plane by every vertex pair bound the part's projection. Returns 0 when nothing
// of the cell is in front or on screen; else 1 with *wMax = max |v| / max(zMin, nearZ)^3 and
// *zMax the largest vertex depth.
int ClippedCellViewBound(const device::ViewParams& view, const float* v, int n, float* wMax, float* zMax);

// Whether no cell inside `box` (x0 x1 y0 y1 z0 z1, partition coordinates) can be refined for this
// view: the box lies beyond the near plane and its own nearest depth, farthest depth and largest
// distance from the eye, which bound every such cell's, pass the waste test. RefineNearCells then
// skips its per-cell test (a view from outside the mesh: the usual case).
bool NoCellNearTheEye(const device::ViewParams& view, const std::array<float, 6>& box);

}  // namespace pbvr
