// `pbvr partition`: Morton-ordered cell runs of one mesh, written as .vtu pieces and a .pvtu index.
#include "node/mesh/Partitioner.h"

#include "node/model/MortonOrder.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkExecutive.h>
#include <vtkExtractCells.h>
#include <vtkIdList.h>
#include <vtkTypeInt64Array.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "common/SafeOutput.h"
#include "node/mesh/MeshFiles.h"
#include "node/mesh/MeshReader.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

const char* const kGlobalIds = "GlobalCellIds";
// The mean of each cell's points (x y z per cell).
std::vector<double> CellCentroids(vtkUnstructuredGrid* grid) {
  const vtkIdType n = grid->GetNumberOfCells();
  std::vector<double> c(3 * size_t(n), 0.0);
  vtkCellArray* cells = grid->GetCells();
  vtkPoints* points = grid->GetPoints();
  vtkNew<vtkIdList> ids;
  for (vtkIdType cell = 0; cell < n; ++cell) {
    cells->GetCellAtId(cell, ids);
    const vtkIdType k = ids->GetNumberOfIds();
    for (vtkIdType i = 0; i < k; ++i) {
      double x[3];
      points->GetPoint(ids->GetId(i), x);
      for (int d = 0; d < 3; ++d) c[3 * cell + d] += x[d] / double(k);
    }
  }
  return c;
}

// Cell indices in Morton order of their centroids.
std::vector<vtkIdType> CellsInMortonOrder(vtkUnstructuredGrid* grid) {
  const std::vector<size_t> order = MortonOrder(CellCentroids(grid));
  return std::vector<vtkIdType>(order.begin(), order.end());
}

// Gives every cell its global id: the input's own GlobalCellIds, else its index in the input.
void AddGlobalIds(const std::string& path, vtkUnstructuredGrid* grid) {
  const vtkIdType n = grid->GetNumberOfCells();
  if (vtkDataArray* own = grid->GetCellData()->GetArray(kGlobalIds)) {
    if (own->GetNumberOfComponents() != 1 || own->GetNumberOfTuples() != n)
      throw DataError(path + ": cell array '" + kGlobalIds + "' must have one value per cell");
    return;
  }
  vtkNew<vtkTypeInt64Array> ids;
  ids->SetName(kGlobalIds);
  ids->SetNumberOfTuples(n);
  for (vtkIdType c = 0; c < n; ++c) ids->SetValue(c, c);
  grid->GetCellData()->AddArray(ids);
}

// The cells `order[first, last)` of `grid`, with their point and cell data, points in the input's
// precision (vtkExtractCells makes them double), 32-bit connectivity where it fits, and without
// vtkExtractCells' vtkOriginalCellIds.
vtkSmartPointer<vtkUnstructuredGrid> ExtractRun(vtkUnstructuredGrid* grid, const std::vector<vtkIdType>& order,
                                                size_t first, size_t last) {
  std::vector<vtkIdType> ids(order.begin() + first, order.begin() + last);
  std::sort(ids.begin(), ids.end());
  vtkNew<vtkExtractCells> extract;
  extract->SetInputData(grid);
  extract->SetCellIds(ids.data(), vtkIdType(ids.size()));
  extract->AssumeSortedAndUniqueIdsOn();
  extract->Update();
  auto piece = vtkSmartPointer<vtkUnstructuredGrid>::New();
  piece->ShallowCopy(extract->GetOutput());
  piece->GetCells()->ConvertToSmallestStorage();
  const char* original = "vtkOriginalCellIds";
  if (!grid->GetCellData()->GetAbstractArray(original)) piece->GetCellData()->RemoveArray(original);
  vtkPoints* in = grid->GetPoints();
  vtkPoints* out = piece->GetPoints();
  if (in && out && out->GetDataType() != in->GetDataType()) {
    vtkNew<vtkPoints> same;
    same->SetDataType(in->GetDataType());
    same->SetNumberOfPoints(out->GetNumberOfPoints());
    for (vtkIdType p = 0; p < out->GetNumberOfPoints(); ++p) same->SetPoint(p, out->GetPoint(p));
    piece->SetPoints(same);
  }
  return piece;
}

// Records the first VTK error a watched object reports (an observer also keeps it off stderr).
struct VtkErrorCatcher {
  std::string first;
  static void OnError(vtkObject*, unsigned long, void* self, void* text) {
    auto* catcher = static_cast<VtkErrorCatcher*>(self);
    if (catcher->first.empty() && text) catcher->first = static_cast<const char*>(text);
  }
  void Watch(vtkObject* obj) {
    vtkNew<vtkCallbackCommand> cb;
    cb->SetCallback(OnError);
    cb->SetClientData(this);
    obj->AddObserver(vtkCommand::ErrorEvent, cb);
  }
  // The message's last line, without VTK's "ERROR: In file, line N / vtkObject (0x...): " prefixes.
  std::string Message() const {
    std::string s = first;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    if (size_t nl = s.rfind('\n'); nl != std::string::npos) s.erase(0, nl + 1);
    if (size_t p = s.find("): "); p != std::string::npos) s.erase(0, p + 3);
    return s.empty() ? "write failed" : s;
  }
};

// Through a temporary file renamed into place, as every file `pbvr partition` writes.
void WriteVtu(vtkUnstructuredGrid* piece, const std::string& path) {
  const std::string why = WriteReplacing(path, [&](const std::string& temp) -> std::string {
    vtkNew<vtkXMLUnstructuredGridWriter> writer;
    VtkErrorCatcher errors;
    errors.Watch(writer);
    errors.Watch(writer->GetExecutive());  // its "returned failure" report would reach stderr
    writer->SetInputData(piece);
    writer->SetFileName(temp.c_str());
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();
    writer->SetCompressorTypeToNone();
    writer->SetHeaderTypeToUInt64();
    return writer->Write() != 1 || !errors.first.empty() ? errors.Message() : "";
  });
  if (!why.empty()) throw DataError(path + ": cannot write: " + why);
}

// The XML type name vtkXMLWriter uses for an array's values.
std::string XmlTypeName(vtkAbstractArray* a) {
  switch (a->GetDataType()) {
    case VTK_FLOAT: return "Float32";
    case VTK_DOUBLE: return "Float64";
    case VTK_CHAR:
    case VTK_SIGNED_CHAR: return "Int8";
    case VTK_UNSIGNED_CHAR: return "UInt8";
    case VTK_SHORT: return "Int16";
    case VTK_UNSIGNED_SHORT: return "UInt16";
    case VTK_INT: return "Int32";
    case VTK_UNSIGNED_INT: return "UInt32";
    case VTK_UNSIGNED_LONG:
    case VTK_UNSIGNED_LONG_LONG: return "UInt64";
    case VTK_STRING: return "String";
    case VTK_BIT: return "Bit";
    default: return "Int64";  // long, long long, vtkIdType
  }
}

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

void WriteArrayHeaders(std::ostream& out, const char* tag, vtkFieldData* fd) {
  out << "    <" << tag << ">\n";
  for (int i = 0; i < fd->GetNumberOfArrays(); ++i) {
    vtkAbstractArray* a = fd->GetAbstractArray(i);
    if (!a || !a->GetName()) continue;
    out << "      <PDataArray type=\"" << XmlTypeName(a) << "\" Name=\"" << XmlEscape(a->GetName())
        << "\" NumberOfComponents=\"" << a->GetNumberOfComponents() << "\"/>\n";
  }
  out << "    </" << tag << ">\n";
}

// The .pvtu index: array headers from the first piece, then the pieces by relative path.
void WritePvtuIndex(const std::string& path, vtkUnstructuredGrid* first, const std::vector<std::string>& sources) {
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      << "  <PUnstructuredGrid GhostLevel=\"0\">\n";
  WriteArrayHeaders(out, "PPointData", first->GetPointData());
  WriteArrayHeaders(out, "PCellData", first->GetCellData());
  out << "    <PPoints>\n      <PDataArray type=\"" << XmlTypeName(first->GetPoints()->GetData())
      << "\" Name=\"Points\" NumberOfComponents=\"3\"/>\n    </PPoints>\n";
  for (const std::string& s : sources) out << "    <Piece Source=\"" << XmlEscape(s) << "\"/>\n";
  out << "  </PUnstructuredGrid>\n</VTKFile>\n";
  if (const std::string why = WriteTextReplacing(path, out.str()); !why.empty())
    throw DataError(path + ": cannot write: " + why);
}

// The name of piece `p` of the index `index`, relative to the index's directory.
std::string PieceName(const std::filesystem::path& index, int p) {
  return index.stem().string() + "_" + std::to_string(p) + ".vtu";
}

// Checks the output name, that no file it writes is one of the input's, and creates its directory.
std::filesystem::path PrepareOutput(const std::string& input, int pieces, const std::string& outputPvtu) {
  const std::filesystem::path index(outputPvtu);
  if (index.extension() != ".pvtu" || index.stem().empty())
    throw UsageError(outputPvtu + ": the output must be a .pvtu file");
  const std::vector<std::string> inputs = MeshFiles(input);
  RefuseInput(outputPvtu, inputs, "output");
  for (int p = 0; p < pieces; ++p) RefuseInput((index.parent_path() / PieceName(index, p)).string(), inputs, "output piece");
  const std::filesystem::path dir = index.parent_path();
  std::error_code ec;
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  if (ec) throw DataError(dir.string() + ": cannot create directory: " + ec.message());
  if (std::filesystem::is_directory(index, ec)) throw DataError(outputPvtu + ": cannot write: it is a directory");
  return index;
}

}  // namespace

void PartitionMesh(const std::string& input, int pieces, const std::string& outputPvtu,
                   const std::vector<std::string>& arrays) {
  if (pieces < 1) throw UsageError("--pieces: must be >= 1 (got " + std::to_string(pieces) + ")");
  const std::filesystem::path index = PrepareOutput(input, pieces, outputPvtu);
  vtkSmartPointer<vtkUnstructuredGrid> grid = ReadWholeGrid(input, arrays);
  const size_t n = size_t(grid->GetNumberOfCells());
  if (n == 0) throw DataError(input + ": no cells to partition");
  if (size_t(pieces) > n)
    throw UsageError("--pieces: " + std::to_string(pieces) + " pieces for " + std::to_string(n) + " cells of " +
                     input + " (at most one piece per cell)");
  AddGlobalIds(input, grid);
  const std::vector<vtkIdType> order = CellsInMortonOrder(grid);
  std::vector<std::string> sources;
  vtkSmartPointer<vtkUnstructuredGrid> first;
  for (int p = 0; p < pieces; ++p) {
    const size_t from = n * size_t(p) / size_t(pieces), to = n * size_t(p + 1) / size_t(pieces);
    vtkSmartPointer<vtkUnstructuredGrid> piece = ExtractRun(grid, order, from, to);
    sources.push_back(PieceName(index, p));
    WriteVtu(piece, (index.parent_path() / sources.back()).string());
    if (!first) first = piece;
  }
  WritePvtuIndex(outputPvtu, first, sources);
}

}  // namespace pbvr
