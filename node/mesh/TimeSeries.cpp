#include "node/mesh/TimeSeries.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>

#include <vtkExodusIIReader.h>
#include <vtkInformation.h>
#include <vtkNew.h>
#include <vtkStreamingDemandDrivenPipeline.h>

#include "node/mesh/FormatReaders.h"
#include "node/mesh/MeshFiles.h"
#include "node/mesh/TruncationChecks.h"
#include "node/mesh/VtkQuiet.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using namespace mesh_detail;
namespace fs = std::filesystem;

std::string Extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// The value of attribute `key` in one tag's text ("" and false when absent).
bool Attribute(const std::string& tag, const std::string& key, std::string& value) {
  for (size_t at = tag.find(key + "="); at != std::string::npos; at = tag.find(key + "=", at + 1)) {
    if (at > 0 && !std::isspace(static_cast<unsigned char>(tag[at - 1]))) continue;
    const size_t open = at + key.size() + 1;
    if (open >= tag.size() || (tag[open] != '"' && tag[open] != '\'')) continue;
    const size_t close = tag.find(tag[open], open + 1);
    if (close == std::string::npos) return false;
    value = XmlUnescape(tag.substr(open + 1, close - open - 1));
    return true;
  }
  return false;
}

double ParseTime(const std::string& text, const std::string& where) {
  char* end = nullptr;
  const double t = std::strtod(text.c_str(), &end);
  if (text.empty() || end == text.c_str() || *end != '\0' || !std::isfinite(t))
    throw DataError(where + ": timestep \"" + text + "\" is not a finite number");
  return t;
}

// .pvd: the <DataSet .../> entries of a <Collection>.
TimeSeries ReadPvd(const std::string& path) {
  CheckReadable(path);
  const std::string xml = ReadRange(path, 0, size_t(FileSize(path)));
  if (xml.find("<Collection") == std::string::npos)
    throw DataError(path + ": not a .pvd collection (no <Collection> element)");
  const fs::path dir = fs::path(path).parent_path();
  std::map<double, std::map<long long, std::vector<std::string>>> byTime;  // time -> part -> files
  int entry = 0;
  for (size_t tag = xml.find("<DataSet"); tag != std::string::npos; tag = xml.find("<DataSet", tag + 1), ++entry) {
    const size_t close = xml.find('>', tag);
    if (close == std::string::npos) throw DataError(path + ": DataSet " + std::to_string(entry) + ": unterminated tag");
    const std::string attributes = xml.substr(tag, close - tag);
    const std::string where = path + ": DataSet " + std::to_string(entry);
    std::string file, time = "0", part = "0";
    if (!Attribute(attributes, "file", file) || file.empty()) throw DataError(where + ": no file attribute");
    Attribute(attributes, "timestep", time);
    Attribute(attributes, "part", part);
    char* end = nullptr;
    const long long p = std::strtoll(part.c_str(), &end, 10);
    if (part.empty() || *end != '\0') throw DataError(where + ": part \"" + part + "\" is not an integer");
    const fs::path f = file;
    byTime[ParseTime(time, where)][p].push_back((f.is_absolute() ? f : dir / f).lexically_normal().string());
  }
  TimeSeries s{path, {}};
  for (auto& [t, parts] : byTime) {
    SeriesStep step;
    step.time = t;
    for (auto& [p, files] : parts) step.files.insert(step.files.end(), files.begin(), files.end());
    s.steps.push_back(std::move(step));
  }
  if (s.steps.empty()) throw DataError(path + ": the collection has no <DataSet> entries");
  return s;
}

TimeSeries ReadExodusTimes(const std::string& path) {
  CheckReadable(path);
  CheckNetcdfComplete(path);
  QuietVtk quiet;
  MuteStderr mute;
  vtkNew<vtkExodusIIReader> reader;
  quiet.Watch(reader);
  reader->SetFileName(path.c_str());
  reader->UpdateInformation();
  quiet.Check(path);
  TimeSeries s{path, {}};
  vtkInformation* info = reader->GetOutputInformation(0);
  const auto key = vtkStreamingDemandDrivenPipeline::TIME_STEPS();
  const int n = info && info->Has(key) ? info->Length(key) : 0;
  const double* times = n > 0 ? info->Get(key) : nullptr;
  for (int k = 0; k < n; ++k) s.steps.push_back(SeriesStep{times[k], {path}, k});
  if (s.steps.empty()) s.steps.push_back(SeriesStep{0.0, {path}, 0});
  return s;
}

// The conversion of a valid pattern: prefix, the conversion itself, suffix.
struct PatternParts {
  std::string prefix, conversion, suffix;
};

PatternParts SplitPattern(const std::string& pattern, const std::string& origin) {
  static const std::regex kConversion(R"(%0?[0-9]{0,2}[diu])");
  PatternParts parts;
  int conversions = 0;
  std::string* into = &parts.prefix;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      *into += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      *into += '%';
      ++i;
      continue;
    }
    std::smatch m;
    const std::string rest = pattern.substr(i);
    if (!std::regex_search(rest, m, kConversion, std::regex_constants::match_continuous))
      throw UsageError(origin + ": '" + pattern + "': only an integer conversion (%d, %05d, %i, %u) may follow '%'");
    if (++conversions > 1) throw UsageError(origin + ": '" + pattern + "': more than one integer conversion");
    parts.conversion = m.str();
    i += m.length() - 1;
    into = &parts.suffix;
  }
  if (conversions == 0) throw UsageError(origin + ": '" + pattern + "': no integer conversion (e.g. %05d)");
  return parts;
}

// A pattern's existing files: the directory of its first file name, listed.
TimeSeries ReadPattern(const std::string& path) {
  CheckFilePattern(path, "mesh");
  const fs::path dirPart = fs::path(path).parent_path();
  if (IsFilePattern(dirPart.string())) throw UsageError("mesh: '" + path + "': the pattern must be in the file name, not a directory");
  const PatternParts parts = SplitPattern(fs::path(path).filename().string(), "mesh");
  const fs::path dir = dirPart.empty() ? fs::path(".") : dirPart;
  std::map<long long, std::string> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= parts.prefix.size() + parts.suffix.size() || name.compare(0, parts.prefix.size(), parts.prefix) ||
        name.compare(name.size() - parts.suffix.size(), parts.suffix.size(), parts.suffix))
      continue;
    const std::string digits = name.substr(parts.prefix.size(), name.size() - parts.prefix.size() - parts.suffix.size());
    if (digits.empty() || digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    const long long n = std::atoll(digits.c_str());
    if (fs::path(FormatFilePattern(path, n)).filename().string() != name) continue;  // e.g. 7 for %04d
    found[n] = (dirPart.empty() ? fs::path(name) : dirPart / name).string();
  }
  if (ec) throw DataError(path + ": cannot list " + dir.string() + ": " + ec.message());
  if (found.empty()) throw DataError(path + ": no file matches the pattern in " + dir.string());
  TimeSeries s{path, {}};
  for (auto& [n, file] : found) {
    if (Extension(file) == ".pvd" || IsFilePattern(file)) throw UsageError("mesh: '" + path + "': a pattern of .pvd files is not supported");
    s.steps.push_back(SeriesStep{double(n), {file}, -1});
  }
  return s;
}

}  // namespace

bool IsFilePattern(const std::string& path) {
  for (size_t i = 0; i < path.size(); ++i)
    if (path[i] == '%') {
      if (i + 1 < path.size() && path[i + 1] == '%') ++i;
      else return true;
    }
  return false;
}

void CheckFilePattern(const std::string& pattern, const std::string& origin) { SplitPattern(pattern, origin); }

std::string FormatFilePattern(const std::string& pattern, long long n) {
  const PatternParts parts = SplitPattern(pattern, "pattern");
  std::string conversion = parts.conversion;
  conversion.insert(conversion.size() - 1, "ll");
  char digits[64];
  if (conversion.back() == 'u') std::snprintf(digits, sizeof digits, conversion.c_str(), (unsigned long long)n);
  else std::snprintf(digits, sizeof digits, conversion.c_str(), n);
  return parts.prefix + digits + parts.suffix;
}

TimeSeries OpenTimeSeries(const std::string& path) {
  if (IsFilePattern(path)) return ReadPattern(path);
  const std::string ext = Extension(path);
  if (ext == ".pvd") return ReadPvd(path);
  if (ext == ".e" || ext == ".exo" || ext == ".ex2") return ReadExodusTimes(path);
  FormatOf(path);  // DataError for an unknown format
  return TimeSeries{path, {SeriesStep{0.0, {path}, -1}}};
}

}  // namespace pbvr
