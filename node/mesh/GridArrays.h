// Raw access to a VTK grid's arrays and the consistency checks on them (internal to node/mesh).
// The checks throw DataError with messages that start with `where` ("PATH: " or
// "PATH: block I: ").
#pragma once
#include <string>
#include <vector>

#include <vtkCellArray.h>

class vtkDataArray;
class vtkUnstructuredGrid;

namespace pbvr::mesh_detail {

// Appends all values of `a` (tuple-major) to `out` as doubles.
void AppendDoubles(vtkDataArray* a, std::vector<double>& out);
std::vector<double> ToDoubles(vtkDataArray* a);

// Calls f(offsets, connectivity) with typed pointers into the cell array's own storage.
template <typename F>
void VisitCellArrays(vtkCellArray* cells, F&& f) {
  if (cells->IsStorage64Bit())
    f(cells->GetOffsetsArray64()->GetPointer(0), cells->GetConnectivityArray64()->GetPointer(0));
  else
    f(cells->GetOffsetsArray32()->GetPointer(0), cells->GetConnectivityArray32()->GetPointer(0));
}

// VTK's class name for a cell type ("vtkTetra").
std::string CellTypeName(int type);

// Checks that the cell arrays of `grid` are consistent (sizes, monotone offsets) before any use.
void CheckCellArrays(const std::string& where, vtkUnstructuredGrid* grid);
// Every array must have one tuple per point (cell): VTK does not check this for truncated files.
void CheckArraySizes(const std::string& where, vtkUnstructuredGrid* grid);
// Checks every cell's point ids (for readers that keep cells unconverted: what ReadMesh would
// reject, they reject too).
void CheckAllPointIds(const std::string& where, vtkUnstructuredGrid* grid);

}  // namespace pbvr::mesh_detail
