#include "node/mesh/StepReader.h"

#include <algorithm>
#include <utility>
#include <vector>

#include <vtkCellData.h>
#include <vtkCommand.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkExodusIIReader.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "node/mesh/CellConversion.h"
#include "node/mesh/FieldOnlyXmlReader.h"
#include "node/mesh/FormatReaders.h"
#include "node/mesh/GeometryFingerprint.h"
#include "node/mesh/MeshReader.h"
#include "node/mesh/PieceConsistency.h"
#include "node/mesh/TruncationChecks.h"
#include "node/mesh/VtkQuiet.h"
#include "pbvr/Error.hpp"

namespace pbvr {

using namespace mesh_detail;

struct StepReader::Kept {
  std::string key;  // the field and rank layout the grids were read for
  // The .vtu files read last, by their place in the step ("file", "piece I"): their fingerprint
  // and geometry (points and cells, no arrays).
  std::map<std::string, std::pair<GeometryFingerprint, vtkSmartPointer<vtkUnstructuredGrid>>> grids;
  // The Exodus file read last, with its reader (whose cache holds the geometry).
  std::string exodusPath;
  vtkSmartPointer<vtkExodusIIReader> exodus;
  // Where the partition came from one grid: its place, and how its field maps onto the partition.
  std::string mapSource;
  FieldMap map;
  bool hasMap = false;
};

namespace {

vtkSmartPointer<vtkUnstructuredGrid> GeometryOf(vtkUnstructuredGrid* g) {
  auto geometry = vtkSmartPointer<vtkUnstructuredGrid>::New();
  geometry->SetPoints(g->GetPoints());
  geometry->SetCells(g->GetCellTypesArray(), g->GetCells());
  return geometry;
}

// The kept geometry with the arrays just read.
vtkSmartPointer<vtkUnstructuredGrid> WithArrays(vtkUnstructuredGrid* geometry, vtkUnstructuredGrid* arrays) {
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  g->SetPoints(geometry->GetPoints());
  g->SetCells(geometry->GetCellTypesArray(), geometry->GetCells());
  g->GetPointData()->ShallowCopy(arrays->GetPointData());
  g->GetCellData()->ShallowCopy(arrays->GetCellData());
  return g;
}

// The field of `grid` mapped through `map` (MapField), when the grid's array has the layout the map
// was made for (float or double, the same tuple count and association); false otherwise.
bool MapKeptField(const FieldMap& map, vtkUnstructuredGrid* grid, const FieldRequest& field, const std::string& where,
                  MeshPartition& out) {
  vtkDataArray* a = grid->GetPointData()->GetArray(field.name.c_str());
  bool cell = false;
  if (!a) a = grid->GetCellData()->GetArray(field.name.c_str()), cell = true;
  if (!a || cell != map.cellField || a->GetNumberOfTuples() != map.inputTuples) return false;
  const bool doubles = vtkDoubleArray::SafeDownCast(a) != nullptr;
  if (!doubles && !vtkFloatArray::SafeDownCast(a)) return false;
  MapField(map, a->GetVoidPointer(0), doubles, a->GetNumberOfComponents(), field, out, where);
  out.cellScalars = map.cellField;
  return true;
}

// What ConvertGrid adds to a recorded map once the partition is finished.
void FinishMap(FieldMap& map, const MeshPartition& mesh, vtkUnstructuredGrid* grid) {
  map.cellField = mesh.cellScalars;
  map.inputTuples = mesh.cellScalars ? grid->GetNumberOfCells() : grid->GetNumberOfPoints();
}

std::string KeyOf(const FieldRequest& field, int rank, int ranks, bool whole) {
  return field.name + "\n" + field.component + "\n" + std::to_string(rank) + "/" + std::to_string(ranks) +
         (whole ? " whole" : "");
}

}  // namespace

StepReader::StepReader() = default;
StepReader::~StepReader() = default;
StepReader::StepReader(StepReader&&) noexcept = default;
StepReader& StepReader::operator=(StepReader&&) noexcept = default;

void StepReader::Forget() { kept_.reset(); }

bool IsSingleFileStep(const SeriesStep& step) {
  return step.exodusStep >= 0 || (step.files.size() == 1 && !IsPartitionedFile(step.files[0]));
}

std::vector<std::string> StepPieces(const SeriesStep& step) {
  std::vector<std::string> pieces;
  for (const std::string& file : step.files) {
    if (!IsPartitionedFile(file)) {
      if (FormatOf(file) != Format::kVtu)
        throw DataError(file + ": a time step of several parts takes .vtu or .pvtu parts only");
      pieces.push_back(file);
      continue;
    }
    CheckReadable(file);
    CheckXmlTail(file);
    const std::vector<std::string> p = PvtuPieces(file);
    if (p.empty()) throw DataError(file + ": no <Piece Source=...> entries");
    CheckPvtuPieces(file, p);  // listed once, arrays declared alike: as every other .pvtu read
    pieces.insert(pieces.end(), p.begin(), p.end());
  }
  return pieces;
}

MeshPartition StepReader::Read(const SeriesStep& step, const std::string& label, const FieldRequest& field, int rank,
                               int ranks, bool whole, bool& geometryKept) {
  geometryKept = false;
  const std::string key = KeyOf(field, rank, ranks, whole);
  std::unique_ptr<Kept> previous = std::move(kept_);
  if (previous && previous->key != key) previous.reset();
  auto next = std::make_unique<Kept>();
  next->key = key;
  QuietVtk quiet;
  const ArrayChoice choice{false, field.name};
  bool allKept = previous != nullptr;
  // One .vtu: its arrays only where the kept geometry matches, else all of it.
  auto readVtu = [&](const std::string& file, const std::string& slot) -> Loaded {
    const GeometryFingerprint fp = FingerprintVtu(file);
    if (previous) {
      auto it = previous->grids.find(slot);
      if (it != previous->grids.end() && it->second.first == fp) {
        Loaded arrays = ReadXml<FieldOnlyXmlReader>(file, choice, quiet);
        auto grid = WithArrays(it->second.second, arrays.grids[0]);
        next->grids[slot] = it->second;
        return Loaded{grid, {grid.Get()}};
      }
    }
    allKept = false;
    Loaded m = ReadXml<vtkXMLUnstructuredGridReader>(file, choice, quiet);
    if (fp.valid && m.grids.size() == 1) next->grids[slot] = {fp, GeometryOf(m.grids[0])};
    return m;
  };

  MeshBuilder builder(label, field);
  // The one grid a partition comes from, at `slot`: its field alone through the last Read's map
  // where everything was kept (true: `fieldOnly` is the partition, and the map is kept again);
  // else the builder records a new map for the next Read.
  auto keptField = [&](const std::string& slot, vtkUnstructuredGrid* grid, const std::string& where,
                       MeshPartition& fieldOnly) {
    next->mapSource = slot;
    next->hasMap = true;
    if (allKept && previous->hasMap && previous->mapSource == slot &&
        MapKeptField(previous->map, grid, field, where, fieldOnly)) {
      next->map = std::move(previous->map);
      kept_ = std::move(next);
      geometryKept = true;
      return true;
    }
    builder.RecordFieldMap(&next->map);
    return false;
  };
  if (IsSingleFileStep(step)) {
    const std::string& file = step.files[0];
    CheckReadable(file);
    Loaded m;
    if (step.exodusStep >= 0) {
      MuteStderr mute;
      vtkSmartPointer<vtkExodusIIReader> reader;
      if (previous && previous->exodusPath == file) {
        reader = previous->exodus;
      } else {
        allKept = false;
        reader = OpenExodus(file, choice, quiet);
      }
      reader->RemoveObservers(vtkCommand::ErrorEvent);  // a kept reader's were for an earlier read
      quiet.Watch(reader);
      reader->SetTimeStep(step.exodusStep);
      reader->Update();
      quiet.Check(file);
      reader->RemoveObservers(vtkCommand::ErrorEvent);  // they point at `quiet`'s trap
      m = LeavesOf(file, reader->GetOutputDataObject(0));
      next->exodusPath = file;
      next->exodus = reader;
    } else if (FormatOf(file) == Format::kVtu) {
      m = readVtu(file, "file");
    } else {
      allKept = false;
      m = Load(file, choice, quiet);
    }
    const int r = whole ? 0 : rank, n = whole ? 1 : ranks;
    std::vector<int64_t> start{0};
    for (vtkUnstructuredGrid* g : m.grids) start.push_back(start.back() + g->GetNumberOfCells());
    const int64_t first = start.back() * r / n, last = start.back() * (r + 1) / n;
    if (m.grids.size() == 1) {
      MeshPartition fieldOnly;
      if (keptField(step.exodusStep >= 0 ? file : "file", m.grids[0], label + ": ", fieldOnly)) return fieldOnly;
    }
    builder.Reserve(m.grids);
    for (size_t i = 0; i < m.grids.size(); ++i) {
      const int64_t a = std::max(first, start[i]), b = std::min(last, start[i + 1]);
      builder.Append(m.grids[i], BlockLabel(m, i), std::max<int64_t>(a - start[i], 0),
                     std::max<int64_t>(b - start[i], 0), uint64_t(start[i]));
    }
    MeshPartition mesh = builder.Finish(ranks > 1);
    if (next->hasMap) FinishMap(next->map, mesh, m.grids[0]);
    kept_ = std::move(next);
    geometryKept = allKept;
    return mesh;
  }
  const std::vector<std::string> pieces = StepPieces(step);
  std::vector<int64_t> start{0};
  for (const std::string& piece : pieces) start.push_back(start.back() + PieceCellCount(piece));
  const int64_t first = start.back() * rank / ranks, last = start.back() * (rank + 1) / ranks;
  std::vector<size_t> mine;
  for (size_t i = 0; i < pieces.size(); ++i)
    if (std::max(first, start[i]) < std::min(last, start[i + 1])) mine.push_back(i);
  vtkUnstructuredGrid* only = nullptr;
  Loaded onlyLoaded;
  for (size_t i : mine) {
    const int64_t a = std::max(first, start[i]), b = std::min(last, start[i + 1]);
    const std::string slot = "piece " + std::to_string(i);
    const Loaded m = readVtu(pieces[i], slot);
    if (mine.size() == 1) {
      MeshPartition fieldOnly;
      if (keptField(slot, m.grids[0], label + ": piece " + std::to_string(i) + ": ", fieldOnly)) return fieldOnly;
      only = m.grids[0];
      onlyLoaded = m;
    }
    builder.Reserve(m.grids);
    builder.Append(m.grids[0], "piece " + std::to_string(i) + ": ", a - start[i], b - start[i], uint64_t(start[i]));
  }
  MeshPartition mesh = builder.Finish(ranks > 1);
  if (only) FinishMap(next->map, mesh, only);
  kept_ = std::move(next);
  geometryKept = allKept;
  return mesh;
}

}  // namespace pbvr
