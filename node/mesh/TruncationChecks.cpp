// Checks on a mesh file's bytes before VTK reads it: that it opens, and that it is complete.
// VTK's readers accept some truncated files silently (zero-filled or missing trailing data), so
// each format gets a check of its own.
#include "node/mesh/TruncationChecks.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <vtkType.h>

#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

// Walks a legacy file section by section, skipping payloads by their declared sizes: the reader
// silently drops or zero-fills short sections. Anything unexpected ends the walk without a
// verdict; only a payload running past the end of the file is reported.
class LegacyWalker {
 public:
  explicit LegacyWalker(const std::string& path) : path_(path), in_(path, std::ios::binary), size_(FileSize(path)) {}

  // Why the file is truncated, or "" if it is complete or not understood.
  std::string FindTruncation() {
    try {
      Walk();
      return "";
    } catch (const Truncated& t) {
      return t.reason;
    } catch (const NoVerdict&) {
      return "";
    }
  }

 private:
  struct NoVerdict {};
  struct Truncated {
    std::string reason;
  };
  using Tokens = std::vector<std::string>;

  void Walk() {
    std::string first, title;
    if (!std::getline(in_, first) || first.rfind("# vtk DataFile Version ", 0) != 0) throw NoVerdict{};
    const int major = std::atoi(first.c_str() + 23);
    std::getline(in_, title);
    Tokens t;
    if (!Next(t) || (t[0] != "BINARY" && t[0] != "ASCII")) throw NoVerdict{};
    binary_ = t[0] == "BINARY";
    if (!binary_) CheckFinalNewline();
    uint64_t count = 0;  // tuples of the current POINT_DATA / CELL_DATA section
    while (Next(t)) {
      const std::string& k = t[0];
      if (k == "DATASET") continue;
      if (k == "POINTS") Payload(k, N(t, 1) * 3, At(t, 2));
      else if (k == "CELLS" && major >= 5) {
        for (uint64_t n : {N(t, 1), N(t, 2)}) {
          Tokens u;
          if (!Next(u)) throw Truncated{k + " section is incomplete"};
          Payload(k, n, At(u, 1));  // OFFSETS type, CONNECTIVITY type
        }
      } else if (k == "CELLS") Payload(k, N(t, 2), "int");
      else if (k == "CELL_TYPES") Payload(k, N(t, 1), "int");
      else if (k == "POINT_DATA" || k == "CELL_DATA") count = N(t, 1);
      else if (k == "SCALARS") {
        Tokens u;
        if (!Next(u) || u[0] != "LOOKUP_TABLE") throw NoVerdict{};
        Payload(k, count * (t.size() > 3 ? N(t, 3) : 1), At(t, 2));
      } else if (k == "COLOR_SCALARS") Payload(k, count * N(t, 2), binary_ ? "unsigned_char" : "float");
      else if (k == "LOOKUP_TABLE") Payload(k, N(t, 2) * 4, binary_ ? "unsigned_char" : "float");
      else if (k == "VECTORS" || k == "NORMALS") Payload(k, count * 3, At(t, 2));
      else if (k == "TEXTURE_COORDINATES") Payload(k, count * N(t, 2), At(t, 3));
      else if (k == "TENSORS" || k == "TENSORS6") Payload(k, count * (k == "TENSORS" ? 9 : 6), At(t, 2));
      else if (k == "GLOBAL_IDS" || k == "PEDIGREE_IDS") Payload(k, count, At(t, 2));
      else if (k == "FIELD") Field(N(t, 2));
      else if (k == "METADATA") SkipMetadata();
      else throw NoVerdict{};
    }
  }

  // FIELD arrays: "name components tuples type" + payload, each maybe followed by METADATA.
  void Field(uint64_t arrays) {
    for (uint64_t i = 0; i < arrays; ++i) {
      Tokens u;
      if (!Next(u)) throw Truncated{"FIELD section is incomplete"};
      if (u[0] == "METADATA") {
        SkipMetadata();
        --i;
        continue;
      }
      if (u[0] == "NULL_ARRAY") continue;
      Payload("FIELD", N(u, 1) * N(u, 2), At(u, 3));
    }
  }

  // METADATA ends with an empty line.
  void SkipMetadata() {
    std::string line;
    while (std::getline(in_, line) && !line.empty()) {}
  }

  // An ASCII file cut inside its last number still has enough tokens; writers end with '\n'.
  void CheckFinalNewline() {
    std::ifstream tail(path_, std::ios::binary);
    tail.seekg(-1, std::ios::end);
    if (size_ > 0 && tail.get() != '\n') throw Truncated{"the last line has no newline"};
  }

  static uint64_t TypeBytes(std::string type) {
    std::transform(type.begin(), type.end(), type.begin(), [](unsigned char c) { return std::tolower(c); });
    static const std::map<std::string, uint64_t> kBytes = {
        {"char", 1},   {"signed_char", 1},    {"unsigned_char", 1}, {"short", 2},     {"unsigned_short", 2},
        {"int", 4},    {"unsigned_int", 4},   {"long", 8},          {"unsigned_long", 8}, {"vtktypeint64", 8},
        {"vtktypeuint64", 8}, {"vtkidtype", sizeof(vtkIdType)}, {"float", 4}, {"double", 8}};
    const auto it = kBytes.find(type);
    if (it == kBytes.end()) throw NoVerdict{};  // bit, string, ...
    return it->second;
  }

  void Payload(const std::string& what, uint64_t values, const std::string& type) {
    if (binary_) return Skip(what, values * TypeBytes(type));
    if (type == "string" || type == "utf8_string") throw NoVerdict{};
    std::string token;
    for (uint64_t i = 0; i < values; ++i)
      if (!(in_ >> token)) throw Truncated{what + " section runs past the end of the file"};
  }

  void Skip(const std::string& what, uint64_t bytes) {
    const std::streamoff pos = in_.tellg();
    if (pos < 0) throw NoVerdict{};
    if (static_cast<uintmax_t>(pos) + bytes > size_) throw Truncated{what + " section runs past the end of the file"};
    in_.seekg(pos + static_cast<std::streamoff>(bytes));
  }

  // The next non-empty line's tokens, keyword upper-cased.
  bool Next(Tokens& t) {
    std::string line;
    while (std::getline(in_, line)) {
      std::istringstream words(line);
      t.assign(std::istream_iterator<std::string>(words), std::istream_iterator<std::string>());
      if (t.empty()) continue;
      std::transform(t[0].begin(), t[0].end(), t[0].begin(), [](unsigned char c) { return std::toupper(c); });
      return true;
    }
    return false;
  }

  static const std::string& At(const Tokens& t, size_t i) {
    if (i >= t.size()) throw NoVerdict{};
    return t[i];
  }
  static uint64_t N(const Tokens& t, size_t i) {
    const std::string& s = At(t, i);
    if (s.empty() || !std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); }) || s.size() > 18)
      throw NoVerdict{};
    return std::stoull(s);
  }

  std::string path_;
  std::ifstream in_;
  uintmax_t size_;
  bool binary_ = true;
};

// Minimal parser of a netCDF classic header (CDF-1, CDF-2, CDF-5: the usual Exodus II encoding),
// enough to know how many bytes the variables need. HDF5-based files check themselves.
class CdfHeader {
 public:
  explicit CdfHeader(std::string bytes) : b_(std::move(bytes)) {}

  // Bytes the file must have; 0 if this is not a netCDF classic file. Throws std::out_of_range
  // if the header runs past the buffer.
  uint64_t RequiredSize() {
    if (b_.compare(0, 3, "CDF") != 0 || b_.size() < 4) return 0;
    version_ = b_[3];
    if (version_ != 1 && version_ != 2 && version_ != 5) return 0;
    pos_ = 4;
    const uint64_t numrecs = Count();
    const bool streaming = numrecs == (version_ == 5 ? ~uint64_t{0} : 0xFFFFFFFFull);
    std::vector<uint64_t> dims;
    for (uint64_t i = 0, n = ListLength(0x0A); i < n; ++i) {
      Name();
      dims.push_back(Count());
    }
    SkipAttributes();
    struct Var { uint64_t bytes, vsize, begin; bool record; };
    std::vector<Var> vars;
    for (uint64_t i = 0, n = ListLength(0x0B); i < n; ++i) {
      Name();
      Var v{1, 0, 0, false};
      for (uint64_t d = 0, nd = Count(); d < nd; ++d) {
        const uint64_t id = Count();
        const uint64_t len = dims.at(id);
        if (d == 0 && len == 0) v.record = true;
        else v.bytes *= len;
      }
      SkipAttributes();
      v.bytes *= TypeSize(U32());
      v.vsize = Count();
      v.begin = version_ == 1 ? U32() : U64();
      vars.push_back(v);
    }
    uint64_t recSize = 0, recVars = 0, need = pos_;
    for (const Var& v : vars) {
      if (!v.record) continue;
      recSize += Pad4(v.bytes);
      ++recVars;
    }
    if (recVars == 1) recSize = std::find_if(vars.begin(), vars.end(), [](const Var& v) { return v.record; })->bytes;
    for (const Var& v : vars) {
      if (!v.record) need = std::max(need, v.begin + v.bytes);
      else if (!streaming && numrecs > 0) need = std::max(need, v.begin + (numrecs - 1) * recSize + v.bytes);
    }
    return need;
  }

 private:
  static uint64_t Pad4(uint64_t n) { return (n + 3) / 4 * 4; }
  static uint64_t TypeSize(uint64_t type) {
    static const uint64_t kSize[12] = {0, 1, 1, 2, 4, 4, 8, 1, 2, 4, 8, 8};
    if (type == 0 || type > 11) throw std::out_of_range("bad nc_type");
    return kSize[type];
  }
  uint64_t Bytes(int n) {
    if (pos_ + n > b_.size()) throw std::out_of_range("header past buffer");
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = v << 8 | static_cast<unsigned char>(b_[pos_ + i]);
    pos_ += n;
    return v;
  }
  uint64_t U32() { return Bytes(4); }
  uint64_t U64() { return Bytes(8); }
  uint64_t Count() { return version_ == 5 ? U64() : U32(); }
  void Skip(uint64_t n) {
    if (n > b_.size() - pos_) throw std::out_of_range("header past buffer");
    pos_ += n;
  }
  void Name() { Skip(Pad4(Count())); }
  // A list is ABSENT (two zeros) or `tag` followed by its length.
  uint64_t ListLength(uint64_t tag) {
    const uint64_t t = U32(), n = Count();
    if (t != 0 && t != tag) throw std::out_of_range("bad list tag");
    return t == 0 ? 0 : n;
  }
  void SkipAttributes() {
    for (uint64_t i = 0, n = ListLength(0x0C); i < n; ++i) {
      Name();
      const uint64_t type = U32();
      Skip(Pad4(Count() * TypeSize(type)));
    }
  }

  std::string b_;
  size_t pos_ = 0;
  int version_ = 0;
};

}  // namespace

void CheckReadable(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw DataError(path + ": cannot open: " + std::strerror(EISDIR));
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw DataError(path + ": cannot open: " + std::strerror(errno));
  std::fclose(f);
}

uintmax_t FileSize(const std::string& path) {
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw DataError(path + ": cannot open: " + ec.message());
  return size;
}

std::string ReadRange(const std::string& path, uintmax_t offset, size_t count) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes(count, '\0');
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(bytes.data(), static_cast<std::streamsize>(count));
  bytes.resize(static_cast<size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return bytes;
}

void CheckXmlTail(const std::string& path) {
  CheckReadable(path);
  const uintmax_t size = FileSize(path);
  const size_t n = static_cast<size_t>(std::min<uintmax_t>(size, 256));
  std::string tail = ReadRange(path, size - n, n);
  while (!tail.empty() && (std::isspace(static_cast<unsigned char>(tail.back())) || tail.back() == '\0')) tail.pop_back();
  const std::string end = "</VTKFile>";
  if (tail.size() < end.size() || tail.compare(tail.size() - end.size(), end.size(), end) != 0)
    throw DataError(path + ": truncated or not a VTK XML file (it does not end with </VTKFile>)");
}

void CheckLegacyComplete(const std::string& path) {
  const std::string reason = LegacyWalker(path).FindTruncation();
  if (!reason.empty()) throw DataError(path + ": truncated (" + reason + ")");
}

void CheckNetcdfComplete(const std::string& path) {
  const uintmax_t size = FileSize(path);
  for (size_t chunk = 1 << 16;; chunk *= 4) {
    const size_t n = static_cast<size_t>(std::min<uintmax_t>(size, chunk));
    uint64_t need = 0;
    try {
      need = CdfHeader(ReadRange(path, 0, n)).RequiredSize();
    } catch (const std::out_of_range&) {
      if (n == size) throw DataError(path + ": truncated or corrupt netCDF header");
      continue;
    }
    if (need > size)
      throw DataError(path + ": truncated (its variables need " + std::to_string(need) + " bytes, the file has " +
                      std::to_string(size) + ")");
    return;
  }
}

}  // namespace pbvr::mesh_detail
