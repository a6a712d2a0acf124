// Reads unstructured meshes with VTK's readers into a MeshPartition.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "node/mesh/MeshPartition.h"
#include "pbvr/Settings.hpp"

class vtkUnstructuredGrid;

namespace pbvr {

// The cell array that carries global cell ids (pbvr partition writes it; a mesh view may give it).
inline constexpr const char* kGlobalIdsName = "GlobalCellIds";

// Reads `path` (.vtu .pvtu .vtk .e .exo .ex2) keeping only the requested array.
// Cells of unsupported types are skipped and counted in skippedCellTypes.
// Quadratic tetra/hexahedra are subdivided into linear children (see docs/scene.md).
// Points no kept cell uses are dropped.
// Throws DataError (naming file, array, cell or point) on any defect: missing/unreadable/truncated
// file, missing array, bad component, NaN/Inf in coordinates or field, out-of-range connectivity.
//
// Partitions: the cells of all pieces (.pvtu, in piece order) or blocks form one global index space;
// rank r of `ranks` keeps cells [total*r/ranks, total*(r+1)/ranks) and reads only the .pvtu pieces
// overlapping that range (a single file is read whole by every rank, then cut). Global cell ids are
// that index (or the file's GlobalCellIds cell array); children of subdivided cells add their child
// index in the top byte. With ranks > 1 an empty range is not an error and nothing is printed.
// Not thread-safe (it swaps VTK's process-wide output window while reading).
// whole = true: a single file's cells are all kept (the caller cuts, e.g. by work); messages as for
// rank of ranks. Partitioned files (.pvtu) are always cut by index.
MeshPartition ReadMesh(const std::string& path, const FieldRequest& field, int rank = 0, int ranks = 1,
                       bool whole = false);
bool IsPartitionedFile(const std::string& path);  // .pvtu

// How a partition's field values come from its input grid's tuples, so that new values of the same
// array layout update the partition without converting the mesh again (ConvertGrid, MapField).
struct FieldMap {
  bool cellField = false;
  int64_t inputTuples = 0;  // tuples of the input array (points or cells)
  // Per partition point (cell): the input tuple, or -1 - k for derived point k (a point a
  // quadratic hexahedron adds: its cell's 20 input points with one of the lattice's weight sets).
  std::vector<int64_t> source;
  std::vector<std::array<int32_t, 20>> derivedNodes;
  std::vector<uint8_t> derivedWeightSet;
};

// Converts an in-memory grid (e.g. one that wraps a simulation's arrays) as ReadMesh converts a
// file's block: the same checks (DataError prefixed with `name`) and conversion. Global ids are the
// grid's GlobalCellIds cell array, else idBase + cell index. `map` (optional) receives how the
// field maps onto the partition.
MeshPartition ConvertGrid(vtkUnstructuredGrid* grid, const std::string& name, const FieldRequest& field,
                          uint64_t idBase, bool allowEmpty, FieldMap* map = nullptr);
// The partition's scalars and scalarRange from new tuples (`nComp` per tuple, float or double) of
// the array ConvertGrid converted, through its map. DataError (prefixed with `where`) on NaN/Inf.
void MapField(const FieldMap& map, const void* tuples, bool doubles, int nComp, const FieldRequest& field,
              MeshPartition& mesh, const std::string& where);

// Gives `mesh` the colour field of `colour`: a conversion of the same cells with the colour array as
// its field (the same cells and points, checked).
void AttachColourField(MeshPartition& mesh, MeshPartition&& colour);

// Rank r's cell range of an in-memory mesh (as ReadMesh cuts files); points are kept whole.
MeshPartition KeepCellRange(const MeshPartition& mesh, int rank, int ranks);
// Cells [first, last) of an in-memory mesh; points are kept whole.
MeshPartition KeepCells(const MeshPartition& mesh, int64_t first, int64_t last);

// Re-expresses the float points relative to `origin`, in units of `scale`, from mesh.worldPoints
// (ranks share one origin and scale so that images do not depend on the rank count).
void SetOrigin(MeshPartition& mesh, const std::array<double, 3>& origin, double scale = 1.0);

// The whole of `path` as one grid (blocks appended in order), with every VTK array or only the point/cell
// arrays named in `arrays` (plus GlobalCellIds and ghost markers); for `pbvr partition`. Cells are
// checked (offsets, point ids, array sizes) but not converted. Throws DataError naming file or array.
vtkSmartPointer<vtkUnstructuredGrid> ReadWholeGrid(const std::string& path, const std::vector<std::string>& arrays);

// Summary for `pbvr info`: cells by type, points, arrays (association, components, range), bounds.
std::string DescribeMesh(const std::string& path);

}  // namespace pbvr
