// The mesh file formats and their VTK readers (internal to node/mesh): every reader checks the
// file first (TruncationChecks.h), reads it with VTK errors trapped (VtkQuiet.h) and hands back
// the unstructured-grid leaves of what it read.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <vtkSmartPointer.h>

#include "node/mesh/VtkQuiet.h"

class vtkDataObject;
class vtkExodusIIReader;
class vtkUnstructuredGrid;

namespace pbvr::mesh_detail {

enum class Format { kVtu, kPvtu, kLegacy, kExodus };

// The format of `path` by its extension; DataError for any other extension.
Format FormatOf(const std::string& path);

// The piece files a .pvtu names, relative to the .pvtu itself.
std::vector<std::string> PvtuPieces(const std::string& path);

// Which arrays to load: all of them, or only `name` (plus ghost-cell markers).
struct ArrayChoice {
  bool all = true;
  std::string name;
};

// What a reader produced: the data object (owner) and its unstructured-grid leaves.
struct Loaded {
  vtkSmartPointer<vtkDataObject> data;
  std::vector<vtkUnstructuredGrid*> grids;
};

// A .vtu's cell count from its <Piece NumberOfCells="..."> headers, without reading its data
// (`head`: the file's start, as PieceHead reads it).
int64_t PieceCellCount(const std::string& piece);
int64_t PieceCellCount(const std::string& piece, const std::string& head);

// DataError "PATH: no point or cell array 'NAME' (arrays: ...)" listing the arrays there are.
[[noreturn]] void ThrowMissingArray(const std::string& path, const std::string& name,
                                    const std::vector<std::string>& names);

// Reads a VTK XML file with `Reader` after checking that it (and, for a .pvtu, each piece) is
// complete. Other files may use it for vtkXMLUnstructuredGridReader (one .vtu piece of a .pvtu);
// whole .pvtu files go through Load.
template <typename Reader>
Loaded ReadXml(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet);

// Reads `path` with the reader its format calls for. DataError on any defect VTK or the checks find.
Loaded Load(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet);

// The unstructured-grid leaves of a reader's output (DataError when there are none).
Loaded LeavesOf(const std::string& path, vtkDataObject* data);

// An Exodus reader of `path`, its information read and only the requested arrays enabled; its
// data not read yet (Update it, after SetTimeStep for a time step other than 0).
vtkSmartPointer<vtkExodusIIReader> OpenExodus(const std::string& path, const ArrayChoice& choice, QuietVtk& quiet);

// "block I: " for messages about one leaf of a multi-block read, "" for a single grid.
std::string BlockLabel(const Loaded& m, size_t i);

}  // namespace pbvr::mesh_detail
