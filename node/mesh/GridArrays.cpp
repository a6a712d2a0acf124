// Raw access to a VTK grid's arrays, and the consistency checks run on a grid before its cells
// or arrays are used: VTK does not check them for damaged or truncated files.
#include "node/mesh/GridArrays.h"

#include <vtkAbstractArray.h>
#include <vtkCellData.h>
#include <vtkCellTypes.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

void CheckTupleCount(const std::string& where, const char* assoc, vtkAbstractArray* a, int64_t expected) {
  if (a->GetNumberOfTuples() != expected)
    throw DataError(where + assoc + " array '" + a->GetName() + "' has " + std::to_string(a->GetNumberOfTuples()) +
                    " tuples, expected " + std::to_string(expected));
}

}  // namespace

// Fast paths for float and double; other types tuple by tuple.
void AppendDoubles(vtkDataArray* a, std::vector<double>& out) {
  const int nc = a->GetNumberOfComponents();
  const int64_t n = a->GetNumberOfTuples() * nc;
  const size_t start = out.size();
  if (auto* f = vtkFloatArray::FastDownCast(a)) {
    out.insert(out.end(), f->GetPointer(0), f->GetPointer(0) + n);
  } else if (auto* d = vtkDoubleArray::FastDownCast(a)) {
    out.insert(out.end(), d->GetPointer(0), d->GetPointer(0) + n);
  } else {
    out.resize(start + n);
    for (int64_t t = 0; t < a->GetNumberOfTuples(); ++t) a->GetTuple(t, out.data() + start + t * nc);
  }
}

std::vector<double> ToDoubles(vtkDataArray* a) {
  std::vector<double> out;
  out.reserve(a->GetNumberOfTuples() * a->GetNumberOfComponents());
  AppendDoubles(a, out);
  return out;
}

std::string CellTypeName(int type) { return vtkCellTypes::GetClassNameFromTypeId(type); }

void CheckCellArrays(const std::string& where, vtkUnstructuredGrid* grid) {
  vtkCellArray* cells = grid->GetCells();
  vtkUnsignedCharArray* types = grid->GetCellTypesArray();
  const int64_t n = grid->GetNumberOfCells();
  if (n == 0) return;
  if (!cells || !types || types->GetNumberOfTuples() != n || cells->GetNumberOfCells() != n ||
      cells->GetOffsetsArray()->GetNumberOfTuples() != n + 1)
    throw DataError(where + "inconsistent cell arrays (" + std::to_string(n) + " cells)");
  const int64_t nConn = cells->GetConnectivityArray()->GetNumberOfTuples();
  VisitCellArrays(cells, [&](const auto* off, const auto*) {
    if (off[0] != 0 || off[n] != nConn)
      throw DataError(where + "cell offsets do not span the connectivity (" + std::to_string(nConn) + " ids)");
    for (int64_t c = 0; c < n; ++c)
      if (off[c + 1] < off[c]) throw DataError(where + "cell " + std::to_string(c) + ": decreasing offset");
  });
}

void CheckArraySizes(const std::string& where, vtkUnstructuredGrid* grid) {
  vtkPointData* pd = grid->GetPointData();
  for (int i = 0; i < pd->GetNumberOfArrays(); ++i)
    CheckTupleCount(where, "point", pd->GetAbstractArray(i), grid->GetNumberOfPoints());
  vtkCellData* cd = grid->GetCellData();
  for (int i = 0; i < cd->GetNumberOfArrays(); ++i)
    CheckTupleCount(where, "cell", cd->GetAbstractArray(i), grid->GetNumberOfCells());
  if (grid->GetNumberOfPoints() > 0 && !grid->GetPoints())
    throw DataError(where + "points declared but missing");
}

void CheckAllPointIds(const std::string& where, vtkUnstructuredGrid* grid) {
  const int64_t n = grid->GetNumberOfCells(), nPts = grid->GetNumberOfPoints();
  if (n == 0) return;
  VisitCellArrays(grid->GetCells(), [&](const auto* off, const auto* conn) {
    for (int64_t c = 0; c < n; ++c)
      for (auto k = off[c]; k < off[c + 1]; ++k)
        if (conn[k] < 0 || conn[k] >= nPts)
          throw DataError(where + "cell " + std::to_string(c) + ": point id " + std::to_string(conn[k]) +
                          " out of range [0, " + std::to_string(nPts) + ")");
  });
}

}  // namespace pbvr::mesh_detail
