// Cell conversion (internal to node/mesh): the builder that turns VTK grids into a MeshPartition,
// shared by ReadMesh (file blocks and .pvtu pieces) and ConvertGrid (in-memory grids).
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "node/mesh/MeshPartition.h"
#include "node/mesh/MeshReader.h"

class vtkDataArray;
class vtkUnstructuredGrid;

namespace pbvr::mesh_detail {

// Turns one tuple of the requested array into the scalar: a component, or the Euclidean norm.
struct ComponentPick {
  int index = 0;  // -1: magnitude
  double operator()(const double* tuple, int n) const {
    if (index >= 0) return tuple[index];
    double s = 0;
    for (int c = 0; c < n; ++c) s += tuple[c] * tuple[c];
    return std::sqrt(s);
  }
};

// Accumulates the converted cells of one or more grids, then finishes the partition.
class MeshBuilder {
 public:
  MeshBuilder(std::string path, FieldRequest field) : path_(std::move(path)), field_(std::move(field)) {}

  void Reserve(const std::vector<vtkUnstructuredGrid*>& grids);
  // Converts the grid's cells [first, last); their global ids are idBase + index (or the grid's
  // GlobalCellIds array). Children of a subdivided cell get the child index in the top byte.
  void Append(vtkUnstructuredGrid* grid, const std::string& where, int64_t first, int64_t last,
              uint64_t idBase);
  MeshPartition Finish(bool allowEmpty);
  // Records how the field's values map onto the partition (single-grid builds only).
  void RecordFieldMap(FieldMap* map) { map_ = map; }

 private:
  void BindField(vtkUnstructuredGrid* grid);
  void AppendCells(vtkUnstructuredGrid* grid, int64_t first, int64_t last);
  void CompactPoints();
  void CheckUsedPoints(int64_t nPts);
  void Convert(int type, const int32_t* ids, int64_t cell);
  void Emit(CellKind kind, std::initializer_list<int32_t> nodes, int64_t cell);
  void EmitLatticeHexes(const int32_t* lattice, int64_t cell);
  int32_t NewPoint(const std::array<double, 20>& w, int weightSet, const int32_t* ids);
  uint64_t GlobalIdOf(int64_t cell) const;
  void CheckUniqueIds() const;

  std::string path_, where_;
  FieldRequest field_;
  bool cellField_ = false, bound_ = false;
  MeshPartition mesh_;
  std::vector<double> xyz_;     // world coordinates of all points
  std::vector<double> value_;   // field value per point, or per output cell
  std::vector<uint8_t> used_;   // per point: referenced by a kept cell
  // Current grid:
  int64_t base_ = 0;            // index of its first point in xyz_
  int nComp_ = 1;
  ComponentPick pick_;
  std::vector<double> raw_;     // its field tuples (point or cell)
  vtkDataArray* globalIds_ = nullptr;
  uint64_t idBase_ = 0, currentId_ = 0;
  uint64_t children_ = 0;       // cells emitted for the current input cell
  FieldMap* map_ = nullptr;
  // Where each output cell came from, for messages about repeated global ids.
  struct Source {
    int64_t firstCell;            // the first output cell of this Append
    std::string where, label;     // where_ ("PATH: piece 3: ") and without the path ("piece 3: ")
  };
  std::vector<Source> sources_;
  std::vector<int64_t> inputCell_;  // per output cell: its cell in its grid
  bool idsFromArray_ = false;       // some grid gave a GlobalCellIds array (ids may repeat)
};

}  // namespace pbvr::mesh_detail
