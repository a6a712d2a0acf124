// Splits a mesh held whole by every rank (a single-file read) into contiguous cell ranges of equal
// estimated work rather than equal cell count: a cell the transfer function culls costs only its
// range check; a visible tet subdivided k times counts 8^k cells. Ranges depend only on the mesh,
// the transfer function and the rank count, so every rank computes the same split without talking.
#pragma once
#include <cstdint>
#include <utility>

#include "node/MeshPartition.h"
#include "node/TransferFunction.h"

namespace pbvr {

constexpr double kCulledCellWork = 0.05;  // relative to a visible cell

// Cells [first, last) of rank `rank` of `ranks`.
std::pair<int64_t, int64_t> CellRangeByWork(const MeshPartition& whole, const TransferFunction& tf, int subdivide,
                                            int rank, int ranks);

}  // namespace pbvr
