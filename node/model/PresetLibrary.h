// The built-in colour-map presets: ParaView's standard colour maps under ParaView's names, embedded
// from share/pbvr/presets (written from ParaView 5.11 by scripts/extract-paraview-presets.py).
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbvr {

// The preset named `name` (ParaView's spelling, e.g. "Viridis (matplotlib)"), a colour-map object
// with Name, ColorSpace, NanColor and RGBPoints; nullptr when there is none.
const nlohmann::json* FindBuiltinPreset(const std::string& name);
// All built-in names, in the order of share/pbvr/presets.
std::vector<std::string> BuiltinPresetNames();

}  // namespace pbvr
