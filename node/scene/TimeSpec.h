// The scene key "time" (and `--time`): which time steps of a series to render (docs/scene.md).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace pbvr {

struct TimeSpec {
  // One entry of a step index or time value list; a bare index or value is a list of one.
  struct Item {
    bool isValue = false;  // true: a time value, rendered at the nearest step
    int64_t index = 0;
    double value = 0;
  };
  bool all = false;
  bool isRange = false;
  int64_t first = 0, last = -1, stride = 1;  // a range: steps first, first+stride, ... <= last (-1: the last step)
  std::vector<Item> items;
  bool listed = false;  // items came as a JSON list (messages name the entry)
};

// JSON: an integer (step index), a non-integer number (time value: 0.5, 2.0), a list of these,
// "all", or {"first": i, "last": j, "stride": k}. UsageError prefixed with `origin`.
TimeSpec ParseTimeSpec(const nlohmann::json& j, const std::string& origin);
// `--time`: "all", "I:J[:K]" (a range), or the JSON forms above.
TimeSpec ParseTimeFlag(const std::string& text);

// The step indices `spec` selects among steps at `times` (ascending), in the spec's order.
// UsageError (prefixed with `origin`) for an index out of range or an empty selection.
std::vector<size_t> SelectSteps(const TimeSpec& spec, const std::vector<double>& times, const std::string& origin);

}  // namespace pbvr
