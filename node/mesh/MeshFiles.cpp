#include "node/mesh/MeshFiles.h"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "node/mesh/MeshReader.h"
#include "node/mesh/TimeSeries.h"

namespace pbvr {

std::string XmlUnescape(const std::string& s) {
  static const std::pair<const char*, char> kEntities[] = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
  std::string out;
  for (size_t i = 0; i < s.size();) {
    bool decoded = false;
    for (const auto& [name, ch] : kEntities)
      if (s.compare(i, std::char_traits<char>::length(name), name) == 0) {
        out += ch;
        i += std::char_traits<char>::length(name);
        decoded = true;
        break;
      }
    if (!decoded) out += s[i++];
  }
  return out;
}

namespace {

// A .pvd collection or a file pattern: the files of every step (and their pieces).
std::vector<std::string> SeriesFiles(const std::string& meshPath) {
  std::vector<std::string> files;
  if (!IsFilePattern(meshPath)) files.push_back(meshPath);
  try {
    for (const SeriesStep& step : OpenTimeSeries(meshPath).steps)
      for (const std::string& file : step.files) {
        const std::vector<std::string> more = MeshFiles(file);
        files.insert(files.end(), more.begin(), more.end());
      }
  } catch (const std::exception&) {  // reading the series reports it
  }
  return files;
}

bool IsCollection(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".pvd" || IsFilePattern(path);
}

}  // namespace

std::vector<std::string> MeshFiles(const std::string& meshPath) {
  if (IsCollection(meshPath)) return SeriesFiles(meshPath);
  std::vector<std::string> files{meshPath};
  if (!IsPartitionedFile(meshPath) || !std::filesystem::is_regular_file(meshPath)) return files;
  std::ifstream in(meshPath, std::ios::binary);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::filesystem::path dir = std::filesystem::path(meshPath).parent_path();
  // Each <Piece ...> tag's Source attribute.
  for (size_t tag = xml.find("<Piece"); tag != std::string::npos; tag = xml.find("<Piece", tag + 1)) {
    const size_t close = xml.find('>', tag);
    const std::string attributes = xml.substr(tag, close == std::string::npos ? std::string::npos : close - tag);
    size_t key = attributes.find("Source=\"");
    while (key != std::string::npos && !std::isspace(static_cast<unsigned char>(attributes[key - 1])))
      key = attributes.find("Source=\"", key + 1);
    if (key == std::string::npos) continue;
    const size_t from = key + 8, to = attributes.find('"', from);
    if (to == std::string::npos) continue;
    const std::filesystem::path source = XmlUnescape(attributes.substr(from, to - from));
    files.push_back((source.is_absolute() ? source : dir / source).string());
  }
  return files;
}

}  // namespace pbvr
