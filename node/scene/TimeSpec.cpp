#include "node/scene/TimeSpec.h"

#include <cmath>
#include <regex>

#include <nlohmann/json.hpp>

#include "node/scene/Scene.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using nlohmann::json;

[[noreturn]] void Fail(const std::string& origin, const std::string& what) { throw UsageError(origin + ": " + what); }

TimeSpec::Item ParseItem(const json& j, const std::string& origin) {
  TimeSpec::Item item;
  if (j.is_number_integer()) {
    if (j.is_number_unsigned() ? j.get<uint64_t>() >= uint64_t(kMaxCount) : j.get<int64_t>() < 0)
      Fail(origin, "a step index must be an integer in [0, " + std::to_string(kMaxCount) + ") (got " + j.dump() + ")");
    item.index = j.get<int64_t>();
  } else if (j.is_number_float()) {
    item.isValue = true;
    item.value = j.get<double>();
    if (!std::isfinite(item.value)) Fail(origin, "a time value must be finite");
  } else {
    Fail(origin, "expected a step index (integer), a time value (number with a fraction, e.g. 0.5 or 2.0), a list "
                 "of these, \"all\" or {\"first\": i, \"last\": j, \"stride\": k}");
  }
  return item;
}

int64_t RangeKey(const json& r, const char* key, int64_t fallback, int64_t min, const std::string& origin) {
  if (!r.contains(key)) return fallback;
  const json& v = r[key];
  if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<uint64_t>() >= uint64_t(kMaxCount)) ||
      v.get<int64_t>() < min)
    Fail(origin + "." + key, "must be an integer in [" + std::to_string(min) + ", " + std::to_string(kMaxCount) +
                                 ") (got " + v.dump() + ")");
  return v.get<int64_t>();
}

}  // namespace

TimeSpec ParseTimeSpec(const json& j, const std::string& origin) {
  TimeSpec spec;
  if (j.is_string()) {
    if (j.get<std::string>() != "all") Fail(origin, "the only string is \"all\" (got " + j.dump() + ")");
    spec.all = true;
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "first" && it.key() != "last" && it.key() != "stride") Fail(origin + "." + it.key(), "unknown key");
    spec.isRange = true;
    spec.first = RangeKey(j, "first", 0, 0, origin);
    spec.last = RangeKey(j, "last", -1, 0, origin);
    spec.stride = RangeKey(j, "stride", 1, 1, origin);
    if (spec.last >= 0 && spec.last < spec.first)
      Fail(origin, "last (" + std::to_string(spec.last) + ") is before first (" + std::to_string(spec.first) + ")");
  } else if (j.is_array()) {
    if (j.empty()) Fail(origin, "an empty list selects no step");
    if (j.size() > size_t(kMaxCount)) Fail(origin, "at most " + std::to_string(kMaxCount) + " entries");
    spec.listed = true;
    for (size_t i = 0; i < j.size(); ++i) spec.items.push_back(ParseItem(j[i], origin + "[" + std::to_string(i) + "]"));
  } else {
    spec.items.push_back(ParseItem(j, origin));
  }
  return spec;
}

TimeSpec ParseTimeFlag(const std::string& text) {
  const std::string origin = "--time";
  if (text == "all") return ParseTimeSpec(json("all"), origin);
  std::smatch m;
  if (std::regex_match(text, m, std::regex(R"((\d{1,7}):(\d{0,7})(?::(\d{1,7}))?)"))) {
    json r = {{"first", std::stoll(m[1])}};
    if (m[2].length() > 0) r["last"] = std::stoll(m[2]);
    if (m[3].matched) r["stride"] = std::stoll(m[3]);
    return ParseTimeSpec(r, origin);
  }
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception&) {
    Fail(origin, "expected a step index, a time value, \"all\", I:J[:K], a JSON list or {\"first\": i, \"last\": j, "
                 "\"stride\": k} (got '" + text + "')");
  }
  return ParseTimeSpec(j, origin);
}

std::vector<size_t> SelectSteps(const TimeSpec& spec, const std::vector<double>& times, const std::string& origin) {
  const int64_t n = int64_t(times.size());
  const std::string count = std::to_string(n) + " step" + (n == 1 ? "" : "s") + ", 0-" + std::to_string(n - 1);
  std::vector<size_t> steps;
  if (spec.all) {
    for (int64_t i = 0; i < n; ++i) steps.push_back(size_t(i));
    return steps;
  }
  if (spec.isRange) {
    const int64_t last = spec.last < 0 ? n - 1 : spec.last;
    if (spec.first >= n || last >= n)
      Fail(origin, "range " + std::to_string(spec.first) + "-" + std::to_string(last) + " is past the series' end (" +
                       count + ")");
    for (int64_t i = spec.first; i <= last; i += spec.stride) steps.push_back(size_t(i));
    return steps;
  }
  for (size_t i = 0; i < spec.items.size(); ++i) {
    const TimeSpec::Item& item = spec.items[i];
    if (!item.isValue) {
      const std::string where = spec.items.size() > 1 || spec.listed ? origin + "[" + std::to_string(i) + "]" : origin;
      if (item.index >= n) Fail(where, "step " + std::to_string(item.index) + " does not exist (" + count + ")");
      steps.push_back(size_t(item.index));
      continue;
    }
    size_t best = 0;  // the nearest step; the earlier one on a tie
    for (size_t i = 1; i < times.size(); ++i)
      if (std::abs(times[i] - item.value) < std::abs(times[best] - item.value)) best = i;
    steps.push_back(best);
  }
  return steps;
}

}  // namespace pbvr
