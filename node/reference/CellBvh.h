// A bounding-volume hierarchy over cells' bounding boxes (binned SAH, flat depth-first node array):
// the candidate cells of a ray for the reference ray caster.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "node/mesh/MeshPartition.h"

namespace pbvr {

class CellBvh {
 public:
  // Over the listed cells of `mesh`. Boxes are padded outwards (relative 1e-7 of their diagonal, then
  // rounded out to float) so rays along faces and edges still find their cells.
  CellBvh(const MeshPartition& mesh, const std::vector<int64_t>& cells);

  // Appends every cell whose box meets the ray origin + t dir for t in [tMin, tMax] (inclusive).
  void Query(const std::array<double, 3>& origin, const std::array<double, 3>& dir, double tMin, double tMax,
             std::vector<int64_t>& cells) const;

  size_t NodeCount() const { return nodes_.size(); }

 private:
  struct Node {
    float lo[3], hi[3];
    int32_t first;  // leaf: first item; inner: index of the right child (the left child follows)
    int32_t count;  // leaf: number of items (> 0); inner: 0
  };
  struct Build;

  std::vector<Node> nodes_;
  std::vector<int64_t> items_;  // cell ids in leaf order
};

}  // namespace pbvr
