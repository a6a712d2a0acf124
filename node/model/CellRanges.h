// Per-cell scalar range of the requested field, computed once per mesh and field: transfer-function
// culling is then a range check against the transfer function's support, valid for every pass,
// camera and (in situ) every new transfer function.
#pragma once
#include <vector>

#include "node/mesh/MeshPartition.h"

namespace pbvr {

struct CellRanges {
  std::vector<float> lo, hi;  // per cell: min and max of the field over its nodes (or its cell value)
  // Per cell: the geometry's part of the thinning majorant, which depends on the mesh only: the
  // bound of the Jacobian weight of the kind it is sampled as (PyramidShape.h's SamplingWeightBound)
  // and that kind (its SamplingVolume is the other factor).
  std::vector<float> jacobianBound;
  std::vector<uint8_t> samplingKind;
};

CellRanges ComputeCellRanges(const MeshPartition& mesh);
// A new field on the same mesh: lo and hi again, the mesh's jacobianMajorant kept.
void UpdateFieldRanges(const MeshPartition& mesh, CellRanges& ranges);

}  // namespace pbvr
