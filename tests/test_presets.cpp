// Built-in colour-map presets against ParaView: each named preset's colours at 5 points of its span
// equal ParaView 5.11's own evaluation (tests/data/paraview_preset_samples.json, sampled by pvbatch
// with vtkColorTransferFunction::GetColor in scripts/extract-paraview-presets.py). Also preset
// selection by name from a multi-object export, NanColor and the "nan" key.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "node/model/PresetLibrary.h"
#include "node/model/TransferFunction.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using Json = nlohmann::json;

// The colour tables are float and non-RGB spaces are resampled piecewise linearly within 2e-4
// (TransferFunction.cpp); half an 8-bit step is 2e-3.
constexpr double kTolerance = 1e-3;

Json ParaViewSamples() {
  std::ifstream in(std::string(PBVR_SOURCE_DIR) + "/tests/data/paraview_preset_samples.json");
  EXPECT_TRUE(in.good());
  return Json::parse(in);
}

std::string ParseError(const Json& tf, const std::string& dir) {
  try {
    ParseTransferFunction(tf, dir);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

std::string TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "pbvr_presets_XXXXXX").string();
  EXPECT_NE(mkdtemp(pattern.data()), nullptr);
  return pattern;
}

TEST(Presets, TheIssueNamesAreBuiltIn) {
  for (const char* name : {"Cool to Warm", "Viridis (matplotlib)", "Plasma (matplotlib)", "Inferno (matplotlib)", "Jet",
                           "Rainbow Uniform", "Black-Body Radiation", "X Ray", "Blue Orange (divergent)", "Turbo"})
    EXPECT_NE(FindBuiltinPreset(name), nullptr) << name;
  EXPECT_EQ(FindBuiltinPreset("Viridis"), nullptr);  // ParaView's names, exactly
}

TEST(Presets, ColoursMatchParaViewAtFivePoints) {
  const Json table = ParaViewSamples();
  ASSERT_GE(table["presets"].size(), 10u);
  for (const Json& p : table["presets"]) {
    const std::string name = p["name"].get<std::string>();
    const TransferFunctionSpec spec = ParseTransferFunction(Json{{"preset", name}}, ".");
    EXPECT_EQ(spec.colorSpace, p["ColorSpace"].get<std::string>()) << name;
    // The preset's own x span: no rescaling, ParaView's values at ParaView's x.
    const double x0 = spec.rgbPoints.front(), x1 = spec.rgbPoints[spec.rgbPoints.size() - 4];
    const TransferFunction tf(spec, x0, x1);
    ASSERT_EQ(p["samples"].size(), 5u);
    for (const Json& sample : p["samples"]) {
      const double x = sample["x"].get<double>();
      const std::array<double, 3> c = tf.Colour(x);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(c[k], sample["rgb"][k].get<double>(), kTolerance) << name << " at x = " << x << ", channel " << k;
    }
  }
}

TEST(Presets, RescaledOntoTheRange) {
  // ParaView's Rescale: the preset's span maps onto range, so the colour at a fraction f of the
  // range is ParaView's at fraction f of the preset's span.
  const Json table = ParaViewSamples();
  for (const Json& p : table["presets"]) {
    const std::string name = p["name"].get<std::string>();
    const TransferFunctionSpec spec = ParseTransferFunction(Json{{"preset", name}, {"range", {-3.0, 5.0}}}, ".");
    const TransferFunction tf(spec, 0, 1);
    const double x0 = p["samples"][0]["x"].get<double>(), x1 = p["samples"][4]["x"].get<double>();
    for (const Json& sample : p["samples"]) {
      const double f = (sample["x"].get<double>() - x0) / (x1 - x0);
      const std::array<double, 3> c = tf.Colour(-3.0 + 8.0 * f);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(c[k], sample["rgb"][k].get<double>(), kTolerance) << name << " f " << f;
    }
  }
}

TEST(Presets, NanColorFromPresetAndScene) {
  TransferFunctionSpec s = ParseTransferFunction(Json{{"preset", "Cool to Warm"}}, ".");
  EXPECT_EQ(s.nanColor, (std::array<double, 3>{1, 1, 0}));  // ParaView's Cool to Warm NanColor
  EXPECT_EQ(s.nan, NanMode::kError);
  s = ParseTransferFunction(Json{{"preset", "X Ray"}, {"NanColor", {0.0, 0.5, 1.0}}, {"nan", "color"}}, ".");
  EXPECT_EQ(s.nanColor, (std::array<double, 3>{0, 0.5, 1}));
  EXPECT_EQ(s.nan, NanMode::kColor);
  s = ParseTransferFunction(Json{{"preset", "X Ray"}, {"nan", "transparent"}}, ".");
  EXPECT_EQ(s.nan, NanMode::kTransparent);
  EXPECT_NE(ParseError(Json{{"preset", "X Ray"}, {"nan", "grey"}}, ".").find("transfer_function.nan"), std::string::npos);
  EXPECT_NE(ParseError(Json{{"preset", "X Ray"}, {"NanColor", {2, 0, 0}}}, ".").find("transfer_function.NanColor"),
            std::string::npos);
}

TEST(Presets, PickByNameFromAMultiObjectExport) {
  const std::string dir = TempDir();
  std::ofstream(dir + "/maps.json") << R"([{"Name": "First", "RGBPoints": [0, 1, 0, 0, 1, 1, 0, 0], "NanColor": [0, 1, 0]},
      {"Name": "X Ray", "ColorSpace": "Lab", "RGBPoints": [0, 0, 0, 0, 1, 0.5, 0.5, 0.5], "NanColor": [0, 0, 1]}])";
  TransferFunctionSpec s = ParseTransferFunction(Json{{"preset", {{"file", "maps.json"}, {"name", "X Ray"}}}}, dir);
  EXPECT_EQ(s.rgbPoints, (std::vector<double>{0, 0, 0, 0, 1, 0.5, 0.5, 0.5}));
  EXPECT_EQ(s.colorSpace, "Lab");
  EXPECT_EQ(s.nanColor, (std::array<double, 3>{0, 0, 1}));
  s = ParseTransferFunction(Json{{"preset", {{"file", "maps.json"}}}}, dir);  // no name: the first
  EXPECT_EQ(s.rgbPoints[1], 1.0);
  s = ParseTransferFunction(Json{{"preset", {{"name", "Jet"}}}}, dir);  // no file: built-in
  EXPECT_EQ(s.rgbPoints, FindBuiltinPreset("Jet")->at("RGBPoints").get<std::vector<double>>());

  const std::string m = ParseError(Json{{"preset", {{"file", "maps.json"}, {"name", "Y Ray"}}}}, dir);
  EXPECT_NE(m.find("transfer_function.preset.name: no colour map named 'Y Ray'"), std::string::npos) << m;
  EXPECT_NE(m.find("'First', 'X Ray'"), std::string::npos) << m;
  EXPECT_NE(ParseError(Json{{"preset", {{"name", "Viridis"}}}}, dir).find("'Viridis (matplotlib)'"), std::string::npos);
  EXPECT_NE(ParseError(Json{{"preset", "Viridis"}}, dir).find("neither a built-in preset"), std::string::npos);
  EXPECT_NE(ParseError(Json{{"preset", {{"files", "maps.json"}}}}, dir).find("unknown key 'files'"), std::string::npos);
}

}  // namespace
}  // namespace pbvr
