// The public mesh reads: ReadMesh (a rank's cell range of a file, or of a .pvtu read piece by
// piece), ReadWholeGrid (`pbvr partition`) and SetOrigin. The formats are read in FormatReaders,
// checked in TruncationChecks and GridArrays and converted in CellConversion; `pbvr info` is in
// MeshInfo.cpp.
#include "node/mesh/MeshReader.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <vtkAppendFilter.h>
#include <vtkCellData.h>
#include <vtkFieldData.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "node/mesh/CellConversion.h"
#include "node/mesh/FormatReaders.h"
#include "node/mesh/GridArrays.h"
#include "node/mesh/PieceConsistency.h"
#include "node/mesh/TruncationChecks.h"
#include "node/mesh/VtkQuiet.h"
#include "pbvr/Error.hpp"

namespace pbvr {
using namespace mesh_detail;

namespace {

// Cells in file order ([0, total) over all pieces or blocks); rank r of n keeps [total*r/n, total*(r+1)/n).
struct CellRange {
  int64_t first = 0, last = 0;
  static CellRange Of(int64_t total, int rank, int ranks) {
    return {total * rank / ranks, total * (rank + 1) / ranks};
  }
};

}  // namespace

// A .vtu's cell count from its <Piece NumberOfCells="..."> headers, without reading its data.
int64_t mesh_detail::PieceCellCount(const std::string& piece, const std::string& head) {
  int64_t cells = 0;
  bool found = false;
  const std::string key = "NumberOfCells=\"";
  for (size_t at = head.find(key); at != std::string::npos; at = head.find(key, at)) {
    at += key.size();
    cells += std::strtoll(head.c_str() + at, nullptr, 10);
    found = true;
  }
  if (!found) throw DataError(piece + ": no <Piece NumberOfCells=...> header (not a .vtu piece?)");
  return cells;
}

int64_t mesh_detail::PieceCellCount(const std::string& piece) {
  CheckXmlTail(piece);
  std::string head = ReadRange(piece, 0, size_t(std::min<uintmax_t>(FileSize(piece), 1 << 20)));
  return PieceCellCount(piece, head.substr(0, head.find("<AppendedData")));
}

namespace {

// .pvtu: reads only the pieces that overlap this rank's cell range.
void AppendPvtuRange(const std::string& path, int rank, int ranks, const ArrayChoice& choice, QuietVtk& quiet,
                     MeshBuilder& builder) {
  CheckXmlTail(path);
  const std::vector<std::string> pieces = PvtuPieces(path);
  if (pieces.empty()) throw DataError(path + ": no <Piece Source=...> entries");
  std::vector<std::string> heads;
  for (const std::string& piece : pieces) heads.push_back(PieceHead(piece));
  CheckPvtuPieces(path, pieces, heads);
  std::vector<int64_t> start{0};
  for (size_t i = 0; i < pieces.size(); ++i) start.push_back(start.back() + PieceCellCount(pieces[i], heads[i]));
  const CellRange mine = CellRange::Of(start.back(), rank, ranks);
  for (size_t i = 0; i < pieces.size(); ++i) {
    const int64_t first = std::max(mine.first, start[i]), last = std::min(mine.last, start[i + 1]);
    if (first >= last) continue;
    const Loaded m = ReadXml<vtkXMLUnstructuredGridReader>(pieces[i], choice, quiet);
    builder.Reserve(m.grids);
    builder.Append(m.grids[0], "piece " + std::to_string(i) + ": ", first - start[i], last - start[i], uint64_t(start[i]));
  }
}

// One file (possibly several blocks): every rank reads it and keeps its range.
void AppendFileRange(const std::string& path, int rank, int ranks, const ArrayChoice& choice, QuietVtk& quiet,
                     MeshBuilder& builder) {
  const Loaded m = Load(path, choice, quiet);
  std::vector<int64_t> start{0};
  for (vtkUnstructuredGrid* g : m.grids) start.push_back(start.back() + g->GetNumberOfCells());
  const CellRange mine = CellRange::Of(start.back(), rank, ranks);
  builder.Reserve(m.grids);
  for (size_t i = 0; i < m.grids.size(); ++i) {
    const int64_t first = std::max(mine.first, start[i]), last = std::min(mine.last, start[i + 1]);
    builder.Append(m.grids[i], BlockLabel(m, i), std::max<int64_t>(first - start[i], 0),
                   std::max<int64_t>(last - start[i], 0), uint64_t(start[i]));
  }
}

// Drops the point and cell arrays not named in `keep` (none named: keeps all); ids and ghosts stay.
void KeepArrays(const std::string& path, vtkUnstructuredGrid* grid, const std::vector<std::string>& keep) {
  if (keep.empty()) return;
  vtkFieldData* pd = grid->GetPointData();
  vtkFieldData* cd = grid->GetCellData();
  for (const std::string& name : keep)
    if (!pd->GetAbstractArray(name.c_str()) && !cd->GetAbstractArray(name.c_str())) {
      std::vector<std::string> names;
      for (vtkFieldData* fd : {pd, cd})
        for (int i = 0; i < fd->GetNumberOfArrays(); ++i)
          if (fd->GetArrayName(i)) names.emplace_back(fd->GetArrayName(i));
      ThrowMissingArray(path, name, names);
    }
  for (vtkFieldData* fd : {pd, cd})
    for (int i = fd->GetNumberOfArrays() - 1; i >= 0; --i) {
      const std::string name = fd->GetArrayName(i) ? fd->GetArrayName(i) : "";
      const bool kept = std::find(keep.begin(), keep.end(), name) != keep.end() || name == kGlobalIdsName ||
                        name == vtkDataSetAttributes::GhostArrayName();
      if (!kept) fd->RemoveArray(i);
    }
}

}  // namespace

// VTK 9.1's readers at times leave empty polyhedron face arrays on a merged grid without polyhedra
// (seen on .pvtu input), and vtkExtractCells (pbvr partition) then reads past them: rebuild the grid
// without them.
void DropEmptyFaceArrays(vtkSmartPointer<vtkUnstructuredGrid>& grid) {
  vtkIdTypeArray* faceLocations = grid->GetFaceLocations();
  if (!faceLocations || faceLocations->GetNumberOfTuples() >= grid->GetNumberOfCells()) return;
  auto clean = vtkSmartPointer<vtkUnstructuredGrid>::New();
  clean->SetPoints(grid->GetPoints());
  clean->SetCells(grid->GetCellTypesArray(), grid->GetCells());
  clean->GetPointData()->ShallowCopy(grid->GetPointData());
  clean->GetCellData()->ShallowCopy(grid->GetCellData());
  clean->GetFieldData()->ShallowCopy(grid->GetFieldData());
  grid = clean;
}

vtkSmartPointer<vtkUnstructuredGrid> ReadWholeGrid(const std::string& path, const std::vector<std::string>& arrays) {
  QuietVtk quiet;
  const Loaded m = Load(path, ArrayChoice{}, quiet);
  for (size_t i = 0; i < m.grids.size(); ++i) {
    const std::string where = path + ": " + BlockLabel(m, i);
    CheckCellArrays(where, m.grids[i]);
    CheckArraySizes(where, m.grids[i]);
    CheckAllPointIds(where, m.grids[i]);
  }
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  if (m.grids.size() == 1) {
    grid->ShallowCopy(m.grids[0]);
  } else {
    vtkNew<vtkAppendFilter> append;  // keeps the arrays common to all blocks
    quiet.Watch(append);
    for (vtkUnstructuredGrid* g : m.grids) append->AddInputData(g);
    append->Update();
    quiet.Check(path);
    grid->ShallowCopy(append->GetOutput());
  }
  DropEmptyFaceArrays(grid);
  KeepArrays(path, grid, arrays);
  return grid;
}

void AttachColourField(MeshPartition& mesh, MeshPartition&& colour) {
  // The same file, cells and conversion: the same cells and points in the same order.
  if (colour.CellCount() != mesh.CellCount() || colour.PointCount() != mesh.PointCount() ||
      colour.connectivity != mesh.connectivity)
    throw InternalError("colour field: its conversion gave other cells or points than the opacity field's");
  mesh.colorScalars = std::move(colour.scalars);
  if (colour.borrowedScalars) mesh.colorScalars.assign(colour.borrowedScalars, colour.borrowedScalars + colour.ScalarCount());
  mesh.colorField = true;
  mesh.colorCellScalars = colour.cellScalars;
  mesh.colorScalarRange = colour.scalarRange;
}

void SetOrigin(MeshPartition& mesh, const std::array<double, 3>& origin, double scale) {
  mesh.origin = origin;
  mesh.scale = scale;
  mesh.points.resize(mesh.worldPoints.size());
  for (size_t i = 0; i < mesh.worldPoints.size(); ++i) {
    const double x = (mesh.worldPoints[i] - origin[i % 3]) / scale;
    mesh.points[i] = std::isfinite(x) ? static_cast<float>(x) : 0.0f;
  }
}

bool IsPartitionedFile(const std::string& path) { return FormatOf(path) == Format::kPvtu; }

MeshPartition ReadMesh(const std::string& path, const FieldRequest& field, int rank, int ranks, bool whole) {
  if (!field.colorName.empty()) {
    FieldRequest opacity = field, colour = field;
    opacity.colorName.clear();
    colour.name = field.colorName;
    colour.component = field.colorComponent;
    colour.colorName.clear();
    MeshPartition mesh = ReadMesh(path, opacity, rank, ranks, whole);
    AttachColourField(mesh, ReadMesh(path, colour, rank, ranks, whole));
    return mesh;
  }
  QuietVtk quiet;
  const ArrayChoice choice{false, field.name};
  MeshBuilder builder(path, field);
  if (FormatOf(path) == Format::kPvtu) {
    CheckReadable(path);
    AppendPvtuRange(path, rank, ranks, choice, quiet, builder);
  } else {
    AppendFileRange(path, whole ? 0 : rank, whole ? 1 : ranks, choice, quiet, builder);
  }
  return builder.Finish(ranks > 1);
}

}  // namespace pbvr
