// render.opacity "rays" (node/opacity/ProjectedOpacity.h, compositor/OpacityCorrection.h): each pixel's
// opacity from its ray-integrated optical depth, the passes giving only the covered pixels' colour.
// Checked end to end against closed forms of the slab (tests/RenderHarness.h, no renderer code):
// the opacity per pixel to the table's accuracy, the colour of a homogeneous slab to the colour
// quantisation in every pixel (where the passes' own coverage is off by its binomial noise), and a
// linear field's image by its mean residual.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <thread>

#include <vtkDoubleArray.h>
#include <vtkPointData.h>
#include <vtkUnstructuredGrid.h>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kW = 40, kH = 40;
const Vec3 kLo{-2, -2, -0.5}, kHi{2, 2, 0.5};  // a slab of thickness 1 wider than the view
constexpr int kMargin = 2;
// The renderer's tau~ tables are within 1e-4 of tau (docs/scene.md, Extinction); A = 1 - exp(-Lambda).
constexpr double kAlphaTolerance = 5e-4;
// Colours are averaged as 10-bit codes (dithered): each pass's code is within one step of c.
constexpr double kColourTolerance = 1.0 / 1023 + kAlphaTolerance;

CameraModel SlabCamera(bool parallel) {
  CameraModel cam;
  cam.position = {0.3, -0.2, 5};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 1, 0};
  cam.parallel = parallel;
  cam.parallelScale = 1.0;
  cam.viewAngle = 30;
  return cam;
}

struct Rendered {
  Image rays, passes;
};

Rendered RenderBoth(const std::string& dir, const nlohmann::json& scene) {
  Rendered out;
  nlohmann::json s = scene;
  s["render"]["opacity"] = "rays";
  RunResult r = RenderScene(dir, s, "rays.exr");
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  if (r.exitCode == 0) out.rays = ReadImage(dir + "/rays.exr");
  s["render"]["opacity"] = "passes";
  r = RenderScene(dir, s, "passes.exr");
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  if (r.exitCode == 0) out.passes = ReadImage(dir + "/passes.exr");
  return out;
}

using SlabParam = std::tuple<bool /*parallel*/, double /*alpha per unit distance*/, CubeSplit>;
class OpacityRaysSlab : public ::testing::TestWithParam<SlabParam> {};

// A homogeneous slab: every pixel is c (1 - T) + bg T with T = exp(-tau L / cos), exactly, in each
// pixel, after 32 passes (alpha >= 0.5: a pixel no pass covers has probability below 1e-9).
TEST_P(OpacityRaysSlab, HomogeneousSlabIsExactInEveryPixel) {
  const auto [parallel, alpha, split] = GetParam();
  const std::array<double, 3> c{0.9, 0.5, 0.1}, bg{0.1, 0.3, 0.6};
  const std::string dir = MakeTempDir("opacity-slab");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, split);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  WriteMesh(grid, dir + "/slab.vtu");
  const TfModel tf = TfModel::Constant(c, alpha, 1.0, {0.0, 2.0});
  const CameraModel cam = SlabCamera(parallel);
  const Rendered img = RenderBoth(dir, FieldScene("slab.vtu", kW, kH, bg, cam, tf, 32, 5));
  ASSERT_EQ(img.rays.channels, 4);
  ASSERT_EQ(img.passes.channels, 4);
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GE(pixels.size(), size_t(0.8 * kW * kH));
  const double tau = -std::log1p(-alpha);
  double worstRays = 0, worstPasses = 0;
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
    const Rgba e = HomogeneousPixel(tau, t1 - t0, c, bg);
    const int x = p % kW, y = p / kW;
    EXPECT_NEAR(img.rays.At(x, y, 3), e[3], kAlphaTolerance) << "A at pixel " << x << "," << y;
    for (int ch = 0; ch < 3; ++ch) {
      worstRays = std::max(worstRays, std::abs(img.rays.At(x, y, ch) - e[size_t(ch)]));
      worstPasses = std::max(worstPasses, std::abs(img.passes.At(x, y, ch) - e[size_t(ch)]));
    }
  }
  EXPECT_LE(worstRays, kColourTolerance) << dir;
  // The test's power: the passes' coverage alone misses by its binomial noise (sd about
  // |c - bg| sqrt(alpha (1 - alpha) / 32) per pixel, about 0.07 here).
  EXPECT_GT(worstPasses, 10 * kColourTolerance) << dir;
}

INSTANTIATE_TEST_SUITE_P(E2E, OpacityRaysSlab,
                         ::testing::Combine(::testing::Bool(), ::testing::Values(0.5, 0.9),
                                            ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex, CubeSplit::kTwoWedges,
                                                              CubeSplit::kSixPyramids, CubeSplit::kMixed)),
                         [](const ::testing::TestParamInfo<SlabParam>& info) {
                           return std::string(std::get<0>(info.param) ? "Parallel" : "Perspective") + "_Alpha" +
                                  std::to_string(int(std::lround(std::get<1>(info.param) * 100))) + "pct_" +
                                  SplitName(std::get<2>(info.param));
                         });

// The camera on the slab's axis, where the 6-tet split's diagonal faces contain the eye (or, in
// parallel, the view direction): the rays of the pixels on the image's diagonals (or on the
// cells' diagonals) lie in faces that two tets share and must count once. A per pixel as in the
// homogeneous slab above, for the split cubes and the hexahedra.
TEST(OpacityRays, RaysInSharedFacesCountOnce) {
  const std::string dir = MakeTempDir("opacity-faces");
  for (CubeSplit split : {CubeSplit::kSixTets, CubeSplit::kHex, CubeSplit::kSixPyramids}) {
    auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, split);
    AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
    WriteMesh(grid, dir + "/slab.vtu");
    const double alpha = 0.6, tau = -std::log1p(-alpha);
    const TfModel tf = TfModel::Constant({1, 1, 1}, alpha, 1.0, {0.0, 2.0});
    for (bool parallel : {false, true}) {
      CameraModel cam = SlabCamera(parallel);
      cam.position = {0, 0, 5};
      nlohmann::json scene = FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, tf, 4, 1);
      scene["render"]["opacity"] = "rays";
      const RunResult r = RenderScene(dir, scene, "out.exr");
      ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
      const Image img = ReadImage(dir + "/out.exr");
      int wrong = 0;
      for (int p : InteriorPixels(cam, kW, kH, kLo, kHi, kMargin)) {
        const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
        double t0, t1;
        ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
        const double expected = HomogeneousPixel(tau, t1 - t0, {1, 1, 1}, {0, 0, 0})[3];
        wrong += std::abs(img.At(p % kW, p / kW, 3) - expected) > kAlphaTolerance;
      }
      EXPECT_EQ(wrong, 0) << SplitName(split) << (parallel ? ", parallel" : ", perspective") << ": pixels whose A is off ("
                          << dir << ")";
    }
  }
}

// A field varying with depth through a kinked opacity ramp and a colour ramp: A matches the
// closed-form 1 - exp(-integral of tau) per pixel; RGB's mean residual is zero within kSigmas
// standard errors (3 channels x 2 cameras, family-wise false-alarm rate 1e-3, Bonferroni), with a
// spread no larger than the passes' own at the same passes (here the colour varies along the rays,
// so the coverage term that the rays remove is a small part of it).
TEST(OpacityRays, LinearFieldSlabMatchesTheIntegral) {
  const double kSigmas = BonferroniZ(1e-3, 6);
  for (bool parallel : {false, true}) {
    const std::array<double, 3> bg{0.05, 0.1, 0.2};
    const std::string dir = MakeTempDir("opacity-linear");
    auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
    AddLinearPointField(grid, "f", 0.0, {0, 0, 1});  // s = z
    WriteMesh(grid, dir + "/slab.vtu");
    TfModel tf;
    tf.points = {0, 0.05, 0.5, 0, 0.5, 0.95, 0.5, 0, 1, 0.2, 0.5, 0};
    tf.rgbPoints = {0, 1, 0, 0, 0.3, 1, 1, 0, 0.5, 0, 1, 0, 1, 0, 0, 1};
    tf.range = {-0.5, 0.5};
    tf.unitDistance = 0.75;
    const CameraModel cam = SlabCamera(parallel);
    const Rendered img = RenderBoth(dir, FieldScene("slab.vtu", kW, kH, bg, cam, tf, 32, TestSeed(91)));
    ASSERT_EQ(img.rays.channels, 4);
    const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
    ASSERT_GE(pixels.size(), size_t(0.8 * kW * kH));
    auto field = [](const Vec3& x) { return x[2]; };
    std::vector<Rgba> expected(size_t(kW) * kH);
    for (int p : pixels) {
      const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
      double t0, t1;
      ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
      expected[size_t(p)] = ExpectedPixel(ray, t0, t1, field, tf, bg, 2000);
      EXPECT_NEAR(img.rays.At(p % kW, p / kW, 3), expected[size_t(p)][3], kAlphaTolerance) << "A at pixel " << p;
    }
    for (int ch = 0; ch < 3; ++ch) {
      const MeanSe s = ResidualStats(img.rays, expected, pixels, ch);
      const MeanSe sp = ResidualStats(img.passes, expected, pixels, ch);
      EXPECT_LE(std::abs(s.mean), kSigmas * (s.se + 1e-6)) << "channel " << ch << ": " << Describe(s);
      // Never noisier than the passes (per pass: alpha Var(c | covered) against that plus the coverage
      // term alpha (1 - alpha) (C - bg)^2); 10 % covers the spreads' own sampling error (about 2 %).
      EXPECT_LE(s.sd, 1.1 * sp.sd) << "channel " << ch << ": rays " << Describe(s) << ", passes " << Describe(sp);
    }
  }
}

// Hexahedra whose field is trilinear, s = x y / 4 (exact at the nodes and inside, as the particles
// see it), where the tets of a hexahedron interpolate it linearly: A per pixel within the bound of
// that interpolant's error. A hexahedron's trilinear term here is 1/16 of the transfer function's
// range, so each is split into octants (side h = 1/2), where the interpolant errs by at most
// h^2 / 16 in s; along a ray of length l, Lambda then errs by at most max|tau~'| l h^2 / 16.
TEST(OpacityRays, TrilinearFieldInHexahedraWithinItsInterpolationBound) {
  const std::string dir = MakeTempDir("opacity-trilinear");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 1, CubeSplit::kHex);
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfTuples(grid->GetNumberOfPoints());
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
    double x[3];
    grid->GetPoint(p, x);
    f->SetValue(p, x[0] * x[1] / 4);
  }
  grid->GetPointData()->AddArray(f);
  WriteMesh(grid, dir + "/slab.vtu");
  TfModel tf;
  tf.points = {0, 0.1, 0.5, 0, 1, 0.9, 0.5, 0};  // alpha from 0.1 to 0.9 over the range [-1, 1]
  tf.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  tf.range = {-1, 1};
  for (bool parallel : {false, true}) {
    const CameraModel cam = SlabCamera(parallel);
    nlohmann::json scene = FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, tf, 8, 3);
    scene["render"]["opacity"] = "rays";
    const RunResult r = RenderScene(dir, scene, "out.exr");
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    const Image img = ReadImage(dir + "/out.exr");
    const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
    ASSERT_GE(pixels.size(), size_t(0.8 * kW * kH));
    double maxSlope = 0;  // max |d tau / ds| of the model, by differences
    for (double x = -1; x < 1; x += 1e-3) maxSlope = std::max(maxSlope, std::abs(tf.Tau(x + 1e-3) - tf.Tau(x)) / 1e-3);
    auto field = [](const Vec3& x) { return x[0] * x[1] / 4; };
    double worst = 0;
    for (int p : pixels) {
      const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
      double t0, t1;
      ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
      const Rgba e = ExpectedPixel(ray, t0, t1, field, tf, {0, 0, 0}, 4000);
      const double bound = (1 - e[3]) * maxSlope * (t1 - t0) * 0.25 / 16 + kAlphaTolerance;
      const double err = std::abs(img.At(p % kW, p / kW, 3) - e[3]);
      worst = std::max(worst, err / bound);
      EXPECT_LE(err, bound) << "A at pixel " << p << (parallel ? " (parallel)" : " (perspective)") << ": " << img.At(p % kW, p / kW, 3) << " against " << e[3];
    }
    RecordProperty(parallel ? "worst_parallel" : "worst_perspective", std::to_string(worst));
  }
}

// The camera inside the mesh: the cells that cross the near plane count only in front of it, as
// their particles do. Mean A over the image against the passes' coverage at 256 passes (z <= 4.6:
// a false-alarm rate of 4e-6), both views of the slab.
TEST(OpacityRays, CameraInsideTheMeshCountsFromTheNearPlane) {
  const std::string dir = MakeTempDir("opacity-inside");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.2, 0.1, 1});
  WriteMesh(grid, dir + "/slab.vtu");
  TfModel tf = TfModel::Constant({1, 1, 1}, 0.6, 0.5, {-1.0, 1.0});
  CameraModel cam;
  cam.position = {0.1, 0.2, 0.1};
  cam.focalPoint = {0.3, 0.1, -1};
  cam.viewAngle = 60;
  nlohmann::json scene = FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, tf, 256, TestSeed(17));
  const Rendered img = RenderBoth(dir, scene);
  ASSERT_EQ(img.rays.channels, 4);
  std::vector<double> rays, passes;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) rays.push_back(img.rays.At(x, y, 3)), passes.push_back(img.passes.At(x, y, 3));
  const MeanSe r = Summarize(rays), p = Summarize(passes);
  ASSERT_GT(r.mean, 0.05) << "the view should see the slab";
  // The passes' per-pixel noise is binomial: sqrt(A(1-A)/256) <= 1/32; over the image's pixels.
  const double se = std::sqrt(p.mean * (1 - p.mean) / 256 / rays.size()) + 1e-6;
  EXPECT_LE(std::abs(r.mean - p.mean), 4.6 * se) << "rays " << Describe(r) << ", passes " << Describe(p);
}

TEST(OpacityRays, RefusesWhatItCannotRenderAndCountsItsMemory) {
  const std::string dir = MakeTempDir("opacity-refuse");
  auto tets = MakeBoxMesh(Box{kLo, kHi}, 2, 2, 1, CubeSplit::kSixTets);
  AddLinearPointField(tets, "f", 1.0, {0, 0, 0});
  WriteMesh(tets, dir + "/tet.vtu");
  const TfModel tf = TfModel::Constant({1, 1, 1}, 0.5, 1.0, {0.0, 2.0});
  nlohmann::json scene = FieldScene("tet.vtu", 16, 16, {0, 0, 0}, SlabCamera(false), tf, 4, 1);
  scene["render"]["opacity"] = "rays";
  const RunResult ok = RenderScene(dir, scene, "a.png");  // the scene itself renders
  EXPECT_EQ(ok.exitCode, 0) << ok.command << "\n" << ok.err;
  scene["render"]["count"] = "rounding";
  ExpectError(RenderScene(dir, scene, "a.png"), 2, {"render.opacity", "render.count"});
  scene["render"].erase("count");
  ExpectError(RenderScene(dir, scene, "c.png", {"--subpixel-level", "2"}), 2, {"render.opacity", "subpixel_level"});
  // The optical-depth images count in the work budget's memory (8 bytes a pixel per host thread,
  // at least one, and rank 0's total).
  double predicted[2] = {0, 0};
  for (int rays = 0; rays < 2; ++rays) {
    nlohmann::json m = scene;
    m["render"]["opacity"] = rays ? "rays" : "passes";
    const RunResult t = RenderScene(dir, m, "m.png", {"--size", "256x256", "--timings", dir + "/m.json"});
    ASSERT_EQ(t.exitCode, 0) << t.command << "\n" << t.err;
    predicted[rays] = nlohmann::json::parse(ReadBytes(dir + "/m.json")).at("predicted_memory_bytes").get<double>();
  }
  const double perThread = 8.0 * 256 * 256;
  EXPECT_GE(predicted[1] - predicted[0], 2 * perThread);
  EXPECT_LE(predicted[1] - predicted[0], (std::thread::hardware_concurrency() + 1) * perThread);
  scene["render"]["opacity"] = "exact";
  ExpectError(RenderScene(dir, scene, "d.png"), 2, {"render.opacity"});
  scene["render"]["opacity"] = "rays";
  scene["render"]["opacity_rays"] = 0;
  ExpectError(RenderScene(dir, scene, "e.png"), 2, {"render.opacity_rays"});
  EXPECT_FALSE(FileExists(dir + "/b.png") || FileExists(dir + "/c.png") || FileExists(dir + "/e.png"));
}

}  // namespace
}  // namespace pbvr::test
