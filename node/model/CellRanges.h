// Per-cell scalar range of the requested field, computed once per mesh and field: transfer-function
// culling is then a range check against the transfer function's support, valid for every pass,
// camera and (in situ) every new transfer function.
#pragma once
#include <vector>

#include "node/mesh/MeshPartition.h"

namespace pbvr {

struct CellRanges {
  std::vector<float> lo, hi;  // per cell: min and max of the field over its nodes (or its cell value)
};

CellRanges ComputeCellRanges(const MeshPartition& mesh);

}  // namespace pbvr
