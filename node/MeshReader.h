// Reads unstructured meshes with VTK's readers into a MeshPartition.
#pragma once
#include <string>
#include <vector>

#include "node/MeshPartition.h"

namespace pbvr {

// Which scalar to extract: a named array and a component ("" for scalars, "magnitude", or "0","1",...).
struct FieldRequest {
  std::string name;
  std::string component;  // "" (1-component array), "magnitude", or a decimal index
};

// Reads `path` (.vtu .pvtu .vtk .e .exo .ex2) keeping only the requested array.
// Cells of unsupported types are skipped and counted in skippedCellTypes.
// Quadratic tetra/hexahedra are subdivided into linear children (see docs/scene.md).
// Throws DataError (naming file, array, cell or point) on any defect: missing/unreadable/truncated
// file, missing array, bad component, NaN/Inf in coordinates or field, out-of-range connectivity.
MeshPartition ReadMesh(const std::string& path, const FieldRequest& field);

// Summary for `pbvr info`: cells by type, points, arrays (association, components, range), bounds.
std::string DescribeMesh(const std::string& path);

}  // namespace pbvr
