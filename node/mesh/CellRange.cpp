#include <algorithm>

#include "node/mesh/MeshReader.h"

namespace pbvr {

MeshPartition KeepCellRange(const MeshPartition& mesh, int rank, int ranks) {
  const int64_t n = mesh.CellCount();
  return KeepCells(mesh, n * rank / ranks, n * (rank + 1) / ranks);
}

MeshPartition KeepCells(const MeshPartition& mesh, int64_t first, int64_t last) {
  MeshPartition out = mesh;
  out.kinds.assign(mesh.kinds.begin() + first, mesh.kinds.begin() + last);
  out.globalCellIds.assign(mesh.globalCellIds.begin() + first, mesh.globalCellIds.begin() + last);
  out.connectivity.assign(mesh.connectivity.begin() + mesh.offsets[first],
                          mesh.connectivity.begin() + mesh.offsets[last]);
  out.offsets.assign(mesh.offsets.begin() + first, mesh.offsets.begin() + last + 1);
  for (int64_t& o : out.offsets) o -= mesh.offsets[first];
  // Cut from a mesh whose ids were checked whole (MeshBuilder::CheckUniqueIds): no cross-rank check.
  out.idsGiven = false;
  out.idSources.clear();
  if (mesh.cellScalars) out.scalars.assign(mesh.scalars.begin() + first, mesh.scalars.begin() + last);
  if (mesh.HasColorField() && mesh.colorCellScalars)
    out.colorScalars.assign(mesh.colorScalars.begin() + first, mesh.colorScalars.begin() + last);
  if (mesh.cellScalars && !mesh.fieldValues.empty())
    out.fieldValues.assign(mesh.fieldValues.begin() + first, mesh.fieldValues.begin() + last);
  return out;
}

}  // namespace pbvr
