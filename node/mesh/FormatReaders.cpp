// The mesh formats: which reader a file name calls for, and the XML (.vtu .pvtu), legacy (.vtk)
// and Exodus readers, each loading every array or only the requested one (plus ghost markers and
// GlobalCellIds) into its unstructured-grid leaves.
#include "node/mesh/FormatReaders.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <type_traits>

#include <vtkCellData.h>
#include <vtkCompositeDataIterator.h>
#include <vtkCompositeDataSet.h>
#include <vtkDataArraySelection.h>
#include <vtkExodusIIReader.h>
#include <vtkNew.h>
#include <vtkObjectFactory.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkXMLPUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "node/mesh/FieldOnlyXmlReader.h"
#include "node/mesh/MeshReader.h"
#include "node/mesh/PieceConsistency.h"
#include "node/mesh/TruncationChecks.h"
#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

std::string JoinNames(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::vector<std::string> SelectionNames(vtkDataArraySelection* s) {
  std::vector<std::string> names;
  for (int i = 0; i < s->GetNumberOfArrays(); ++i) names.emplace_back(s->GetArrayName(i));
  return names;
}

}  // namespace

Loaded LeavesOf(const std::string& path, vtkDataObject* data) {
  Loaded out{data, {}};
  if (auto* grid = vtkUnstructuredGrid::SafeDownCast(data)) {
    out.grids.push_back(grid);
  } else if (auto* composite = vtkCompositeDataSet::SafeDownCast(data)) {
    vtkSmartPointer<vtkCompositeDataIterator> it;
    it.TakeReference(composite->NewIterator());
    it->SkipEmptyNodesOn();
    for (it->InitTraversal(); !it->IsDoneWithTraversal(); it->GoToNextItem())
      if (auto* grid = vtkUnstructuredGrid::SafeDownCast(it->GetCurrentDataObject())) out.grids.push_back(grid);
  }
  if (out.grids.empty()) throw DataError(path + ": reader produced no unstructured grid");
  return out;
}

namespace {

// XML readers: enable only the requested array (point data preferred) before reading.
void SelectXmlArrays(const std::string& path, vtkDataArraySelection* pointSel,
                     vtkDataArraySelection* cellSel, const std::string& name) {
  const bool inPoints = pointSel->ArrayExists(name.c_str());
  const bool inCells = cellSel->ArrayExists(name.c_str());
  if (!inPoints && !inCells) {
    std::vector<std::string> names = SelectionNames(pointSel), cellNames = SelectionNames(cellSel);
    names.insert(names.end(), cellNames.begin(), cellNames.end());
    ThrowMissingArray(path, name, names);
  }
  const bool hasGhosts = cellSel->ArrayExists(vtkDataSetAttributes::GhostArrayName());
  pointSel->DisableAllArrays();
  cellSel->DisableAllArrays();
  if (inPoints) pointSel->EnableArray(name.c_str());
  else cellSel->EnableArray(name.c_str());
  if (hasGhosts) cellSel->EnableArray(vtkDataSetAttributes::GhostArrayName());
  if (cellSel->ArrayExists(kGlobalIdsName)) cellSel->EnableArray(kGlobalIdsName);
}

Loaded ReadLegacy(const std::string& path, QuietVtk& quiet) {
  vtkNew<vtkUnstructuredGridReader> reader;
  quiet.Watch(reader);
  reader->SetFileName(path.c_str());
  const bool isGrid = reader->IsFileUnstructuredGrid();
  quiet.Check(path);
  if (!isGrid) throw DataError(path + ": not a legacy VTK unstructured grid file");
  CheckLegacyComplete(path);
  // Without these, only the first SCALARS/VECTORS/... section of each kind is read.
  reader->ReadAllScalarsOn();
  reader->ReadAllVectorsOn();
  reader->ReadAllNormalsOn();
  reader->ReadAllTensorsOn();
  reader->ReadAllColorScalarsOn();
  reader->ReadAllTCoordsOn();
  reader->ReadAllFieldsOn();
  reader->Update();
  quiet.Check(path);
  return LeavesOf(path, reader->GetOutputDataObject(0));
}

std::vector<std::string> ExodusNames(vtkExodusIIReader* reader, int type) {
  std::vector<std::string> names;
  for (int i = 0; i < reader->GetNumberOfObjectArrays(type); ++i) names.emplace_back(reader->GetObjectArrayName(type, i));
  return names;
}

}  // namespace

// Exodus: nodal variables become point data, element variables cell data; enable only the request.
vtkSmartPointer<vtkExodusIIReader> OpenExodus(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet) {
  CheckNetcdfComplete(path);
  auto reader = vtkSmartPointer<vtkExodusIIReader>::New();
  quiet.Watch(reader);
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  quiet.Check(path);
  const int kNodal = vtkExodusIIReader::NODAL, kElem = vtkExodusIIReader::ELEM_BLOCK;
  reader->SetAllArrayStatus(kNodal, choice.all ? 1 : 0);
  reader->SetAllArrayStatus(kElem, choice.all ? 1 : 0);
  if (!choice.all) {
    std::vector<std::string> nodal = ExodusNames(reader, kNodal), elem = ExodusNames(reader, kElem);
    if (std::find(nodal.begin(), nodal.end(), choice.name) != nodal.end()) {
      reader->SetObjectArrayStatus(kNodal, choice.name.c_str(), 1);
    } else if (std::find(elem.begin(), elem.end(), choice.name) != elem.end()) {
      reader->SetObjectArrayStatus(kElem, choice.name.c_str(), 1);
    } else {
      nodal.insert(nodal.end(), elem.begin(), elem.end());
      ThrowMissingArray(path, choice.name, nodal);
    }
  }
  return reader;
}

namespace {

Loaded ReadExodus(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet) {
  MuteStderr mute;
  vtkSmartPointer<vtkExodusIIReader> reader = OpenExodus(path, choice, quiet);
  reader->Update();
  quiet.Check(path);
  return LeavesOf(path, reader->GetOutputDataObject(0));
}

}  // namespace

Format FormatOf(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".vtu") return Format::kVtu;
  if (ext == ".pvtu") return Format::kPvtu;
  if (ext == ".vtk") return Format::kLegacy;
  if (ext == ".e" || ext == ".exo" || ext == ".ex2") return Format::kExodus;
  throw DataError(path + ": unknown mesh format '" + ext + "' (expected .vtu .pvtu .vtk .e .exo .ex2)");
}

// The piece files a .pvtu names, relative to the .pvtu itself.
std::vector<std::string> PvtuPieces(const std::string& path) {
  const std::string xml = ReadRange(path, 0, static_cast<size_t>(FileSize(path)));
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::vector<std::string> pieces;
  const std::string key = "Source=\"";
  for (size_t at = xml.find(key); at != std::string::npos; at = xml.find(key, at)) {
    at += key.size();
    const size_t end = xml.find('"', at);
    if (end == std::string::npos) break;
    const std::filesystem::path piece = xml.substr(at, end - at);
    pieces.push_back((piece.is_absolute() ? piece : dir / piece).string());
  }
  return pieces;
}

[[noreturn]] void ThrowMissingArray(const std::string& path, const std::string& name,
                                    const std::vector<std::string>& names) {
  throw DataError(path + ": no point or cell array '" + name + "' (arrays: " + JoinNames(names) + ")");
}

template <typename Reader>
Loaded ReadXml(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet) {
  CheckXmlTail(path);
  if (std::is_same_v<Reader, vtkXMLPUnstructuredGridReader>)
    CheckPvtuPieces(path, PvtuPieces(path));  // complete, listed once, arrays declared alike
  vtkNew<Reader> reader;
  quiet.Watch(reader);
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  quiet.Check(path);
  if (!choice.all)
    SelectXmlArrays(path, reader->GetPointDataArraySelection(), reader->GetCellDataArraySelection(), choice.name);
  reader->Update();
  quiet.Check(path);
  return LeavesOf(path, reader->GetOutputDataObject(0));
}

template Loaded ReadXml<vtkXMLUnstructuredGridReader>(const std::string&, const ArrayChoice&, QuietVtk&);
template Loaded ReadXml<FieldOnlyXmlReader>(const std::string&, const ArrayChoice&, QuietVtk&);

vtkStandardNewMacro(FieldOnlyXmlReader);

Loaded Load(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet) {
  const Format format = FormatOf(path);
  CheckReadable(path);
  switch (format) {
    case Format::kVtu: return ReadXml<vtkXMLUnstructuredGridReader>(path, choice, quiet);
    case Format::kPvtu: return ReadXml<vtkXMLPUnstructuredGridReader>(path, choice, quiet);
    case Format::kLegacy: return ReadLegacy(path, quiet);
    case Format::kExodus: return ReadExodus(path, choice, quiet);
  }
  throw DataError(path + ": unknown mesh format");
}

std::string BlockLabel(const Loaded& m, size_t i) {
  return m.grids.size() > 1 ? "block " + std::to_string(i) + ": " : "";
}

}  // namespace pbvr::mesh_detail
