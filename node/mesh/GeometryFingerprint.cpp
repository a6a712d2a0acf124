#include "node/mesh/GeometryFingerprint.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <vector>

#include "node/mesh/TruncationChecks.h"

namespace pbvr::mesh_detail {
namespace {

// 64-bit mixing hash over 8-byte words (splitmix64's finaliser per word).
struct Hasher {
  uint64_t h = 0x9E3779B97F4A7C15ull;
  void Add(const char* p, size_t n) {
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t w;
      std::memcpy(&w, p + i, 8);
      Mix(w);
    }
    uint64_t tail = n - i;
    for (; i < n; ++i) tail = (tail << 8) | uint8_t(p[i]);
    Mix(tail ^ (uint64_t(n) << 56));
  }
  void Mix(uint64_t w) {
    uint64_t z = h ^ (w + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2));
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    h = z ^ (z >> 31);
  }
};

std::string AttributeOf(const std::string& tag, const char* key) {
  const std::string k = std::string(" ") + key + "=\"";
  const size_t at = tag.find(k);
  if (at == std::string::npos) return "";
  const size_t from = at + k.size(), to = tag.find('"', from);
  return to == std::string::npos ? "" : tag.substr(from, to - from);
}

// The <DataArray ...> tags (and their inline text) of one section, e.g. "<Points>".
struct ArrayTag {
  std::string tag, inlineText;
};

bool Section(const std::string& head, const std::string& name, std::vector<ArrayTag>& out) {
  const size_t open = head.find("<" + name + ">"), close = head.find("</" + name + ">");
  if (open == std::string::npos || close == std::string::npos || close < open) return false;
  const std::string body = head.substr(open, close - open);
  for (size_t at = body.find("<DataArray"); at != std::string::npos; at = body.find("<DataArray", at + 1)) {
    const size_t end = body.find('>', at);
    if (end == std::string::npos) return false;
    ArrayTag a{body.substr(at, end - at + 1), ""};
    if (a.tag[a.tag.size() - 2] != '/') {
      const size_t stop = body.find("</DataArray>", end);
      if (stop == std::string::npos) return false;
      a.inlineText = body.substr(end + 1, stop - end - 1);
    }
    out.push_back(std::move(a));
  }
  return !out.empty();
}

}  // namespace

GeometryFingerprint FingerprintVtu(const std::string& path) {
  GeometryFingerprint f;
  std::ifstream in(path, std::ios::binary);
  if (!in) return f;
  const uintmax_t size = FileSize(path);
  // The XML before the appended data (the whole file when nothing is appended, up to 256 MB).
  std::string head = ReadRange(path, 0, size_t(std::min<uintmax_t>(size, 8u << 20)));
  size_t appended = head.find("<AppendedData");
  if (appended == std::string::npos) {
    if (size > (256u << 20)) return f;
    head = ReadRange(path, 0, size_t(size));
    appended = head.find("<AppendedData");
  }
  const size_t xmlEnd = appended == std::string::npos ? head.size() : appended;
  const std::string xml = head.substr(0, xmlEnd);
  const size_t piece = xml.find("<Piece");
  if (piece == std::string::npos || xml.find("<Piece", piece + 1) != std::string::npos) return f;
  const std::string pieceTag = xml.substr(piece, xml.find('>', piece) - piece);
  const std::string nPoints = AttributeOf(pieceTag, "NumberOfPoints"), nCells = AttributeOf(pieceTag, "NumberOfCells");
  if (nPoints.empty() || nCells.empty()) return f;
  std::vector<ArrayTag> geometry;
  if (!Section(xml, "Points", geometry) || !Section(xml, "Cells", geometry)) return f;

  Hasher h;
  const size_t fileTag = xml.find("<VTKFile");
  if (fileTag != std::string::npos) {
    const std::string t = xml.substr(fileTag, xml.find('>', fileTag) - fileTag);
    h.Add(t.data(), t.size());  // byte order, header type, compressor
  }
  // Where each appended array ends: the next offset of any appended array, or the data's end.
  std::set<uint64_t> offsets;
  for (size_t at = xml.find(" offset=\""); at != std::string::npos; at = xml.find(" offset=\"", at + 1))
    offsets.insert(std::strtoull(xml.c_str() + at + 9, nullptr, 10));
  uint64_t dataStart = 0, dataEnd = 0;
  if (appended != std::string::npos) {
    const size_t underscore = head.find('_', head.find('>', appended));
    if (underscore == std::string::npos) return f;
    dataStart = underscore + 1;
    const std::string tail = ReadRange(path, size > 4096 ? size - 4096 : 0, 4096);
    const size_t close = tail.rfind("</AppendedData>");
    if (close == std::string::npos) return f;
    dataEnd = (size > 4096 ? size - 4096 : 0) + close;
  }
  std::vector<char> buffer(1 << 22);
  for (const ArrayTag& a : geometry) {
    // What the stored bytes mean (not where they are, nor the ranges VTK notes beside them).
    std::string meaning;
    for (const char* key : {"type", "Name", "NumberOfComponents", "format"}) meaning += AttributeOf(a.tag, key) + ";";
    h.Add(meaning.data(), meaning.size());
    const std::string offset = AttributeOf(a.tag, "offset");
    if (AttributeOf(a.tag, "format") != "appended") {
      h.Add(a.inlineText.data(), a.inlineText.size());
      continue;
    }
    if (offset.empty() || appended == std::string::npos) return f;
    const uint64_t from = std::strtoull(offset.c_str(), nullptr, 10);
    auto next = offsets.upper_bound(from);
    const uint64_t to = next == offsets.end() ? dataEnd - dataStart : *next;
    if (to < from || dataStart + to > size) return f;
    in.seekg(std::streamoff(dataStart + from));
    for (uint64_t left = to - from; left > 0;) {
      const size_t n = size_t(std::min<uint64_t>(left, buffer.size()));
      if (!in.read(buffer.data(), std::streamsize(n))) return f;
      h.Add(buffer.data(), n);
      left -= n;
    }
  }
  f.points = std::atoll(nPoints.c_str());
  f.cells = std::atoll(nCells.c_str());
  f.hash = h.h;
  f.valid = true;
  return f;
}

}  // namespace pbvr::mesh_detail
