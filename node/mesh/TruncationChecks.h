// Checks on a mesh file's bytes before VTK reads it (internal to node/mesh): that it opens, and
// that it is complete where VTK's readers would accept a truncated file silently. Each throws
// DataError naming the file.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

namespace pbvr::mesh_detail {

// VTK's own message for a missing file is vague; check first so the message names the cause.
void CheckReadable(const std::string& path);

uintmax_t FileSize(const std::string& path);
// Up to `count` bytes of `path` from `offset` (fewer where the file ends first).
std::string ReadRange(const std::string& path, uintmax_t offset, size_t count);

// A VTK XML file is complete only if it ends with </VTKFile> (the raw appended data comes before).
void CheckXmlTail(const std::string& path);
// A legacy .vtk file: no section's declared payload runs past the end of the file.
void CheckLegacyComplete(const std::string& path);
// netCDF (and so Exodus) reads past the end of a truncated classic file as fill values: the file
// must be as long as its header's variables need. HDF5-based files check themselves.
void CheckNetcdfComplete(const std::string& path);

}  // namespace pbvr::mesh_detail
