// The files a mesh path stands for, so that no output of a job replaces one of them.
#pragma once
#include <string>
#include <vector>

namespace pbvr {

// `meshPath` itself and, for a .pvtu (IsPartitionedFile), the files of its <Piece Source="...">
// entries (entities decoded, relative to the .pvtu's directory). A .pvtu that cannot be read gives
// only itself: reading the mesh reports that. A .pvd collection or a file pattern
// (node/mesh/TimeSeries.h) stands for the files of all its steps (and their pieces), the .pvd too.
std::vector<std::string> MeshFiles(const std::string& meshPath);

// The five predefined XML entities of an attribute value decoded (.pvtu and .pvd file names).
std::string XmlUnescape(const std::string& s);

}  // namespace pbvr
