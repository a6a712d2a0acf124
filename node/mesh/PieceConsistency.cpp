#include "node/mesh/PieceConsistency.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <map>

#include "common/SafeOutput.h"
#include "node/mesh/MeshReader.h"
#include "node/mesh/TruncationChecks.h"
#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

// One array declaration of an XML header.
struct Declared {
  std::string association;  // "point" or "cell"
  std::string type;         // Float32, Int64, ...
  int components = 1;
};

// The value of attribute `key` in the tag text (empty if absent).
std::string Attribute(const std::string& tag, const std::string& key) {
  for (size_t at = tag.find(key + "=\""); at != std::string::npos; at = tag.find(key + "=\"", at + 1)) {
    if (at > 0 && !std::isspace(static_cast<unsigned char>(tag[at - 1]))) continue;  // "XName=" is not "Name="
    const size_t from = at + key.size() + 2, to = tag.find('"', from);
    return to == std::string::npos ? std::string() : tag.substr(from, to - from);
  }
  return "";
}

// The arrays declared in `xml`'s <PointData>/<CellData> sections (`prefix` "P" for a .pvtu's
// <PPointData>/<PCellData> and <PDataArray>).
std::map<std::string, Declared> DeclaredArrays(const std::string& xml, const std::string& prefix) {
  std::map<std::string, Declared> out;
  for (const auto& [section, association] : {std::pair<std::string, std::string>{"PointData", "point"}, {"CellData", "cell"}}) {
    const std::string open = "<" + prefix + section, close = "</" + prefix + section + ">";
    for (size_t s = xml.find(open); s != std::string::npos; s = xml.find(open, s + 1)) {
      const size_t end = xml.find(close, s);
      const size_t tagEnd = xml.find('>', s);
      if (tagEnd != std::string::npos && xml[tagEnd - 1] == '/') continue;  // an empty <PointData/>
      const std::string body = xml.substr(s, end == std::string::npos ? std::string::npos : end - s);
      const std::string arrayTag = "<" + prefix + "DataArray";
      for (size_t a = body.find(arrayTag); a != std::string::npos; a = body.find(arrayTag, a + 1)) {
        const std::string tag = body.substr(a, body.find('>', a) - a);
        Declared d;
        d.association = association;
        d.type = Attribute(tag, "type");
        const std::string n = Attribute(tag, "NumberOfComponents");
        d.components = n.empty() ? 1 : std::atoi(n.c_str());
        out[Attribute(tag, "Name")] = d;
      }
    }
  }
  return out;
}

std::string Describe(const Declared& d) {
  return d.association + " data, " + std::to_string(d.components) + " component" + (d.components == 1 ? "" : "s") +
         ", " + d.type;
}

}  // namespace

std::string PieceHead(const std::string& piece) {
  CheckXmlTail(piece);
  std::string head = ReadRange(piece, 0, size_t(std::min<uintmax_t>(FileSize(piece), 1 << 20)));
  return head.substr(0, head.find("<AppendedData"));
}

void CheckPvtuPieces(const std::string& pvtu, const std::vector<std::string>& pieces) {
  std::vector<std::string> heads;
  for (const std::string& piece : pieces) heads.push_back(PieceHead(piece));
  CheckPvtuPieces(pvtu, pieces, heads);
}

void CheckPvtuPieces(const std::string& pvtu, const std::vector<std::string>& pieces,
                     const std::vector<std::string>& heads) {
  for (size_t i = 0; i < pieces.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (SameFile(pieces[i], pieces[j]))
        throw DataError(pvtu + ": piece " + std::to_string(i) + " (" + pieces[i] + ") is the same file as piece " +
                        std::to_string(j) + " (" + pieces[j] + "): a piece may be listed once");
  const std::string index = ReadRange(pvtu, 0, static_cast<size_t>(FileSize(pvtu)));
  std::map<std::string, Declared> agreed = DeclaredArrays(index, "P");
  std::map<std::string, std::string> firstSeen;  // array -> where its declaration was first seen
  for (const auto& entry : agreed) firstSeen[entry.first] = "the index";
  for (size_t i = 0; i < pieces.size(); ++i) {
    const std::string here = "piece " + std::to_string(i) + " (" + pieces[i] + ")";
    for (const auto& [name, d] : DeclaredArrays(heads[i], "")) {
      auto it = agreed.find(name);
      if (it == agreed.end()) {
        agreed[name] = d;
        firstSeen[name] = here;
        continue;
      }
      const Declared& a = it->second;
      const bool typeMatters = name == kGlobalIdsName;
      if (a.association != d.association || a.components != d.components || (typeMatters && a.type != d.type))
        throw DataError(pvtu + ": " + here + ": array '" + name + "' is " + Describe(d) + ", but " + Describe(a) +
                        " in " + firstSeen[name]);
    }
  }
}

}  // namespace pbvr::mesh_detail
