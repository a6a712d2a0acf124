#include "node/model/PresetLibrary.h"

#include <cstddef>

namespace pbvr {

extern const char* const kBuiltinPresetJson[];  // generated/PresetData.cpp (cmake/EmbedPresets.cmake)
extern const size_t kBuiltinPresetCount;

namespace {

// Each embedded file holds a one-object ParaView export: [{...}].
const std::vector<nlohmann::json>& Presets() {
  static const std::vector<nlohmann::json> presets = [] {
    std::vector<nlohmann::json> out;
    for (size_t i = 0; i < kBuiltinPresetCount; ++i) {
      nlohmann::json doc = nlohmann::json::parse(kBuiltinPresetJson[i]);
      for (nlohmann::json& p : doc) out.push_back(std::move(p));
    }
    return out;
  }();
  return presets;
}

}  // namespace

const nlohmann::json* FindBuiltinPreset(const std::string& name) {
  for (const nlohmann::json& p : Presets())
    if (p.value("Name", "") == name) return &p;
  return nullptr;
}

std::vector<std::string> BuiltinPresetNames() {
  std::vector<std::string> names;
  for (const nlohmann::json& p : Presets()) names.push_back(p.value("Name", ""));
  return names;
}

}  // namespace pbvr
