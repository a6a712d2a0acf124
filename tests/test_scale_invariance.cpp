// Scale-free numerics (node/model/LocalUnits.h), end to end through the pbvr binary: an image must
// not change when the mesh is translated (with the camera), scaled together with unit_distance and
// camera, or its field scaled together with the transfer function's range, from 1e-30 to 1e30; and
// what float or double cannot hold is a one-line error with the right exit code.
//
// The bound. The host maps every length and field value into local units in double before any
// float maths, so a scaled scene hands the kernels the floats of the unit scene, up to the double
// rounding of the scaling itself (relative 1e-16, which moves a float input only when it lies
// within 1e-16 of a float rounding boundary). With the same seed the images are then identical,
// or differ in the few particles whose pixel or count such a rounding flip moves. That is not a
// random quantity, so the test asserts the tight bound: E (eq. 17, `pbvr compare`) at most 2 % of
// the noise E between two unit renders with different seeds (E_noise, measured here; over 64x64
// pixels its relative spread is about 1 / sqrt(pixels) ~ 2 %, so 0.02 E_noise sits 49 standard
// deviations below it: no false alarm from the reference at any practical rate, for all 24
// comparisons of the sweep together). Whether the bytes are identical is printed with the table
// (docs/performance.md#scale-invariance); without local units the small and large scales rendered
// black, far above the bound.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kW = 64, kH = 64, kPasses = 16;
constexpr double kBoundFraction = 0.02;  // of E_noise (see above)

// How a variant of the unit scene is made: world x -> scale * x + shift (each axis), field
// f -> fieldScale * f (with the range), unit_distance and camera moved alike.
struct Variant {
  double scale = 1, shift = 0, fieldScale = 1;
  bool parallel = false;
  bool rangeFromData = false;  // no transfer_function.range: the field's own (scaled) range
};

// The unit mesh: [0, 1]^3 in 3^3 cubes of mixed kinds (hex, tets, wedges, pyramids), field
// f = 0.15 + 0.5 x + 0.25 y + 0.1 z, coordinates and field in double.
vtkSmartPointer<vtkUnstructuredGrid> VariantMesh(const Variant& v) {
  auto grid = MakeBoxMesh(Box{}, 3, 3, 3, CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.15, {0.5, 0.25, 0.1});
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(grid->GetNumberOfPoints());
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
    double x[3];
    grid->GetPoint(p, x);
    for (double& c : x) c = v.scale * c + v.shift;
    points->SetPoint(p, x);
  }
  grid->SetPoints(points);
  auto* f = vtkDoubleArray::SafeDownCast(grid->GetPointData()->GetArray("f"));
  for (vtkIdType p = 0; p < f->GetNumberOfTuples(); ++p) f->SetValue(p, v.fieldScale * f->GetValue(p));
  return grid;
}

nlohmann::json VariantScene(const Variant& v, int seed) {
  auto at = [&](double x) { return v.scale * x + v.shift; };
  nlohmann::json scene = {
      {"mesh", "mesh.vtu"},
      {"field", "f"},
      {"image", {{"width", kW}, {"height", kH}, {"background", {0.1, 0.1, 0.15}}}},
      {"camera",
       {{"position", {at(1.4), at(1.1), at(2.9)}},
        {"focal_point", {at(0.5), at(0.5), at(0.5)}},
        {"view_up", {0, 1, 0}},
        {"view_angle", 30},
        {"parallel_projection", v.parallel},
        {"parallel_scale", 0.75 * v.scale}}},
      {"transfer_function",
       {{"RGBPoints", {0, 0.1, 0.2, 0.9, 0.5, 0.9, 0.9, 0.9, 1, 0.9, 0.1, 0.1}},
        {"Points", {0, 0.1, 0.5, 0, 0.6, 0.5, 0.5, 0, 1, 0.9, 0.5, 0}},
        {"unit_distance", 0.2 * v.scale}}},
      {"render", {{"passes", kPasses}, {"seed", int(TestSeed(uint32_t(seed)) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
  if (!v.rangeFromData) scene["transfer_function"]["range"] = {0.0, v.fieldScale};
  return scene;
}

// Renders the variant into dir/NAME.exr; returns the run.
RunResult Render(const std::string& dir, const Variant& v, int seed, const std::string& name) {
  const std::string sub = dir + "/" + name;
  std::filesystem::create_directories(sub);
  WriteMesh(VariantMesh(v), sub + "/mesh.vtu");
  return RenderScene(sub, VariantScene(v, seed), "out.exr");
}

// `pbvr compare a b`: E of eq. 17 (0-255 scale); NaN when the run fails.
double CompareE(const std::string& a, const std::string& b) {
  const RunResult r = RunPbvr({"compare", a, b});
  double e = NAN;
  if (r.exitCode != 0 || std::sscanf(r.out.c_str(), "E %lf", &e) != 1) {
    ADD_FAILURE() << r.command << "\n" << r.out << r.err;
    return NAN;
  }
  return e;
}

std::string Factor(double f) {
  std::ostringstream s;
  s << f;
  return s.str();
}

const std::vector<double> kDecades = {1e-30, 1e-20, 1e-10, 1, 1e10, 1e20, 1e30};

TEST(ScaleInvariance, SweepTranslationScaleAndFieldScale) {
  const std::string dir = MakeTempDir("scale-invariance");
  const int seed = 4242;
  ASSERT_EQ(Render(dir, Variant{}, seed, "unit").exitCode, 0);
  ASSERT_EQ(Render(dir, Variant{}, seed + 1, "unit-seed2").exitCode, 0);
  Variant parallelUnit;
  parallelUnit.parallel = true;
  ASSERT_EQ(Render(dir, parallelUnit, seed, "unit-parallel").exitCode, 0);
  const std::string unit = dir + "/unit/out.exr", unitParallel = dir + "/unit-parallel/out.exr";
  const double noise = CompareE(unit, dir + "/unit-seed2/out.exr");
  ASSERT_GT(noise, 0.1) << "two seeds should differ by their noise";
  const double bound = kBoundFraction * noise;

  struct Row {
    std::string kind;
    double factor;
    double e;
    bool identical;
  };
  std::vector<Row> rows;
  auto check = [&](const std::string& kind, double factor, const Variant& v, const std::string& reference) {
    const std::string name = kind + "-" + Factor(factor);
    const RunResult r = Render(dir, v, seed, name);
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    const double e = CompareE(reference, dir + "/" + name + "/out.exr");
    rows.push_back({kind, factor, e, ReadBytes(reference) == ReadBytes(dir + "/" + name + "/out.exr")});
    EXPECT_LE(e, bound) << kind << " " << factor << ": E " << e << " against the unit render, noise E " << noise;
  };
  for (double f : kDecades) {
    if (f == 1) continue;
    Variant scaled;
    scaled.scale = f;
    check("scale", f, scaled, unit);
    scaled.parallel = true;
    check("scale-parallel", f, scaled, unitParallel);
    Variant field;
    field.fieldScale = f;
    check("field", f, field, unit);
    // Translation by t; where t > 1e6 the mesh is also scaled to extent t / 1e6, so that double
    // still resolves it (a unit mesh at 1e30 is one point in double).
    Variant moved;
    moved.shift = f;
    moved.scale = std::max(1.0, f * 1e-6);
    check("translate", f, moved, unit);
  }
  std::printf("scale invariance sweep: E (eq. 17, 0-255) against the unit render; noise E (other seed) %.4f, "
              "bound %.4f\n", noise, bound);
  std::printf("%-16s %-8s %-10s %s\n", "kind", "factor", "E", "bytes");
  for (const Row& r : rows)
    std::printf("%-16s %-8s %-10.6f %s\n", r.kind.c_str(), Factor(r.factor).c_str(), r.e,
                r.identical ? "identical" : "differ");
}

// The field's own range (no transfer_function.range) scales with the field.
TEST(ScaleInvariance, FieldScaleWithDataRange) {
  const std::string dir = MakeTempDir("scale-invariance-data-range");
  const int seed = 77;
  Variant unit;
  unit.rangeFromData = true;
  ASSERT_EQ(Render(dir, unit, seed, "unit").exitCode, 0);
  ASSERT_EQ(Render(dir, unit, seed + 1, "unit-seed2").exitCode, 0);
  const double noise = CompareE(dir + "/unit/out.exr", dir + "/unit-seed2/out.exr");
  for (double f : {1e-38, 1e-30, 1e30, 1e38}) {
    Variant v = unit;
    v.fieldScale = f;
    const std::string name = "field-" + Factor(f);
    const RunResult r = Render(dir, v, seed, name);
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    EXPECT_LE(CompareE(dir + "/unit/out.exr", dir + "/" + name + "/out.exr"), kBoundFraction * noise) << f;
  }
}

// ---------------------------------------------------------------------------------------------
// What float or double cannot hold: one line, the right exit code.

TEST(ScaleInvariance, ExtentOverflowingDoubleIsAnInputError) {
  const std::string dir = MakeTempDir("scale-overflow");
  // Points in [-1.7e308, 1.7e308]: each finite, the extent (3.4e308) beyond double.
  auto grid = VariantMesh(Variant{});
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
    double x[3];
    grid->GetPoint(p, x);
    for (double& c : x) c = (2 * c - 1) * 1.7e308;
    grid->GetPoints()->SetPoint(p, x);
  }
  std::filesystem::create_directories(dir + "/run");
  WriteMesh(grid, dir + "/run/mesh.vtu");
  nlohmann::json scene = VariantScene(Variant{}, 1);
  scene["camera"] = nullptr;
  scene.erase("camera");
  const RunResult r = RenderScene(dir + "/run", scene, "out.png");
  ExpectError(r, 3, {"extent overflows double"});
}

TEST(ScaleInvariance, UnitDistanceBeyondFloatAtTheMeshScaleIsASceneError) {
  const std::string dir = MakeTempDir("scale-unit-distance");
  std::filesystem::create_directories(dir + "/run");
  WriteMesh(VariantMesh(Variant{}), dir + "/run/mesh.vtu");
  nlohmann::json scene = VariantScene(Variant{}, 1);
  scene["transfer_function"]["unit_distance"] = 1e-30;
  ExpectError(RenderScene(dir + "/run", scene, "out.png"), 2, {"transfer_function.unit_distance"});
}

TEST(ScaleInvariance, CameraBeyondFloatAtTheMeshScaleIsASceneError) {
  const std::string dir = MakeTempDir("scale-camera");
  std::filesystem::create_directories(dir + "/run");
  WriteMesh(VariantMesh(Variant{}), dir + "/run/mesh.vtu");
  nlohmann::json scene = VariantScene(Variant{}, 1);
  scene["camera"]["position"] = {0.5, 0.5, 1e30};
  ExpectError(RenderScene(dir + "/run", scene, "out.png"), 2, {"camera"});
}

TEST(ScaleInvariance, FieldRangeWiderThanDoubleIsAnError) {
  const std::string dir = MakeTempDir("scale-field-width");
  std::filesystem::create_directories(dir + "/run");
  auto grid = VariantMesh(Variant{});
  auto* f = vtkDoubleArray::SafeDownCast(grid->GetPointData()->GetArray("f"));
  f->SetValue(0, -1.7e308);
  f->SetValue(1, 1.7e308);
  WriteMesh(grid, dir + "/run/mesh.vtu");
  Variant fromData;
  fromData.rangeFromData = true;
  // The data's range: an input-data error.
  ExpectError(RenderScene(dir + "/run", VariantScene(fromData, 1), "out.png"), 3, {"width overflows double"});
  // The scene's range: a scene error.
  nlohmann::json scene = VariantScene(Variant{}, 1);
  scene["transfer_function"]["range"] = {-1.7e308, 1.7e308};
  ExpectError(RenderScene(dir + "/run", scene, "out.png"), 2, {"transfer_function.range", "width overflows double"});
  // With a sane range the same data render (values far outside the range are clamped to its ends).
  scene["transfer_function"]["range"] = {0.0, 1.0};
  const RunResult ok = RenderScene(dir + "/run", scene, "out.png");
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}

// A constant field without a range: the range is widened as ParaView's AdjustRange does, so the
// field sits at the first control point: a homogeneous medium of that point's colour and opacity.
// Checked against the analytic slab, whatever the constant's magnitude.
TEST(ScaleInvariance, ConstantFieldWithoutRangeRendersTheFirstControlPoint) {
  const Vec3 lo{-2, -2, -0.5}, hi{2, 2, 0.5};
  const std::array<double, 3> c0{0.9, 0.5, 0.1}, bg{0.1, 0.3, 0.6};
  const double alpha0 = 0.6, d = 0.5;
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.parallel = true;
  cam.parallelScale = 1.0;
  const std::vector<int> pixels = InteriorPixels(cam, 32, 32, lo, hi, 2);
  ASSERT_FALSE(pixels.empty());
  const Rgba expected = HomogeneousPixel(-std::log(1 - alpha0) / d, 1.0, c0, bg);
  // Bonferroni over the 4 magnitudes x 3 channels = 12 comparisons at family-wise 1e-3: |z| < 3.9.
  // (1e-4 covers float rounding of the closed form, far below the SE of about 1e-3.)
  const double kZ = BonferroniZ(1e-3, 12);
  for (double value : {0.0, 1e-38, 3.0, 1e30}) {
    const std::string dir = MakeTempDir("constant-field");
    auto grid = MakeBoxMesh(Box{lo, hi}, 4, 4, 2, CubeSplit::kSixTets);
    AddLinearPointField(grid, "f", value, {0, 0, 0});
    WriteMesh(grid, dir + "/slab.vtu");
    TfModel tf;
    tf.rgbPoints = {0, c0[0], c0[1], c0[2], 1, 0.1, 0.1, 0.9};
    tf.points = {0, alpha0, 0.5, 0, 1, 0.0, 0.5, 0};
    tf.writeRange = false;
    tf.unitDistance = d;
    const RunResult r = RenderScene(dir, FieldScene("slab.vtu", 32, 32, bg, cam, tf, 64, 900 + int(std::log10(value + 1))), "out.exr");
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    const Image img = ReadImage(dir + "/out.exr");
    for (int ch = 0; ch < 3; ++ch) {
      std::vector<Rgba> want(size_t(32 * 32), expected);
      const MeanSe s = ResidualStats(img, want, pixels, ch);
      EXPECT_LE(std::fabs(s.mean), kZ * s.se + 1e-4) << "value " << value << " channel " << ch << ": " << Describe(s);
    }
  }
}

}  // namespace
}  // namespace pbvr::test
