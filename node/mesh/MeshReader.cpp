// Reads .vtu/.pvtu/.vtk/Exodus meshes with VTK, validates them and converts the supported cells
// (linear tet/hex/voxel/wedge/pyramid, quadratic tet/hex) into a MeshPartition.
#include "node/mesh/MeshReader.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <sstream>
#include <type_traits>

#include <vtkAppendFilter.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCellTypes.h>
#include <vtkCompositeDataIterator.h>
#include <vtkCompositeDataSet.h>
#include <vtkDataArraySelection.h>
#include <vtkDoubleArray.h>
#include <vtkExodusIIReader.h>
#include <vtkFieldData.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkQuadraticHexahedron.h>
#include <vtkSmartPointer.h>
#include <vtkTriQuadraticHexahedron.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkXMLPUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "node/mesh/FormatReaders.h"
#include "node/mesh/GridArrays.h"
#include "node/mesh/TruncationChecks.h"
#include "node/mesh/VtkQuiet.h"
#include "pbvr/Error.hpp"

namespace pbvr {
using namespace mesh_detail;

namespace {

std::string FormatValue(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// Field component selection.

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

ComponentPick ParseComponent(const FieldRequest& field, int nComp) {
  const std::string hint = "field '" + field.name + "' has " + std::to_string(nComp) +
                           " components; use \"magnitude\" or 0.." + std::to_string(nComp - 1);
  if (field.component == "magnitude") return {-1};
  if (field.component.empty()) {
    if (nComp != 1) throw UsageError("component: " + hint);
    return {0};
  }
  const bool digits = field.component.size() <= 9 &&
                      std::all_of(field.component.begin(), field.component.end(), [](unsigned char c) { return std::isdigit(c); });
  const int index = digits ? std::stoi(field.component) : -1;
  if (index < 0 || index >= nComp)
    throw UsageError("component: '" + field.component + "' is not valid: " + hint);
  return {index};
}

// ---------------------------------------------------------------------------------------------
// Cell conversion tables.

// Quadratic tetra -> 8 linear tets: 4 corner tets and 4 around the octahedron diagonal 6-8.
constexpr int kQuadTetChildren[8][4] = {{0, 4, 6, 7}, {4, 1, 5, 8}, {6, 5, 2, 9}, {7, 8, 9, 3},
                                        {6, 8, 4, 5}, {6, 8, 5, 9}, {6, 8, 9, 7}, {6, 8, 7, 4}};
constexpr int kVoxelOrder[8] = {0, 1, 3, 2, 4, 5, 7, 6};
constexpr int kHexCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                  {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

// A quadratic hexahedron's nodes on the 3x3x3 lattice of its reference cube (lattice i+3j+9k).
struct HexLattice {
  std::array<int, 27> node;                    // cell node at each lattice point, -1 if none
  std::vector<std::array<double, 20>> weights; // 20-node shape functions at the missing points
};

HexLattice MakeLattice(vtkCell* cell, bool serendipity) {
  HexLattice lattice;
  lattice.node.fill(-1);
  const double* pc = cell->GetParametricCoords();
  for (int n = 0; n < cell->GetNumberOfPoints(); ++n) {
    const int i = static_cast<int>(std::lround(pc[3 * n] * 2)), j = static_cast<int>(std::lround(pc[3 * n + 1] * 2)),
              k = static_cast<int>(std::lround(pc[3 * n + 2] * 2));
    lattice.node[i + 3 * j + 9 * k] = n;
  }
  if (serendipity) {
    for (int l = 0; l < 27; ++l) {
      if (lattice.node[l] >= 0) continue;
      const double r[3] = {(l % 3) * 0.5, (l / 3 % 3) * 0.5, (l / 9) * 0.5};
      std::array<double, 20> w;
      vtkQuadraticHexahedron::InterpolationFunctions(r, w.data());
      lattice.weights.push_back(w);
    }
  }
  return lattice;
}

const HexLattice& QuadraticHexLattice() {
  static const HexLattice lattice = MakeLattice(vtkNew<vtkQuadraticHexahedron>(), true);
  return lattice;
}

const HexLattice& TriQuadraticHexLattice() {
  static const HexLattice lattice = MakeLattice(vtkNew<vtkTriQuadraticHexahedron>(), false);
  return lattice;
}

// What one input cell of a VTK type becomes: its node count (0: unsupported type), and the
// output cells, connectivity ids and new points it yields.
struct CellShape {
  int nodes = 0, cells = 0, ids = 0, newPoints = 0;
};

CellShape ShapeOf(int type) {
  switch (type) {
    case VTK_TETRA: return {4, 1, 4, 0};
    case VTK_HEXAHEDRON: return {8, 1, 8, 0};
    case VTK_VOXEL: return {8, 1, 8, 0};
    case VTK_WEDGE: return {6, 1, 6, 0};
    case VTK_PYRAMID: return {5, 1, 8, 0};
    case VTK_QUADRATIC_TETRA: return {10, 8, 32, 0};
    case VTK_QUADRATIC_HEXAHEDRON: return {20, 8, 64, 7};
    case VTK_TRIQUADRATIC_HEXAHEDRON: return {27, 8, 64, 0};
    default: return {};
  }
}

// ---------------------------------------------------------------------------------------------
// Mesh assembly.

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
};

// Sizes every output array once (growing them cell by cell costs more than the conversion).
void MeshBuilder::Reserve(const std::vector<vtkUnstructuredGrid*>& grids) {
  size_t cells = 0, ids = 0, points = 0;
  for (vtkUnstructuredGrid* g : grids) {
    points += g->GetNumberOfPoints();
    vtkUnsignedCharArray* types = g->GetCellTypesArray();
    if (!types || types->GetNumberOfTuples() != g->GetNumberOfCells()) continue;  // Append reports it
    for (vtkIdType c = 0; c < types->GetNumberOfTuples(); ++c) {
      const CellShape shape = ShapeOf(types->GetValue(c));
      cells += shape.cells;
      ids += shape.ids;
      points += shape.newPoints;
    }
  }
  mesh_.kinds.reserve(cells);
  mesh_.offsets.reserve(cells + 1);
  mesh_.globalCellIds.reserve(cells);
  mesh_.connectivity.reserve(ids);
  xyz_.reserve(3 * points);
  used_.reserve(points);
  value_.reserve(std::max(cells, points));
}

void MeshBuilder::Append(vtkUnstructuredGrid* grid, const std::string& where, int64_t first, int64_t last,
                         uint64_t idBase) {
  where_ = path_ + ": " + where;
  CheckCellArrays(where_, grid);
  CheckArraySizes(where_, grid);
  BindField(grid);
  const int64_t nPts = grid->GetNumberOfPoints();
  if (xyz_.size() / 3 + nPts > std::numeric_limits<int32_t>::max())
    throw DataError(where_ + "too many points for 32-bit connectivity");
  base_ = static_cast<int64_t>(xyz_.size() / 3);
  if (nPts > 0) AppendDoubles(grid->GetPoints()->GetData(), xyz_);
  used_.resize(base_ + nPts, 0);
  if (!cellField_)
    for (int64_t p = 0; p < nPts; ++p) value_.push_back(pick_(&raw_[p * nComp_], nComp_));
  idBase_ = idBase;
  globalIds_ = grid->GetCellData()->GetArray(kGlobalIdsName);
  if (globalIds_ && (globalIds_->GetNumberOfComponents() != 1 || globalIds_->GetNumberOfTuples() != grid->GetNumberOfCells()))
    throw DataError(where_ + "cell array '" + kGlobalIdsName + "' must have one value per cell");
  AppendCells(grid, first, last);
  CheckUsedPoints(nPts);
}

// Finds the requested array (point data preferred) and checks the component.
void MeshBuilder::BindField(vtkUnstructuredGrid* grid) {
  vtkDataArray* a = grid->GetPointData()->GetArray(field_.name.c_str());
  bool cell = false;
  if (!a) {
    a = grid->GetCellData()->GetArray(field_.name.c_str());
    cell = a != nullptr;
  }
  if (!a) {
    std::vector<std::string> names;
    for (vtkFieldData* fd : {static_cast<vtkFieldData*>(grid->GetPointData()), static_cast<vtkFieldData*>(grid->GetCellData())})
      for (int i = 0; i < fd->GetNumberOfArrays(); ++i)
        if (fd->GetArrayName(i)) names.emplace_back(fd->GetArrayName(i));
    ThrowMissingArray(path_, field_.name, names);
  }
  if (bound_ && cell != cellField_)
    throw DataError(where_ + "array '" + field_.name + "' is point data in one block and cell data in another");
  cellField_ = cell;
  bound_ = true;
  nComp_ = a->GetNumberOfComponents();
  pick_ = ParseComponent(field_, nComp_);
  raw_.clear();
  AppendDoubles(a, raw_);
}

void MeshBuilder::AppendCells(vtkUnstructuredGrid* grid, int64_t first, int64_t last) {
  const int64_t n = grid->GetNumberOfCells(), nPts = grid->GetNumberOfPoints();
  if (n == 0 || first >= last) return;
  const uint8_t* types = grid->GetCellTypesArray()->GetPointer(0);
  const uint8_t* ghosts = nullptr;
  if (auto* g = vtkUnsignedCharArray::SafeDownCast(grid->GetCellData()->GetArray(vtkDataSetAttributes::GhostArrayName())))
    ghosts = g->GetPointer(0);
  VisitCellArrays(grid->GetCells(), [&](const auto* off, const auto* conn) {
    int32_t ids[27];
    for (int64_t c = first; c < last; ++c) {
      if (ghosts && (ghosts[c] & vtkDataSetAttributes::DUPLICATECELL)) continue;
      const int expected = ShapeOf(types[c]).nodes;
      if (expected == 0) {
        ++mesh_.skippedCellTypes[CellTypeName(types[c])];
        continue;
      }
      const int64_t b = off[c], count = off[c + 1] - b;
      if (count != expected)
        throw DataError(where_ + "cell " + std::to_string(c) + ": " + CellTypeName(types[c]) + " with " +
                        std::to_string(count) + " points, expected " + std::to_string(expected));
      for (int k = 0; k < expected; ++k) {
        const int64_t id = conn[b + k];
        if (id < 0 || id >= nPts)
          throw DataError(where_ + "cell " + std::to_string(c) + ": point id " + std::to_string(id) +
                          " out of range [0, " + std::to_string(nPts) + ")");
        ids[k] = static_cast<int32_t>(base_ + id);
      }
      if (cellField_) {
        const double v = pick_(&raw_[c * nComp_], nComp_);
        if (!std::isfinite(v))
          throw DataError(where_ + "cell " + std::to_string(c) + ": non-finite value " + FormatValue(v) +
                          " in cell array '" + field_.name + "'");
      }
      currentId_ = globalIds_ ? uint64_t(globalIds_->GetComponent(c, 0)) : idBase_ + uint64_t(c);
      children_ = 0;
      Convert(types[c], ids, c);
    }
  });
}

// NaN/Inf in coordinates or point values is an error only where a kept cell uses the point.
void MeshBuilder::CheckUsedPoints(int64_t nPts) {
  for (int64_t p = 0; p < nPts; ++p) {
    const int64_t g = base_ + p;
    if (!used_[g]) continue;
    const double* x = &xyz_[3 * g];
    if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]))
      throw DataError(where_ + "point " + std::to_string(p) + ": non-finite coordinate (" + FormatValue(x[0]) + ", " +
                      FormatValue(x[1]) + ", " + FormatValue(x[2]) + ")");
    if (!cellField_ && !std::isfinite(value_[g]))
      throw DataError(where_ + "point " + std::to_string(p) + ": non-finite value " + FormatValue(value_[g]) +
                      " in point array '" + field_.name + "'");
  }
}

void MeshBuilder::Convert(int type, const int32_t* v, int64_t cell) {
  switch (type) {
    case VTK_TETRA: return Emit(kTetra, {v[0], v[1], v[2], v[3]}, cell);
    case VTK_HEXAHEDRON: return Emit(kHexahedron, {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]}, cell);
    case VTK_VOXEL: {
      const int* o = kVoxelOrder;
      return Emit(kHexahedron, {v[o[0]], v[o[1]], v[o[2]], v[o[3]], v[o[4]], v[o[5]], v[o[6]], v[o[7]]}, cell);
    }
    case VTK_WEDGE: return Emit(kWedge, {v[0], v[1], v[2], v[3], v[4], v[5]}, cell);
    case VTK_PYRAMID: return Emit(kHexahedron, {v[0], v[1], v[2], v[3], v[4], v[4], v[4], v[4]}, cell);
    case VTK_QUADRATIC_TETRA:
      for (const auto& t : kQuadTetChildren) Emit(kTetra, {v[t[0]], v[t[1]], v[t[2]], v[t[3]]}, cell);
      return;
    case VTK_QUADRATIC_HEXAHEDRON: {
      const HexLattice& lat = QuadraticHexLattice();
      int32_t lattice[27];
      for (int l = 0, added = 0; l < 27; ++l)
        lattice[l] = lat.node[l] >= 0 ? v[lat.node[l]] : (++added, NewPoint(lat.weights[added - 1], added - 1, v));
      return EmitLatticeHexes(lattice, cell);
    }
    case VTK_TRIQUADRATIC_HEXAHEDRON: {
      const HexLattice& lat = TriQuadraticHexLattice();
      int32_t lattice[27];
      for (int l = 0; l < 27; ++l) lattice[l] = v[lat.node[l]];
      return EmitLatticeHexes(lattice, cell);
    }
  }
}

// The 8 child hexes of a 3x3x3 node lattice, in VTK hex order, children consecutive.
void MeshBuilder::EmitLatticeHexes(const int32_t* lattice, int64_t cell) {
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) {
        int32_t h[8];
        for (int n = 0; n < 8; ++n)
          h[n] = lattice[(i + kHexCorner[n][0]) + 3 * (j + kHexCorner[n][1]) + 9 * (k + kHexCorner[n][2])];
        Emit(kHexahedron, {h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7]}, cell);
      }
}

// A point inside a 20-node hexahedron: coordinates and point field from the shape functions.
int32_t MeshBuilder::NewPoint(const std::array<double, 20>& w, int weightSet, const int32_t* ids) {
  double x[3] = {0, 0, 0};
  std::vector<double> tuple(nComp_, 0.0);
  for (int n = 0; n < 20; ++n) {
    for (int d = 0; d < 3; ++d) x[d] += w[n] * xyz_[3 * static_cast<int64_t>(ids[n]) + d];
    if (!cellField_)
      for (int c = 0; c < nComp_; ++c) tuple[c] += w[n] * raw_[(ids[n] - base_) * nComp_ + c];
  }
  const int64_t id = static_cast<int64_t>(xyz_.size() / 3);
  if (id > std::numeric_limits<int32_t>::max()) throw DataError(where_ + "too many points for 32-bit connectivity");
  xyz_.insert(xyz_.end(), x, x + 3);
  used_.push_back(0);
  if (map_) {
    std::array<int32_t, 20> nodes;
    for (int n = 0; n < 20; ++n) nodes[n] = int32_t(ids[n] - base_);
    map_->derivedNodes.push_back(nodes);
    map_->derivedWeightSet.push_back(uint8_t(weightSet));
  }
  if (!cellField_) value_.push_back(pick_(tuple.data(), nComp_));
  return static_cast<int32_t>(id);
}

void MeshBuilder::Emit(CellKind kind, std::initializer_list<int32_t> nodes, int64_t cell) {
  for (int32_t id : nodes) used_[id] = 1;
  mesh_.connectivity.insert(mesh_.connectivity.end(), nodes);
  mesh_.offsets.push_back(static_cast<int64_t>(mesh_.connectivity.size()));
  mesh_.globalCellIds.push_back(currentId_ | (children_ << 56));
  ++children_;
  mesh_.kinds.push_back(kind);
  if (cellField_) value_.push_back(pick_(&raw_[cell * nComp_], nComp_));
  if (map_ && cellField_) map_->source.push_back(cell);
}

// Drops points no kept cell uses (a rank keeping part of a file holds only its own points).
void MeshBuilder::CompactPoints() {
  const int64_t n = static_cast<int64_t>(used_.size());
  std::vector<int32_t> remap(n, -1);
  int32_t next = 0;
  const int64_t inputPoints = n - (map_ ? int64_t(map_->derivedNodes.size()) : 0);
  for (int64_t p = 0; p < n; ++p)
    if (used_[p]) {
      if (map_ && !cellField_) map_->source.push_back(p < inputPoints ? p : -1 - (p - inputPoints));
      remap[p] = next;
      for (int d = 0; d < 3; ++d) xyz_[3 * size_t(next) + d] = xyz_[3 * p + d];
      if (!cellField_) value_[next] = value_[p];
      ++next;
    }
  if (next == n) return;
  xyz_.resize(3 * size_t(next));
  if (!cellField_) value_.resize(next);
  used_.assign(next, 1);
  for (int32_t& id : mesh_.connectivity) id = remap[id];
}

std::string SkippedSummary(const std::map<std::string, int64_t>& skipped, int64_t* total) {
  std::vector<std::pair<std::string, int64_t>> byCount(skipped.begin(), skipped.end());
  std::stable_sort(byCount.begin(), byCount.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::string s;
  *total = 0;
  for (const auto& [name, count] : byCount) {
    s += (s.empty() ? "" : ", ") + name + " " + std::to_string(count);
    *total += count;
  }
  return s;
}

MeshPartition MeshBuilder::Finish(bool allowEmpty) {
  int64_t skipped = 0;
  const std::string skippedText = SkippedSummary(mesh_.skippedCellTypes, &skipped);
  if (mesh_.kinds.empty() && !allowEmpty)
    throw DataError(path_ + ": no cells of a supported type" + (skipped ? " (skipped " + skippedText + ")" : ""));
  if (skipped && !allowEmpty)
    std::cerr << "warning: " << path_ << ": skipped " << skipped << " cells of unsupported types (" << skippedText << ")\n";
  CompactPoints();
  const int64_t nPts = static_cast<int64_t>(used_.size());
  std::array<double, 6> b{std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                          std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                          std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
  for (int64_t p = 0; p < nPts; ++p) {
    if (!used_[p]) continue;
    for (int d = 0; d < 3; ++d) {
      b[2 * d] = std::min(b[2 * d], xyz_[3 * p + d]);
      b[2 * d + 1] = std::max(b[2 * d + 1], xyz_[3 * p + d]);
    }
  }
  mesh_.bounds = b;
  std::array<double, 3> centre{0, 0, 0};
  if (!mesh_.kinds.empty())
    for (int d = 0; d < 3; ++d) centre[d] = 0.5 * (b[2 * d] + b[2 * d + 1]);
  mesh_.worldPoints = std::move(xyz_);
  SetOrigin(mesh_, centre);
  double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
  mesh_.scalars.resize(value_.size());
  for (size_t i = 0; i < value_.size(); ++i) {
    const bool counts = cellField_ || used_[i];
    if (counts) {
      lo = std::min(lo, value_[i]);
      hi = std::max(hi, value_[i]);
    }
    mesh_.scalars[i] = std::isfinite(value_[i]) ? static_cast<float>(value_[i]) : 0.0f;
  }
  mesh_.scalarRange = {lo, hi};
  mesh_.cellScalars = cellField_;
  return std::move(mesh_);
}

// ---------------------------------------------------------------------------------------------
// Description for `pbvr info`.

// Running ranges of one array over all blocks.
struct ArrayStats {
  std::string assoc, name, type;
  int comps = 0;
  int64_t tuples = 0, nonFinite = 0;
  std::vector<double> lo, hi;  // per component, then magnitude (if comps > 1)
  bool numeric = true;

  void Add(vtkAbstractArray* a) {
    tuples += a->GetNumberOfTuples();
    auto* d = vtkDataArray::SafeDownCast(a);
    if (!d) {
      numeric = false;
      return;
    }
    const int slots = comps > 1 ? comps + 1 : comps;
    if (lo.empty()) {
      lo.assign(slots, std::numeric_limits<double>::max());
      hi.assign(slots, std::numeric_limits<double>::lowest());
    }
    const std::vector<double> v = ToDoubles(d);
    for (int64_t t = 0; t < d->GetNumberOfTuples(); ++t) {
      double m = 0;
      bool finite = true;
      for (int c = 0; c < comps; ++c) {
        const double x = v[t * comps + c];
        m += x * x;
        if (!std::isfinite(x)) {
          finite = false;
          continue;
        }
        lo[c] = std::min(lo[c], x);
        hi[c] = std::max(hi[c], x);
      }
      nonFinite += !finite;
      if (comps > 1 && finite) {
        lo[comps] = std::min(lo[comps], std::sqrt(m));
        hi[comps] = std::max(hi[comps], std::sqrt(m));
      }
    }
  }

  void PrintRange(std::ostream& os, int slot) const {
    if (lo[slot] > hi[slot]) os << "[]";
    else os << "[" << lo[slot] << ", " << hi[slot] << "]";
  }

  std::string Line() const {
    std::ostringstream s;
    s << "  " << assoc << " '" << name << "' " << type << ", " << comps << (comps == 1 ? " component, " : " components, ")
      << tuples << " tuples";
    if (!numeric || lo.empty()) return s.str();
    s << ":";
    for (int c = 0; c < comps; ++c) PrintRange(s << " ", c);
    if (comps > 1) PrintRange(s << "; magnitude ", comps);
    if (nonFinite) s << " (" << nonFinite << " tuples non-finite)";
    return s.str();
  }
};

void AddArrays(const char* assoc, vtkFieldData* fd, std::vector<ArrayStats>& stats) {
  if (!fd) return;
  for (int i = 0; i < fd->GetNumberOfArrays(); ++i) {
    vtkAbstractArray* a = fd->GetAbstractArray(i);
    const std::string name = a->GetName() ? a->GetName() : "";
    auto it = std::find_if(stats.begin(), stats.end(), [&](const ArrayStats& s) { return s.assoc == assoc && s.name == name; });
    if (it == stats.end()) {
      ArrayStats added;
      added.assoc = assoc;
      added.name = name;
      added.type = a->GetDataTypeAsString();
      added.comps = a->GetNumberOfComponents();
      stats.push_back(added);
      it = stats.end() - 1;
    }
    if (it->comps == a->GetNumberOfComponents()) it->Add(a);
  }
}

// Cells in file order ([0, total) over all pieces or blocks); rank r of n keeps [total*r/n, total*(r+1)/n).
struct CellRange {
  int64_t first = 0, last = 0;
  static CellRange Of(int64_t total, int rank, int ranks) {
    return {total * rank / ranks, total * (rank + 1) / ranks};
  }
};

// A .vtu's cell count from its <Piece NumberOfCells="..."> headers, without reading its data.
int64_t PieceCellCount(const std::string& piece) {
  CheckXmlTail(piece);
  std::string head = ReadRange(piece, 0, size_t(std::min<uintmax_t>(FileSize(piece), 1 << 20)));
  head = head.substr(0, head.find("<AppendedData"));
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

// .pvtu: reads only the pieces that overlap this rank's cell range.
void AppendPvtuRange(const std::string& path, int rank, int ranks, const ArrayChoice& choice, QuietVtk& quiet,
                     MeshBuilder& builder) {
  CheckXmlTail(path);
  const std::vector<std::string> pieces = PvtuPieces(path);
  if (pieces.empty()) throw DataError(path + ": no <Piece Source=...> entries");
  std::vector<int64_t> start{0};
  for (const std::string& piece : pieces) start.push_back(start.back() + PieceCellCount(piece));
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

void SetOrigin(MeshPartition& mesh, const std::array<double, 3>& origin) {
  mesh.origin = origin;
  mesh.points.resize(mesh.worldPoints.size());
  for (size_t i = 0; i < mesh.worldPoints.size(); ++i) {
    const double x = mesh.worldPoints[i] - origin[i % 3];
    mesh.points[i] = std::isfinite(x) ? static_cast<float>(x) : 0.0f;
  }
}

bool IsPartitionedFile(const std::string& path) { return FormatOf(path) == Format::kPvtu; }

MeshPartition ReadMesh(const std::string& path, const FieldRequest& field, int rank, int ranks, bool whole) {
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

std::string DescribeMesh(const std::string& path) {
  QuietVtk quiet;
  const Loaded m = Load(path, ArrayChoice{}, quiet);
  int64_t points = 0, cells = 0;
  std::map<std::string, int64_t> byType;
  std::array<double, 6> b{std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                          std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                          std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
  std::vector<ArrayStats> stats;
  for (size_t i = 0; i < m.grids.size(); ++i) {
    vtkUnstructuredGrid* g = m.grids[i];
    const std::string where = path + ": " + BlockLabel(m, i);
    CheckCellArrays(where, g);
    CheckArraySizes(where, g);
    CheckAllPointIds(where, g);
    points += g->GetNumberOfPoints();
    cells += g->GetNumberOfCells();
    if (g->GetNumberOfCells() > 0) {
      const uint8_t* types = g->GetCellTypesArray()->GetPointer(0);
      for (int64_t c = 0; c < g->GetNumberOfCells(); ++c) ++byType[CellTypeName(types[c])];
    }
    if (g->GetNumberOfPoints() > 0) {
      const std::vector<double> xyz = ToDoubles(g->GetPoints()->GetData());
      for (size_t k = 0; k < xyz.size(); ++k) {
        if (!std::isfinite(xyz[k])) continue;
        b[2 * (k % 3)] = std::min(b[2 * (k % 3)], xyz[k]);
        b[2 * (k % 3) + 1] = std::max(b[2 * (k % 3) + 1], xyz[k]);
      }
    }
    AddArrays("point", g->GetPointData(), stats);
    AddArrays("cell", g->GetCellData(), stats);
  }
  AddArrays("field", m.data->GetFieldData(), stats);

  std::ostringstream s;
  s << "file: " << path << "\n";
  if (m.grids.size() > 1) s << "blocks: " << m.grids.size() << "\n";
  s << "points: " << points << "\ncells: " << cells;
  for (auto it = byType.begin(); it != byType.end(); ++it)
    s << (it == byType.begin() ? " (" : ", ") << it->first << " " << it->second;
  s << (byType.empty() ? "" : ")") << "\n";
  if (b[0] <= b[1])
    s << "bounds: x [" << b[0] << ", " << b[1] << "], y [" << b[2] << ", " << b[3] << "], z [" << b[4] << ", " << b[5] << "]\n";
  s << "arrays:" << (stats.empty() ? " none" : "") << "\n";
  for (const ArrayStats& a : stats) s << a.Line() << "\n";
  return s.str();
}

MeshPartition ConvertGrid(vtkUnstructuredGrid* grid, const std::string& name, const FieldRequest& field,
                          uint64_t idBase, bool allowEmpty, FieldMap* map) {
  MeshBuilder builder(name, field);
  if (map) {
    *map = FieldMap{};
    builder.RecordFieldMap(map);
  }
  builder.Reserve({grid});
  builder.Append(grid, "", 0, grid->GetNumberOfCells(), idBase);
  MeshPartition mesh = builder.Finish(allowEmpty);
  if (map) {
    map->cellField = mesh.cellScalars;
    map->inputTuples = mesh.cellScalars ? grid->GetNumberOfCells() : grid->GetNumberOfPoints();
  }
  return mesh;
}

namespace {

// MapField for one value type: the builder's arithmetic (doubles, the same order of sums), so the
// scalars are bit for bit those a new conversion would give.
template <typename T>
void MapTuples(const FieldMap& map, const T* tuples, int nComp, const ComponentPick& pick, MeshPartition& mesh,
               const std::string& where, const std::string& fieldName) {
  std::vector<double> tuple(static_cast<size_t>(nComp), 0.0);
  double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
  mesh.scalars.resize(map.source.size());
  for (size_t i = 0; i < map.source.size(); ++i) {
    const int64_t s = map.source[i];
    if (s >= 0) {
      for (int c = 0; c < nComp; ++c) tuple[c] = double(tuples[s * nComp + c]);
    } else {
      const size_t k = size_t(-1 - s);
      const std::array<double, 20>& w = QuadraticHexLattice().weights[map.derivedWeightSet[k]];
      std::fill(tuple.begin(), tuple.end(), 0.0);
      for (int n = 0; n < 20; ++n)
        for (int c = 0; c < nComp; ++c) tuple[c] += w[n] * double(tuples[int64_t(map.derivedNodes[k][n]) * nComp + c]);
    }
    const double v = pick(tuple.data(), nComp);
    if (!std::isfinite(v))
      throw DataError(where + (s < 0 ? std::string("a point of a quadratic hexahedron")
                                     : (map.cellField ? "cell " : "point ") + std::to_string(s)) +
                      ": non-finite value " + FormatValue(v) + " in " + (map.cellField ? "cell" : "point") +
                      " array '" + fieldName + "'");
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    mesh.scalars[i] = static_cast<float>(v);
  }
  mesh.scalarRange = {lo, hi};
}

}  // namespace

void MapField(const FieldMap& map, const void* tuples, bool doubles, int nComp, const FieldRequest& field,
              MeshPartition& mesh, const std::string& where) {
  const ComponentPick pick = ParseComponent(field, nComp);
  if (doubles) MapTuples(map, static_cast<const double*>(tuples), nComp, pick, mesh, where, field.name);
  else MapTuples(map, static_cast<const float*>(tuples), nComp, pick, mesh, where, field.name);
}

}  // namespace pbvr
