// `pbvr info`: a mesh file's summary (blocks, points, cells by type, bounds, and every array with
// its association, components and ranges), after the checks ReadMesh would run.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <vtkAbstractArray.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkDataObject.h>
#include <vtkFieldData.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/FormatReaders.h"
#include "node/mesh/GridArrays.h"
#include "node/mesh/MeshReader.h"
#include "node/mesh/VtkQuiet.h"

namespace pbvr {
using namespace mesh_detail;

namespace {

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

}  // namespace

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

}  // namespace pbvr
