// libFuzzer target: mesh validation and conversion (pbvr::ConvertGrid, the path every file block
// and in-memory grid takes) on small grids built from the bytes: point count and coordinates
// (NaN, Inf, huge, duplicate), cells of any VTK type id with any connectivity (out of range,
// repeated, degenerate), a point or cell field of 1-3 components, optional GlobalCellIds. Any
// input converts or throws pbvr::DataError; anything else is a bug.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkObject.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/MeshReader.h"
#include "pbvr/Error.hpp"

namespace {

struct Bytes {
  const uint8_t* p;
  size_t n;
  uint8_t U8() { if (!n) return 0; --n; return *p++; }
  double Coord() {  // small integers mostly, sometimes any double (NaN, Inf, huge, tiny)
    const uint8_t tag = U8();
    if (tag < 200 || n < 8) return double(int(tag % 9) - 4) * 0.5;
    double d;
    std::memcpy(&d, p, 8);
    p += 8; n -= 8;
    return d;
  }
};

// Tets, hexes, wedges, pyramids, quadratic, and types pbvr skips. Not VTK_POLYHEDRON (42): VTK's
// InsertNextCell reads a polyhedron's ids as a face stream and itself reads past them.
const int kTypes[] = {10, 12, 13, 14, 24, 25, 1, 3, 5, 9, 7, 11, 255, 0};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] { vtkObject::GlobalWarningDisplayOff(); return true; }();
  (void)quiet;
  Bytes b{data, size};
  const int nPoints = b.U8() % 24, nCells = b.U8() % 8, flags = b.U8();
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  for (int i = 0; i < nPoints; ++i) {
    const double x = b.Coord(), y = b.Coord(), z = b.Coord();
    pts->InsertNextPoint(x, y, z);
  }
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(pts);
  for (int c = 0; c < nCells; ++c) {
    const int type = kTypes[b.U8() % (sizeof kTypes / sizeof kTypes[0])];
    const int n = b.U8() % 28;
    std::vector<vtkIdType> ids(static_cast<size_t>(n));
    for (auto& id : ids) id = vtkIdType(b.U8()) - (flags & 8 ? 4 : 0);  // out of range and negative too
    grid->InsertNextCell(type, n, ids.data());
  }
  const int comps = 1 + b.U8() % 3;
  const bool cellField = flags & 1;
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfComponents(comps);
  const vtkIdType tuples = cellField ? nCells : nPoints;
  for (vtkIdType i = 0; i < tuples - (flags & 16 ? 1 : 0); ++i)  // sometimes one tuple short
    for (int k = 0; k < comps; ++k) f->InsertNextValue(b.Coord());
  if (cellField) grid->GetCellData()->AddArray(f);
  else grid->GetPointData()->AddArray(f);
  if (flags & 2) {
    vtkNew<vtkIdTypeArray> gid;
    gid->SetName(pbvr::kGlobalIdsName);
    for (int c = 0; c < nCells; ++c) gid->InsertNextValue(vtkIdType(b.U8()) - 2);
    grid->GetCellData()->AddArray(gid);
  }
  pbvr::FieldRequest field{"f", flags & 4 ? "Magnitude" : (flags & 32 ? "1" : "")};
  try {
    pbvr::FieldMap map;
    pbvr::MeshPartition mesh = pbvr::ConvertGrid(grid, "fuzz", field, 0, (flags & 64) != 0, &map);
    (void)mesh;
  } catch (const pbvr::DataError&) {
  } catch (const pbvr::UsageError&) {
  }
  return 0;
}
