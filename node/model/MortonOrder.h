// Morton (Z-order) codes of points and the order of points along the curve: spatially coherent
// runs for partitioning and for the order in which cells are visited (z-buffer locality).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

// Indices of the points (x y z per point) sorted by the Morton code of each point quantised over the
// points' bounding cube (21 bits per axis); a stable sort, so ties keep their input order.
std::vector<size_t> MortonOrder(const std::vector<double>& xyz);

}  // namespace pbvr
