// TransferFunction: scene/preset parsing, ParaView rescaling and midpoints, the refined tau~ table,
// colour spaces (against values from vtkColorTransferFunction) and the range-max culling query.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <vtkNew.h>
#include <vtkPiecewiseFunction.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "node/device/DeviceMath.h"
#include "pbvr/Error.hpp"
#include "node/model/TransferFunction.h"

namespace pbvr {
namespace {

using Json = nlohmann::json;

TransferFunctionSpec Parse(const std::string& text, const std::string& dir = ".") {
  return ParseTransferFunction(Json::parse(text), dir);
}

// The UsageError message of parsing `text` ("" when it parses).
std::string ParseError(const std::string& text, const std::string& dir = ".") {
  try {
    Parse(text, dir);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

std::string TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "pbvr_tf_XXXXXX").string();
  EXPECT_NE(mkdtemp(pattern.data()), nullptr);
  return pattern;
}

void WriteFile(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

constexpr const char* kGrey = R"("RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1])";

TEST(TransferFunctionParse, ReadsAllKeys) {
  TransferFunctionSpec s = Parse(std::string("{") + kGrey + R"(, "Points": [0, 0, 0.5, 0, 1, 0.5, 0.5, 0],
      "range": [2, 4], "unit_distance": 0.25, "opacity_semantics": "attenuation", "ColorSpace": "CIELAB"})");
  EXPECT_EQ(s.rgbPoints.size(), 8u);
  EXPECT_EQ(s.points, (std::vector<double>{0, 0, 0.5, 0, 1, 0.5, 0.5, 0}));
  ASSERT_TRUE(s.range);
  EXPECT_EQ((*s.range)[0], 2.0);
  EXPECT_EQ((*s.range)[1], 4.0);
  EXPECT_EQ(s.unitDistance, 0.25);
  EXPECT_EQ(s.semantics, OpacitySemantics::kAttenuation);
  EXPECT_EQ(s.colorSpace, "Lab");
}

TEST(TransferFunctionParse, Defaults) {
  TransferFunctionSpec s = Parse(std::string("{") + kGrey + "}");
  EXPECT_TRUE(s.points.empty());
  EXPECT_FALSE(s.range);
  EXPECT_EQ(s.unitDistance, 1.0);
  EXPECT_EQ(s.semantics, OpacitySemantics::kOpacity);
  EXPECT_EQ(s.colorSpace, "RGB");
}

TEST(TransferFunctionParse, ErrorsNameKeyAndIndex) {
  const std::string g = std::string("{") + kGrey + ", ";
  struct Case {
    std::string json, message;
  } cases[] = {
      {g + R"("foo": 1})", "transfer_function: unknown key 'foo'"},
      {R"({"Points": [0, 0, 0.5, 0]})", "transfer_function: missing RGBPoints"},
      {R"({"RGBPoints": []})", "transfer_function.RGBPoints"},
      {R"({"RGBPoints": [0, 1, 1]})", "transfer_function.RGBPoints: length 3"},
      {R"({"RGBPoints": [0, 1, 1, "x"]})", "transfer_function.RGBPoints[0]: entry 3 is not a number"},
      {R"({"RGBPoints": 5})", "transfer_function.RGBPoints: expected an array"},
      {R"({"RGBPoints": [0, 0, 0, 0, 1, 0, 1.2, 0]})", "transfer_function.RGBPoints[1]: g 1.2 outside [0, 1]"},
      {R"({"RGBPoints": [0, -0.5, 0, 0]})", "transfer_function.RGBPoints[0]: r -0.5 outside [0, 1]"},
      {R"({"RGBPoints": [1, 0, 0, 0, 0.5, 0, 0, 0]})", "transfer_function.RGBPoints[1]: x 0.5 below the previous x 1"},
      {g + R"("Points": [0, 0, 0.5, 0, 1, 0, 0.5, 0, 2, 1.5, 0.5, 0]})",
       "transfer_function.Points[2]: alpha 1.5 outside [0, 1]"},
      {g + R"("Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0.3]})",
       "transfer_function.Points[1]: sharpness 0.3 not supported (only 0)"},
      {g + R"("Points": [0, 0, 0, 0, 1, 1, 0.5, 0]})", "transfer_function.Points[0]: midpoint 0 outside (0, 1)"},
      {g + R"("Points": [0, 0, 0.5, 0, 1, 1, 1, 0]})", "transfer_function.Points[1]: midpoint 1 outside (0, 1)"},
      {g + R"("Points": [1, 0, 0.5, 0, 0, 1, 0.5, 0]})", "transfer_function.Points[1]: x 0 below the previous x 1"},
      {g + R"("Points": [0, 0, 0.5]})", "transfer_function.Points: length 3"},
      {g + R"("range": [1, 1]})", "transfer_function.range"},
      {g + R"("range": [2, 1]})", "transfer_function.range"},
      {g + R"("range": [0, 1, 2]})", "transfer_function.range: expected [lo, hi]"},
      {g + R"("range": ["a", 1]})", "transfer_function.range: expected [lo, hi]"},
      {g + R"("unit_distance": 0})", "transfer_function.unit_distance"},
      {g + R"("unit_distance": -1})", "transfer_function.unit_distance"},
      {g + R"("unit_distance": "1"})", "transfer_function.unit_distance"},
      {g + R"("opacity_semantics": "density"})", "transfer_function.opacity_semantics"},
      {g + R"("ColorSpace": "Step"})", "transfer_function.ColorSpace: 'Step' not supported"},
      {g + R"("ColorSpace": 3})", "transfer_function.ColorSpace"},
      {g + R"("preset": 3})", "transfer_function.preset"},
      {"[1, 2]", "transfer_function: expected an object"},
  };
  for (const Case& c : cases) {
    std::string message = ParseError(c.json);
    EXPECT_NE(message.find(c.message), std::string::npos) << c.json << " -> '" << message << "'";
  }
}

TEST(TransferFunctionParse, ColorSpaceNames) {
  const std::string g = std::string("{") + kGrey + R"(, "ColorSpace": ")";
  EXPECT_EQ(Parse(g + R"(RGB"})").colorSpace, "RGB");
  EXPECT_EQ(Parse(g + R"(Lab"})").colorSpace, "Lab");
  EXPECT_EQ(Parse(g + R"(CIELAB"})").colorSpace, "Lab");
  EXPECT_EQ(Parse(g + R"(Diverging"})").colorSpace, "Diverging");
  EXPECT_EQ(Parse(g + R"(HSV"})").colorSpace, "HSV");
}

TEST(TransferFunctionParse, PresetFirstObjectAndOverrides) {
  std::string dir = TempDir();
  WriteFile(dir + "/cool.json", R"([{"Name": "Cool", "Creator": "test", "NanColor": [1, 1, 0],
      "ColorSpace": "Diverging", "RGBPoints": [-1, 0, 0, 1, 1, 1, 0, 0],
      "Points": [-1, 0.25, 0.5, 0, 1, 0.75, 0.5, 0]},
      {"Name": "Second", "RGBPoints": [0, 1, 1, 1]}])");
  TransferFunctionSpec s = Parse(R"({"preset": "cool.json"})", dir);
  EXPECT_EQ(s.rgbPoints, (std::vector<double>{-1, 0, 0, 1, 1, 1, 0, 0}));
  EXPECT_EQ(s.points, (std::vector<double>{-1, 0.25, 0.5, 0, 1, 0.75, 0.5, 0}));
  EXPECT_EQ(s.colorSpace, "Diverging");

  s = Parse(R"({"preset": "cool.json", "ColorSpace": "RGB", "Points": [0, 1, 0.5, 0]})", dir);
  EXPECT_EQ(s.colorSpace, "RGB");
  EXPECT_EQ(s.points, (std::vector<double>{0, 1, 0.5, 0}));
  EXPECT_EQ(s.rgbPoints.size(), 8u);

  // A single object, an absolute path.
  WriteFile(dir + "/one.json", R"({"RGBPoints": [0, 0.5, 0.5, 0.5]})");
  EXPECT_EQ(Parse(R"({"preset": ")" + dir + R"(/one.json"})", "/nonexistent").rgbPoints.size(), 4u);
}

TEST(TransferFunctionParse, PresetErrorsNameTheFile) {
  std::string dir = TempDir();
  EXPECT_NE(ParseError(R"({"preset": "missing.json"})", dir).find("missing.json"), std::string::npos);
  WriteFile(dir + "/bad.json", "{not json");
  std::string m = ParseError(R"({"preset": "bad.json"})", dir);
  EXPECT_NE(m.find("transfer_function.preset"), std::string::npos) << m;
  EXPECT_NE(m.find("bad.json"), std::string::npos) << m;
  WriteFile(dir + "/empty.json", "[]");
  EXPECT_NE(ParseError(R"({"preset": "empty.json"})", dir).find("empty.json"), std::string::npos);
  WriteFile(dir + "/nocolour.json", R"([{"Name": "x"}])");
  EXPECT_NE(ParseError(R"({"preset": "nocolour.json"})", dir).find("missing RGBPoints"), std::string::npos);
  WriteFile(dir + "/badcolour.json", R"([{"RGBPoints": [0, 2, 0, 0]}])");
  m = ParseError(R"({"preset": "badcolour.json"})", dir);
  EXPECT_NE(m.find("transfer_function.preset('badcolour.json').RGBPoints[0]: r 2 outside [0, 1]"), std::string::npos) << m;
}

// ---- mapping ---------------------------------------------------------------------------------

TransferFunctionSpec Spec(std::vector<double> rgb, std::vector<double> points,
                          OpacitySemantics semantics = OpacitySemantics::kAttenuation) {
  TransferFunctionSpec s;
  s.rgbPoints = std::move(rgb);
  s.points = std::move(points);
  s.semantics = semantics;
  return s;
}

TEST(TransferFunction, RescalesColourAndOpacitySpansSeparately) {
  // Colour knots span [10, 20], opacity knots [0, 100]; both map onto the range [2, 4].
  TransferFunctionSpec s = Spec({10, 0, 0, 0, 15, 1, 0, 0, 20, 1, 1, 1}, {0, 0, 0.5, 0, 100, 0.8, 0.5, 0});
  s.range = std::array<double, 2>{2, 4};
  TransferFunction tf(s, -100, 100);  // field range ignored when a range is given
  EXPECT_EQ(tf.Range()[0], 2.0);
  EXPECT_EQ(tf.Range()[1], 4.0);
  EXPECT_NEAR(tf.Colour(3.0)[0], 1.0, 1e-6);
  EXPECT_NEAR(tf.Colour(3.0)[1], 0.0, 1e-6);
  EXPECT_NEAR(tf.Colour(3.5)[1], 0.5, 1e-6);
  EXPECT_NEAR(tf.Tau(3.0), 0.4, 1e-6);
  EXPECT_NEAR(tf.Tau(2.5), 0.2, 1e-6);
}

TEST(TransferFunction, UsesFieldRangeWithoutRange) {
  TransferFunction tf(Spec({0, 0, 0, 0, 1, 1, 1, 1}, {0, 0, 0.5, 0, 1, 1, 0.5, 0}), -3, 5);
  EXPECT_EQ(tf.Range()[0], -3.0);
  EXPECT_EQ(tf.Range()[1], 5.0);
  EXPECT_NEAR(tf.Tau(1.0), 0.5, 1e-6);
  EXPECT_NEAR(tf.Colour(-1.0)[2], 0.25, 1e-6);
}

TEST(TransferFunction, ConstantFieldIsWidened) {
  TransferFunction tf(Spec({0, 0, 0, 0, 1, 1, 1, 1}, {0, 0.2, 0.5, 0, 1, 1, 0.5, 0}), 7, 7);
  EXPECT_EQ(tf.Range()[0], 7.0);
  EXPECT_GT(tf.Range()[1], 7.0);
  EXPECT_LT(tf.Range()[1], 7.01);
  EXPECT_NEAR(tf.Tau(7.0), 0.2, 1e-6);  // the value sits at the first control point
  for (float v : tf.Tables().tauV) EXPECT_TRUE(std::isfinite(v));
}

TEST(TransferFunction, SinglePointsAreConstant) {
  TransferFunction tf(Spec({5, 0.2, 0.4, 0.6}, {5, 0.3, 0.5, 0}), 0, 1);
  for (double s : {-1.0, 0.0, 0.5, 1.0, 2.0}) {
    EXPECT_NEAR(tf.Tau(s), 0.3, 1e-7);
    EXPECT_NEAR(tf.Colour(s)[1], 0.4, 1e-7);
  }
}

TEST(TransferFunction, ClampsOutsideTheControlPoints) {
  TransferFunction tf(Spec({0, 0.1, 0.2, 0.3, 1, 0.9, 0.8, 0.7}, {0, 0.25, 0.5, 0, 1, 0.75, 0.5, 0}), 0, 1);
  EXPECT_NEAR(tf.Tau(-5), 0.25, 1e-7);
  EXPECT_NEAR(tf.Tau(1e30), 0.75, 1e-7);
  EXPECT_NEAR(tf.Colour(-5)[0], 0.1, 1e-7);
  EXPECT_NEAR(tf.Colour(7)[2], 0.7, 1e-7);
}

TEST(TransferFunction, DefaultOpacityIsALinearRamp) {
  TransferFunction tf(Spec({0, 1, 1, 1, 1, 1, 1, 1}, {}), 0, 2);
  EXPECT_NEAR(tf.Tau(0.0), 0.0, 1e-7);
  EXPECT_NEAR(tf.Tau(1.0), 0.5, 1e-6);
  EXPECT_NEAR(tf.Tau(2.0), 1.0, 1e-6);
}

TEST(TransferFunction, MidpointsMatchVtkPiecewiseFunction) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    vtkNew<vtkPiecewiseFunction> pf;
    std::vector<double> points;
    double x = 0;
    int n = 2 + trial % 5;
    for (int i = 0; i < n; ++i) {
      double a = U(rng), m = 0.02 + 0.96 * U(rng);
      points.insert(points.end(), {x, a, m, 0});
      pf->AddPoint(x, a, m, 0);
      x += 0.1 + U(rng);
    }
    double xn = points[points.size() - 4];
    TransferFunction tf(Spec({0, 1, 1, 1}, points), 0, xn);
    for (int k = 0; k <= 1000; ++k) {
      double s = xn * k / 1000.0;
      ASSERT_NEAR(tf.Tau(s), pf->GetValue(s), 1e-5) << "trial " << trial << " s " << s;
    }
  }
}

TEST(TransferFunction, MidpointBreakpointIsExact) {
  TransferFunction tf(Spec({0, 1, 1, 1}, {0, 0, 0.25, 0, 1, 1, 0.5, 0}), 0, 1);
  EXPECT_NEAR(tf.Tau(0.25), 0.5, 1e-7);
  EXPECT_NEAR(tf.Tau(0.125), 0.25, 1e-7);
  EXPECT_NEAR(tf.Tau(0.625), 0.75, 1e-7);
}

// Opacity alpha(s) of the spec's points on [0, 1] (midpoint 0.5, points spanning [0, 1]).
double Alpha(const std::vector<double>& q, double s) {
  if (s <= q[0]) return q[1];
  for (size_t i = 4; i < q.size(); i += 4)
    if (s < q[i]) return q[i - 3] + (s - q[i - 4]) / (q[i] - q[i - 4]) * (q[i + 1] - q[i - 3]);
  return q[q.size() - 3];
}

TEST(TransferFunction, OpacityTauWithinRelativeTolerance) {
  const double d = 2.5;
  for (const std::vector<double>& q : {std::vector<double>{0, 0, 0.5, 0, 1, 0.999999, 0.5, 0},
                                       std::vector<double>{0, 0.999999, 0.5, 0, 1, 0, 0.5, 0},
                                       std::vector<double>{0, 0, 0.5, 0, 0.25, 0.2, 0.5, 0, 0.5, 0.9, 0.5, 0,
                                                           0.75, 0.999999, 0.5, 0, 1, 0.5, 0.5, 0}}) {
    TransferFunctionSpec s = Spec({0, 1, 1, 1}, q, OpacitySemantics::kOpacity);
    s.unitDistance = d;
    TransferFunction tf(s, 0, 1);
    EXPECT_LE(tf.Tables().tauS.size(), 8192u);
    double worst = 0.0;
    for (int k = 0; k <= 400000; ++k) {
      double x = static_cast<float>(k / 400000.0);
      double exact = -std::log1p(-Alpha(q, x)) / d;
      if (exact == 0.0) EXPECT_EQ(tf.Tau(x), 0.0);
      else worst = std::max(worst, std::fabs(tf.Tau(x) - exact) / exact);
    }
    EXPECT_LE(worst, 1e-4);
    EXPECT_GT(worst, 1e-6);  // the table is refined, not exact
  }
}

TEST(TransferFunction, AlphaOneIsFinite) {
  TransferFunctionSpec s = Spec({0, 1, 1, 1}, {0, 1, 0.5, 0, 1, 1, 0.5, 0}, OpacitySemantics::kOpacity);
  s.unitDistance = 0.5;
  TransferFunction tf(s, 0, 1);
  EXPECT_NEAR(tf.Tau(0.5), -std::log(1e-6) / 0.5, 1e-4);
  EXPECT_NEAR(tf.MaxTau(0, 1), -std::log(1e-6) / 0.5, 1e-4);
}

TEST(TransferFunction, AttenuationIsAlphaOverDistance) {
  TransferFunctionSpec s = Spec({0, 1, 1, 1}, {0, 0, 0.5, 0, 0.5, 1, 0.5, 0, 1, 0.2, 0.5, 0});
  s.unitDistance = 4;
  TransferFunction tf(s, 0, 1);
  EXPECT_EQ(tf.Tables().tauS.size(), 3u);  // no refinement
  for (int k = 0; k <= 1000; ++k) {
    double x = k / 1000.0;
    EXPECT_NEAR(tf.Tau(x), Alpha(s.points, x) / 4, 1e-7);
  }
}

TEST(TransferFunction, StepsAreRightContinuous) {
  TransferFunction tf(Spec({0, 1, 1, 1}, {0, 0, 0.5, 0, 0.5, 0, 0.5, 0, 0.5, 1, 0.5, 0, 1, 1, 0.5, 0}), 0, 1);
  EXPECT_NEAR(tf.Tau(0.49), 0.0, 1e-7);
  EXPECT_NEAR(tf.Tau(0.5), 1.0, 1e-7);
  EXPECT_NEAR(tf.Tau(0.51), 1.0, 1e-7);
  // The kernels' lookup on duplicate breakpoints: the right value at and after the step.
  const float xs[] = {0.0f, 0.5f, 0.5f, 1.0f}, ys[] = {0.0f, 0.0f, 1.0f, 1.0f};
  EXPECT_EQ(device::PiecewiseLinear(xs, ys, 4, 1, 0, 0.5f), 1.0f);
  EXPECT_EQ(device::PiecewiseLinear(xs, ys, 4, 1, 0, 0.4999f), 0.0f);
  EXPECT_EQ(device::FindSegment(xs, 4, 0.5f), 2);
}

TEST(TransferFunction, TablesAreWellFormed) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(0, 1);
  for (const char* space : {"RGB", "Lab", "Diverging", "HSV"}) {
    for (int trial = 0; trial < 10; ++trial) {
      TransferFunctionSpec s;
      s.semantics = trial % 2 ? OpacitySemantics::kOpacity : OpacitySemantics::kAttenuation;
      s.colorSpace = space;
      for (int i = 0; i < 6; ++i) {
        double x = i < 3 ? i / 5.0 : (i - 1) / 5.0;  // points 2 and 3 share x: steps
        s.rgbPoints.insert(s.rgbPoints.end(), {x, U(rng), U(rng), U(rng)});
        s.points.insert(s.points.end(), {x, trial % 3 ? U(rng) : double(i % 2), 0.5, 0});
      }
      TransferFunction tf(s, -1, 3);
      const TransferTables& t = tf.Tables();
      ASSERT_EQ(t.tauS.size(), t.tauV.size());
      ASSERT_EQ(3 * t.colS.size(), t.colRGB.size());
      EXPECT_LE(t.tauS.size(), 8192u);
      EXPECT_TRUE(std::is_sorted(t.tauS.begin(), t.tauS.end()));
      EXPECT_TRUE(std::is_sorted(t.colS.begin(), t.colS.end()));
      for (float v : t.tauV) EXPECT_TRUE(std::isfinite(v) && v >= 0.0f);
      for (float c : t.colRGB) EXPECT_TRUE(c >= 0.0f && c <= 1.0f);
      EXPECT_EQ(t.tauS.front(), -1.0f);
      EXPECT_EQ(t.tauS.back(), 3.0f);
    }
  }
}

TEST(TransferFunction, TableIsCappedAt8192) {
  std::vector<double> points;
  for (int i = 0; i < 200; ++i) points.insert(points.end(), {double(i), double(i % 2), 0.5, 0});
  TransferFunction tf(Spec({0, 1, 1, 1}, points, OpacitySemantics::kOpacity), 0, 1);
  EXPECT_LE(tf.Tables().tauS.size(), 8192u);
  EXPECT_GT(tf.Tables().tauS.size(), 400u);
  EXPECT_NEAR(tf.Tau(1.0 / 199), -std::log(1e-6), 1e-3);  // knots stay exact
}

// ---- colour spaces ---------------------------------------------------------------------------

struct Golden {
  double x, r, g, b;
};

// Values printed by vtkColorTransferFunction::GetColor (VTK 9.1) for the same two points.
void ExpectColours(const char* space, std::vector<double> rgb, std::initializer_list<Golden> golden) {
  TransferFunctionSpec s = Spec(std::move(rgb), {});
  s.colorSpace = space;
  TransferFunction tf(s, 0, 1);
  for (const Golden& g : golden) {
    std::array<double, 3> c = tf.Colour(g.x);
    EXPECT_NEAR(c[0], g.r, 1e-3) << space << " " << g.x;
    EXPECT_NEAR(c[1], g.g, 1e-3) << space << " " << g.x;
    EXPECT_NEAR(c[2], g.b, 1e-3) << space << " " << g.x;
  }
}

TEST(TransferFunctionColour, MatchesVtk) {
  const std::vector<double> coolWarm{0, 0.230, 0.299, 0.754, 1, 0.706, 0.016, 0.150};
  ExpectColours("Diverging", coolWarm,
                {{0.10, 0.351025, 0.469244, 0.891082}, {0.25, 0.553194, 0.689038, 0.995441},
                 {0.50, 0.865395, 0.865410, 0.865396}, {0.75, 0.958269, 0.603014, 0.481926},
                 {0.90, 0.842222, 0.326598, 0.267290}});
  ExpectColours("Lab", coolWarm,
                {{0.10, 0.355108, 0.281408, 0.690194}, {0.25, 0.466523, 0.253933, 0.596166},
                 {0.50, 0.580618, 0.203233, 0.443999}, {0.75, 0.653951, 0.139185, 0.296940},
                 {0.90, 0.687028, 0.082773, 0.209690}});
  // HSV with HSVWrap off (ParaView's default): red to blue through green.
  ExpectColours("HSV", {0, 1, 0, 0, 1, 0, 0, 1},
                {{0.10, 1, 0.4, 0}, {0.25, 1, 1, 0}, {0.50, 0, 1, 0}, {0.75, 0, 1, 1}, {0.90, 0, 0.4, 1}});
  ExpectColours("HSV", {0, 1, 0.5, 0, 1, 0.2, 0.8, 0.4},
                {{0.10, 0.980000, 0.677425, 0.024500}, {0.25, 0.950000, 0.912891, 0.059375},
                 {0.50, 0.571875, 0.900000, 0.112500}, {0.75, 0.245703, 0.850000, 0.159375},
                 {0.90, 0.184500, 0.820000, 0.279825}});
  ExpectColours("RGB", coolWarm, {{0.5, 0.468, 0.1575, 0.452}});
}

// ---- culling ---------------------------------------------------------------------------------

TEST(TransferFunction, MaxTauMatchesBruteForce) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> points;
    int n = 3 + trial % 7;
    for (int i = 0; i < n; ++i) {
      double x = double(i) / (n - 1);
      points.insert(points.end(), {x, U(rng) < 0.2 ? 1.0 : U(rng), 0.5, 0});
    }
    TransferFunctionSpec s = Spec({0, 1, 1, 1}, points, trial % 2 ? OpacitySemantics::kOpacity : OpacitySemantics::kAttenuation);
    TransferFunction tf(s, 0, 1);
    const TransferTables& t = tf.Tables();
    for (int q = 0; q < 200; ++q) {
      double a = 1.2 * U(rng) - 0.1, b = 1.2 * U(rng) - 0.1;
      double lo = std::min(a, b), hi = std::max(a, b);
      double brute = std::max(tf.Tau(lo), tf.Tau(hi));
      for (size_t i = 0; i < t.tauS.size(); ++i)
        if (t.tauS[i] >= static_cast<float>(lo) && t.tauS[i] <= static_cast<float>(hi)) brute = std::max(brute, tf.Tau(t.tauS[i]));
      for (int k = 0; k <= 100; ++k) EXPECT_LE(tf.Tau(lo + (hi - lo) * k / 100.0), tf.MaxTau(lo, hi));
      EXPECT_DOUBLE_EQ(tf.MaxTau(lo, hi), brute);
      EXPECT_DOUBLE_EQ(tf.MaxTau(hi, lo), brute);
    }
  }
}

TEST(TransferFunction, MaxTauIsConservativeAtSteps) {
  // A step down at 0.5: over [0.3, 0.5] the supremum is the left value.
  TransferFunction tf(Spec({0, 1, 1, 1}, {0, 0, 0.5, 0, 0.5, 1, 0.5, 0, 0.5, 0, 0.5, 0, 1, 0, 0.5, 0}), 0, 1);
  EXPECT_NEAR(tf.MaxTau(0.3, 0.5), 1.0, 1e-7);
  EXPECT_NEAR(tf.MaxTau(0.6, 0.9), 0.0, 1e-7);
  EXPECT_NEAR(tf.MaxTau(0.1, 0.2), 0.4, 1e-6);
  EXPECT_NEAR(tf.MaxTau(-1, -0.5), 0.0, 1e-7);
}

}  // namespace
}  // namespace pbvr
