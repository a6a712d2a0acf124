#include "mpi/MeshView.h"

#include <cmath>
#include <limits>
#include <string>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataSetAttributes.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkTypeInt32Array.h>
#include <vtkTypeInt64Array.h>
#include <vtkTypeUInt64Array.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "mpi/CollectiveErrors.h"

namespace pbvr {
namespace {

bool Supported(uint8_t type) {
  switch (type) {
    case cell::kTetra: case cell::kVoxel: case cell::kHexahedron: case cell::kWedge: case cell::kPyramid:
    case cell::kQuadraticTetra: case cell::kQuadraticHexahedron: case cell::kTriQuadraticHexahedron: return true;
    default: return false;
  }
}

// A VTK array over `data` (not copied, never freed by VTK).
template <typename Array, typename T>
vtkSmartPointer<Array> Wrap(const T* data, int64_t tuples, int components, const char* name = nullptr) {
  auto a = vtkSmartPointer<Array>::New();
  a->SetNumberOfComponents(components);
  if (name) a->SetName(name);
  using V = typename Array::ValueType;
  static_assert(sizeof(V) == sizeof(T));
  a->SetArray(reinterpret_cast<V*>(const_cast<T*>(data)), tuples * components, 1);
  return a;
}

vtkSmartPointer<vtkDataArray> WrapValues(const void* data, ValueType type, int64_t tuples, int components,
                                         const char* name) {
  if (type == ValueType::kFloat32)
    return Wrap<vtkFloatArray>(static_cast<const float*>(data), tuples, components, name);
  return Wrap<vtkDoubleArray>(static_cast<const double*>(data), tuples, components, name);
}

// Offsets and connectivity of one integer width, as vtkCellArray stores them; a view whose two
// arrays differ in width has its offsets widened or narrowed (a copy of cellCount + 1 values).
vtkSmartPointer<vtkCellArray> WrapCells(const MeshView& v, const std::string& w) {
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  const int64_t nOff = v.cellCount + 1;
  if (v.connectivityType == IndexType::kInt64) {
    auto conn = Wrap<vtkTypeInt64Array>(static_cast<const int64_t*>(v.connectivity), v.connectivitySize, 1);
    vtkSmartPointer<vtkTypeInt64Array> off;
    if (v.offsetType == IndexType::kInt64) {
      off = Wrap<vtkTypeInt64Array>(static_cast<const int64_t*>(v.offsets), nOff, 1);
    } else {
      off = vtkSmartPointer<vtkTypeInt64Array>::New();
      off->SetNumberOfValues(nOff);
      for (int64_t i = 0; i < nOff; ++i) off->SetValue(i, static_cast<const int32_t*>(v.offsets)[i]);
    }
    cells->SetData(off, conn);
  } else {
    auto conn = Wrap<vtkTypeInt32Array>(static_cast<const int32_t*>(v.connectivity), v.connectivitySize, 1);
    vtkSmartPointer<vtkTypeInt32Array> off;
    if (v.offsetType == IndexType::kInt32) {
      off = Wrap<vtkTypeInt32Array>(static_cast<const int32_t*>(v.offsets), nOff, 1);
    } else {
      off = vtkSmartPointer<vtkTypeInt32Array>::New();
      off->SetNumberOfValues(nOff);
      for (int64_t i = 0; i < nOff; ++i) {
        const int64_t o = static_cast<const int64_t*>(v.offsets)[i];
        if (o < 0 || o > v.connectivitySize)
          throw DataError(w + "offsets[" + std::to_string(i) + "] = " + std::to_string(o) +
                          " is outside the connectivity (" + std::to_string(v.connectivitySize) + " entries)");
        off->SetValue(i, int32_t(o));
      }
    }
    cells->SetData(off, conn);
  }
  return cells;
}

void CheckFieldShape(const FieldView& f, int64_t points, int64_t cells, const std::string& w) {
  const std::string where = w + "field '" + f.name + "': ";
  const int64_t expected = f.association == Association::kPoint ? points : cells;
  if (f.tuples != expected)
    throw DataError(where + std::to_string(f.tuples) + " tuples, expected " + std::to_string(expected) + " (one per " +
                    (f.association == Association::kPoint ? "point" : "cell") + ")");
  if (f.components < 1) throw DataError(where + "components must be >= 1 (got " + std::to_string(f.components) + ")");
  if (f.component != kMagnitude && (f.component < 0 || f.component >= f.components))
    throw UsageError(where + "component " + std::to_string(f.component) + " is not in [0, " +
                     std::to_string(f.components) + ") or kMagnitude");
  if (expected > 0 && !f.values) throw DataError(where + "values are missing (null)");
}

FieldRequest RequestOf(const FieldView& f) {
  FieldRequest r;
  r.name = f.name.empty() ? "field" : f.name;
  if (f.component == kMagnitude) r.component = "magnitude";
  else if (f.components > 1) r.component = std::to_string(f.component);
  return r;
}

void CheckView(const MeshView& v, const std::string& w) {
  if (v.pointCount < 0 || v.cellCount < 0 || v.connectivitySize < 0)
    throw DataError(w + "negative count (points " + std::to_string(v.pointCount) + ", cells " +
                    std::to_string(v.cellCount) + ", connectivity " + std::to_string(v.connectivitySize) + ")");
  if (v.pointCount > 0 && !v.points) throw DataError(w + "points are missing (null)");
  if (v.cellCount > 0 && (!v.cellTypes || !v.offsets)) throw DataError(w + "cell types or offsets are missing (null)");
  if (v.connectivitySize > 0 && !v.connectivity) throw DataError(w + "connectivity is missing (null)");
  for (int64_t c = 0; c < v.cellCount; ++c)
    if (!Supported(v.cellTypes[c]))
      throw DataError(w + "cell " + std::to_string(c) + ": unsupported cell type " + std::to_string(v.cellTypes[c]) +
                      " (supported VTK types: 10, 11, 12, 13, 14, 24, 25, 29)");
  CheckFieldShape(v.field, v.pointCount, v.cellCount, w);
}

// The view as a VTK grid over its own arrays (only mismatched offsets are copied).
vtkSmartPointer<vtkUnstructuredGrid> WrapGrid(const MeshView& v, const FieldRequest& request, const std::string& w) {
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> points;
  points->SetData(WrapValues(v.points, v.pointType, v.pointCount, 3, nullptr));
  grid->SetPoints(points);
  if (v.cellCount > 0) {
    auto types = Wrap<vtkUnsignedCharArray>(v.cellTypes, v.cellCount, 1);
    grid->SetCells(types, WrapCells(v, w));
  }
  vtkDataSetAttributes* attrs = v.field.association == Association::kPoint
                                    ? static_cast<vtkDataSetAttributes*>(grid->GetPointData())
                                    : static_cast<vtkDataSetAttributes*>(grid->GetCellData());
  attrs->AddArray(WrapValues(v.field.values, v.field.type, v.field.tuples, v.field.components, request.name.c_str()));
  if (v.globalCellIds)
    grid->GetCellData()->AddArray(Wrap<vtkTypeUInt64Array>(v.globalCellIds, v.cellCount, 1, kGlobalIdsName));
  if (v.ghostCells)
    grid->GetCellData()->AddArray(
        Wrap<vtkUnsignedCharArray>(v.ghostCells, v.cellCount, 1, vtkDataSetAttributes::GhostArrayName()));
  return grid;
}

}  // namespace

ViewedMesh ConvertMeshView(const MeshView& view, MPI_Comm comm) {
  if (view.colorField) {
    MeshView opacity = view, colour = view;
    opacity.colorField.reset();
    colour.colorField.reset();
    colour.field = *view.colorField;
    colour.field.borrow = false;
    ViewedMesh out = ConvertMeshView(opacity, comm);
    ViewedMesh c = ConvertMeshView(colour, comm);
    RunAgreed(comm, [&] { AttachColourField(out.partition, std::move(c.partition)); });
    return out;
  }
  int size;
  MPI_Comm_size(comm, &size);
  uint64_t idBase = 0;
  const uint64_t cells = uint64_t(std::max<int64_t>(view.cellCount, 0));
  MPI_Exscan(&cells, &idBase, 1, MPI_UINT64_T, MPI_SUM, comm);
  int rank;
  MPI_Comm_rank(comm, &rank);
  if (rank == 0) idBase = 0;  // MPI_Exscan leaves rank 0's result undefined
  ViewedMesh out;
  RunAgreed(comm, [&] {
    const std::string name = size > 1 ? "mesh view (rank " + std::to_string(rank) + ")" : "mesh view";
    CheckView(view, name + ": ");
    out.request = RequestOf(view.field);
    out.association = view.field.association;
    out.components = view.field.components;
    out.tuples = view.field.tuples;
    vtkSmartPointer<vtkUnstructuredGrid> grid = WrapGrid(view, out.request, name + ": ");
    out.partition = ConvertGrid(grid, name, out.request, idBase, size > 1, &out.map);
    out.identity = int64_t(out.map.source.size()) == out.tuples;
    for (size_t i = 0; out.identity && i < out.map.source.size(); ++i) out.identity = out.map.source[i] == int64_t(i);
    if (Borrowable(out, view.field)) {
      out.partition.scalars = {};
      out.partition.fieldValues = {};  // the borrowed array is the source (LocalUnits.h)
      out.partition.borrowedScalars = static_cast<const float*>(view.field.values);
    }
  });
  return out;
}

bool Borrowable(const ViewedMesh& mesh, const FieldView& field) {
  return field.borrow && field.type == ValueType::kFloat32 && field.components == 1 && mesh.identity;
}

void MapFieldView(const ViewedMesh& mesh, const FieldView& field, std::vector<double>& scalars,
                  std::array<double, 2>& range, const float*& borrowed) {
  const std::string where = std::string("update field '") + field.name + "': ";
  if (field.association != mesh.association)
    throw DataError(where + "association differs from the mesh's field (point vs cell data)");
  if (field.components != mesh.components)
    throw DataError(where + std::to_string(field.components) + " components, the mesh's field has " +
                    std::to_string(mesh.components));
  if (field.tuples != mesh.tuples)
    throw DataError(where + std::to_string(field.tuples) + " tuples, expected " + std::to_string(mesh.tuples));
  if (mesh.tuples > 0 && !field.values) throw DataError(where + "values are missing (null)");
  FieldView request = field;
  request.name = mesh.request.name;
  FieldRequest pick = RequestOf(request);
  if (pick.component != mesh.request.component)
    throw DataError(where + "component differs from the mesh's field");
  borrowed = nullptr;
  if (Borrowable(mesh, field)) {  // read in place: only the checks and the range
    const float* v = static_cast<const float*>(field.values);
    double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
    for (int64_t i = 0; i < mesh.tuples; ++i) {
      if (!std::isfinite(v[i]))
        throw DataError(where + (mesh.association == Association::kPoint ? "point " : "cell ") + std::to_string(i) +
                        ": non-finite value in array '" + mesh.request.name + "'");
      lo = std::min(lo, double(v[i]));
      hi = std::max(hi, double(v[i]));
    }
    range = {lo, hi};
    borrowed = v;
    scalars.clear();
    return;
  }
  MeshPartition m;
  MapField(mesh.map, field.values, field.type == ValueType::kFloat64, field.components, pick, m, where);
  scalars = std::move(m.fieldValues);  // in the field's units; the session normalises them
  range = m.scalarRange;
}

}  // namespace pbvr
