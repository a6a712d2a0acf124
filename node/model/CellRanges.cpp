#include "node/model/CellRanges.h"

#include <algorithm>
#include <cmath>

#include "common/ParallelFor.h"
#include "node/device/DeviceMath.h"

namespace pbvr {

CellRanges ComputeCellRanges(const MeshPartition& mesh) {
  CellRanges r;
  UpdateFieldRanges(mesh, r);
  r.jacobianBound.resize(r.lo.size());
  r.samplingKind.resize(r.lo.size());
  ParallelFor(mesh.CellCount(), [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; ++c) {
      float v[24];
      mesh.CellPoints(c, v);
      const int kind = device::SamplingKind(mesh.kinds[c], v);
      r.samplingKind[size_t(c)] = uint8_t(kind);
      r.jacobianBound[size_t(c)] = device::SamplingWeightBound(kind, v);
    }
  });
  return r;
}

void UpdateFieldRanges(const MeshPartition& mesh, CellRanges& r) {
  const int64_t n = mesh.CellCount();
  r.lo.resize(size_t(n));
  r.hi.resize(size_t(n));
  ParallelFor(n, [&](int64_t begin, int64_t end) {
    for (int64_t c = begin; c < end; ++c) {
      float lo = INFINITY, hi = -INFINITY;
      if (mesh.cellScalars) {
        lo = hi = mesh.Scalars()[size_t(c)];
      } else {
        for (int64_t o = mesh.offsets[c]; o < mesh.offsets[c + 1]; ++o) {
          const float s = mesh.Scalars()[size_t(mesh.connectivity[o])];
          if (std::isnan(s)) {  // ("nan" allowed) NaN anywhere in the cell: a NaN range, culled
            lo = hi = s;
            break;
          }
          lo = std::min(lo, s), hi = std::max(hi, s);
        }
      }
      r.lo[size_t(c)] = lo;
      r.hi[size_t(c)] = hi;
    }
  });
}

}  // namespace pbvr
