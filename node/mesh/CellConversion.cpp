// Converts VTK grids into a MeshPartition: the supported cells (linear tet/hex/voxel/wedge/pyramid,
// quadratic tet/hex, the quadratic ones subdivided into linear children) with the requested field
// component per point or per cell; and maps new field values through a conversion's FieldMap.
#include "node/mesh/CellConversion.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <type_traits>
#include <utility>

#include <vtkCell.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkQuadraticHexahedron.h>
#include <vtkTriQuadraticHexahedron.h>
#include <vtkType.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/DuplicateCells.h"
#include "node/mesh/FormatReaders.h"
#include "node/mesh/GridArrays.h"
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

// The pick that `field.component` names for an array of nComp components.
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

// The skipped cell types and counts, most first ("vtkQuad 3, vtkLine 1"); *total gets their sum.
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

// The VTK cell types the conversion keeps (the others are counted and skipped).
const std::array<bool, 256>& ConvertedTypes() {
  static const std::array<bool, 256> kept = [] {
    std::array<bool, 256> k{};
    for (int t = 0; t < 256; ++t) k[t] = ShapeOf(t).nodes > 0;
    return k;
  }();
  return kept;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Mesh assembly.

namespace mesh_detail {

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
  idsFromArray_ = idsFromArray_ || globalIds_ != nullptr;
  sources_.push_back({int64_t(mesh_.kinds.size()), where_, where});
  AppendCells(grid, first, last);
  CheckUsedPoints(nPts);
  CheckDuplicateCells(grid, where_, ConvertedTypes());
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
        if (!std::isfinite(v) && !(field_.nanAllowed && std::isnan(v)))
          throw DataError(where_ + "cell " + std::to_string(c) + ": non-finite value " + FormatValue(v) +
                          " in cell array '" + field_.name + "'");
      }
      currentId_ = GlobalIdOf(c);
      children_ = 0;
      Convert(types[c], ids, c);
    }
  });
}

namespace {

// Ids key the random numbers (node/device/kernels/Random.h) as 64 bits, of which the top byte
// numbers the children of a subdivided quadratic cell: a file's id must be below 2^56, and one
// stored as floating point must be an integer below 2^53, above which doubles skip integers.
constexpr uint64_t kIdLimit = uint64_t(1) << 56;
constexpr double kFloatIdLimit = 9007199254740992.0;  // 2^53

template <typename T>
bool ExactId(T v, uint64_t* id) {
  if constexpr (std::is_floating_point_v<T>) {
    if (!(v >= 0 && v < T(kFloatIdLimit) && v == std::floor(v))) return false;
    *id = uint64_t(v);
  } else {
    if constexpr (std::is_signed_v<T>) {
      if (v < 0) return false;
    }
    *id = uint64_t(v);
    if (*id >= kIdLimit) return false;
  }
  return true;
}

template <typename T>
std::string IdText(T v) {
  if constexpr (std::is_floating_point_v<T>) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  } else {
    return std::to_string(v);
  }
}

}  // namespace

// The cell's global id: its GlobalCellIds value, read exactly by the array's own type, else idBase + index.
uint64_t MeshBuilder::GlobalIdOf(int64_t c) const {
  if (!globalIds_) return idBase_ + uint64_t(c);
  uint64_t id = 0;
  bool ok = false;
  std::string shown;
  switch (globalIds_->GetDataType()) {
    vtkTemplateMacro({
      const VTK_TT v = static_cast<const VTK_TT*>(globalIds_->GetVoidPointer(0))[c];
      ok = ExactId(v, &id);
      if (!ok) shown = IdText(v);
    });
    default: throw DataError(where_ + "cell array '" + kGlobalIdsName + "' is not numeric");
  }
  if (!ok)
    throw DataError(where_ + "cell " + std::to_string(c) + ": " + kGlobalIdsName + " value " + shown +
                    " is not an id pbvr can key exactly (an integer in [0, 2^56), in a floating-point array [0, 2^53))");
  return id;
}

// Global ids key the random numbers: two cells with one id would draw the same particles.
void MeshBuilder::CheckUniqueIds() const {
  const std::vector<uint64_t>& ids = mesh_.globalCellIds;
  // Dense ids (pbvr partition writes a permutation of the cell indices): one bit per id, no sort.
  const uint64_t maxId = ids.empty() ? 0 : *std::max_element(ids.begin(), ids.end());
  if (maxId < 64 * uint64_t(ids.size()) + 64) {
    std::vector<uint64_t> seen(size_t(maxId / 64 + 1), 0);
    bool repeat = false;
    for (uint64_t id : ids) {
      uint64_t& word = seen[size_t(id / 64)];
      const uint64_t bit = uint64_t(1) << (id % 64);
      repeat = repeat || (word & bit) != 0;
      word |= bit;
    }
    if (!repeat) return;  // else the sort below names the cells
  }
  std::vector<int64_t> order(ids.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int64_t(i);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return ids[a] < ids[b] || (ids[a] == ids[b] && a < b); });
  auto sourceOf = [&](int64_t cell) -> const Source& {
    auto it = std::upper_bound(sources_.begin(), sources_.end(), cell,
                               [](int64_t c, const Source& s) { return c < s.firstCell; });
    return *(it - 1);
  };
  for (size_t k = 1; k < order.size(); ++k) {
    const int64_t a = order[k - 1], b = order[k];
    if (ids[a] != ids[b]) continue;
    const Source& sa = sourceOf(a);
    const Source& sb = sourceOf(b);
    throw DataError(sb.where + "cell " + std::to_string(inputCell_[b]) + ": " + kGlobalIdsName + " value " +
                    std::to_string(ids[b] & (kIdLimit - 1)) + " repeats the id of " +
                    (sa.label.empty() ? std::string() : sa.label) + "cell " + std::to_string(inputCell_[a]) +
                    " (global cell ids must be unique)");
  }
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
    if (!cellField_ && !std::isfinite(value_[g]) && !(field_.nanAllowed && std::isnan(value_[g])))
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
  inputCell_.push_back(cell);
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

MeshPartition MeshBuilder::Finish(bool allowEmpty) {
  int64_t skipped = 0;
  const std::string skippedText = SkippedSummary(mesh_.skippedCellTypes, &skipped);
  if (mesh_.kinds.empty() && !allowEmpty)
    throw DataError(path_ + ": no cells of a supported type" + (skipped ? " (skipped " + skippedText + ")" : ""));
  if (skipped && !allowEmpty)
    std::cerr << "warning: " << path_ << ": skipped " << skipped << " cells of unsupported types (" << skippedText << ")\n";
  if (idsFromArray_) CheckUniqueIds();
  std::vector<int64_t>().swap(inputCell_);
  mesh_.idsGiven = idsFromArray_;
  for (const Source& s : sources_) mesh_.idSources.emplace_back(s.firstCell, s.where);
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
    for (int d = 0; d < 3; ++d) centre[d] = 0.5 * b[2 * d] + 0.5 * b[2 * d + 1];  // no overflow near DBL_MAX
  mesh_.worldPoints = std::move(xyz_);
  SetOrigin(mesh_, centre);  // world units: the session picks the unit all ranks share (LocalUnits.h)
  double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
  for (size_t i = 0; i < value_.size(); ++i) {
    const bool counts = cellField_ || used_[i];
    if (counts) {
      lo = std::min(lo, value_[i]);
      hi = std::max(hi, value_[i]);
    }
  }
  mesh_.scalarRange = {lo, hi};
  mesh_.cellScalars = cellField_;
  // The field's own units (frame lo 0, width 1) until the session normalises it (LocalUnits.h).
  mesh_.scalars.resize(value_.size());
  for (size_t i = 0; i < value_.size(); ++i)
    mesh_.scalars[i] = std::isfinite(value_[i])                        ? static_cast<float>(value_[i])
                       : field_.nanAllowed && std::isnan(value_[i]) ? std::numeric_limits<float>::quiet_NaN()
                                                                    : 0.0f;
  mesh_.fieldValues = std::move(value_);
  return std::move(mesh_);
}

}  // namespace mesh_detail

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
               const std::string& where, const std::string& fieldName, bool nanAllowed) {
  std::vector<double> tuple(static_cast<size_t>(nComp), 0.0);
  double lo = std::numeric_limits<double>::max(), hi = std::numeric_limits<double>::lowest();
  mesh.fieldValues.resize(map.source.size());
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
    if (std::isnan(v) && nanAllowed) {  // kept; not in the range
      mesh.fieldValues[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (!std::isfinite(v))
      throw DataError(where + (s < 0 ? std::string("a point of a quadratic hexahedron")
                                     : (map.cellField ? "cell " : "point ") + std::to_string(s)) +
                      ": non-finite value " + FormatValue(v) + " in " + (map.cellField ? "cell" : "point") +
                      " array '" + fieldName + "'");
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    mesh.fieldValues[i] = v;
  }
  mesh.scalarRange = {lo, hi};
  mesh.scalars.assign(mesh.fieldValues.begin(), mesh.fieldValues.end());  // the field's own units
}

}  // namespace

void MapField(const FieldMap& map, const void* tuples, bool doubles, int nComp, const FieldRequest& field,
              MeshPartition& mesh, const std::string& where) {
  const ComponentPick pick = ParseComponent(field, nComp);
  if (doubles) MapTuples(map, static_cast<const double*>(tuples), nComp, pick, mesh, where, field.name, field.nanAllowed);
  else MapTuples(map, static_cast<const float*>(tuples), nComp, pick, mesh, where, field.name, field.nanAllowed);
}

}  // namespace pbvr
