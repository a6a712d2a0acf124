// End-to-end: a slab wider than the view, rendered by the pbvr binary, against the analytic
// emission-absorption integral along each pixel-centre ray.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <tuple>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

// Acceptance |mean residual| <= kSigmas * SE. The file's 232 such comparisons (52 homogeneous
// cases x 4 channels, 4 linear-field cases x 4, attenuation 4, subdivided 4) hold together at a
// family-wise false-alarm rate of 1e-3 (Bonferroni: kSigmas = 4.6); the render seeds come from
// $PBVR_TEST_SEED where set (StatTest.h, scripts/fresh-seeds.sh), else the fixed ones.
constexpr int kComparisons = 232;
const double kSigmas = BonferroniZ(1e-3, kComparisons);
constexpr int kW = 48, kH = 48;   // every pixel of the image lies inside the slab
const Vec3 kLo{-2, -2, -0.5}, kHi{2, 2, 0.5};  // slab: thickness L = 1 along z, 4 x 4 across
constexpr double kL = 1.0;
constexpr int kMargin = 2;        // pixels kept away from the slab's silhouette

CameraModel SlabCamera(bool parallel) {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 1, 0};
  cam.parallel = parallel;
  cam.parallelScale = 1.0;   // view [-1,1]^2, slab [-2,2]^2
  cam.viewAngle = 30;        // at the far face the view is +-1.47, slab +-2
  return cam;
}

nlohmann::json Scene(const TfModel& tf, const CameraModel& cam, std::array<double, 3> bg, int passes,
                     int seed) {
  return FieldScene("slab.vtu", kW, kH, bg, cam, tf, passes, seed);
}

// ---------------------------------------------------------------------------------------------
// Homogeneous slab: constant field, colour c, opacity alpha over unit distance d.
using HomogeneousParam =
    std::tuple<bool /*parallel*/, double /*L/d*/, double /*alpha*/, CubeSplit, const char* /*pass sampling*/>;

class HomogeneousSlab : public ::testing::TestWithParam<HomogeneousParam> {};

TEST_P(HomogeneousSlab, MeanResidualMatchesAnalytic) {
  const auto [parallel, lOverD, alpha, split, sampling] = GetParam();
  const bool independent = std::string(sampling) == "independent";
  const std::array<double, 3> c{0.9, 0.5, 0.1}, bg{0.1, 0.3, 0.6};
  const double d = kL / lOverD;
  const int passes = 32;
  const int seed = 1000 + static_cast<int>(lOverD * 8) * 31 + static_cast<int>(alpha * 10) * 7 +
                   static_cast<int>(split) * 3 + (parallel ? 1 : 0);

  const std::string dir = MakeTempDir("slab");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, split);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  WriteMesh(grid, dir + "/slab.vtu");

  const TfModel tf = TfModel::Constant(c, alpha, d, {0.0, 2.0});
  const CameraModel cam = SlabCamera(parallel);
  nlohmann::json scene = Scene(tf, cam, bg, passes, seed);
  scene["render"]["pass_sampling"] = sampling;
  const RunResult r = RenderScene(dir, scene, "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/out.exr");
  ASSERT_EQ(img.width, kW);
  ASSERT_EQ(img.height, kH);
  ASSERT_EQ(img.channels, 4);

  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GE(pixels.size(), static_cast<size_t>(0.8 * kW * kH)) << "slab should fill the view";

  const double tau = -std::log1p(-alpha) / d;
  std::vector<Rgba> expected(static_cast<size_t>(kW) * kH);
  std::vector<double> modelVar(4, 0.0);  // mean over pixels of the per-pixel variance of the N-pass mean
  const double q = 1.0 / 1023.0;         // 10-bit colour dithering: extra variance <= q^2/4 per hit
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
    const double len = t1 - t0;
    // the contract's path length: L*|dir| (perspective), L (parallel)
    ASSERT_NEAR(len, kL / std::abs(ray.dir[2]), 1e-9);
    expected[p] = HomogeneousPixel(tau, len, c, bg);
    const double T = 1 - expected[p][3];
    for (int ch = 0; ch < 3; ++ch)
      modelVar[ch] += ((c[ch] - bg[ch]) * (c[ch] - bg[ch]) * T * (1 - T) + (1 - T) * q * q / 4) / passes;
    modelVar[3] += T * (1 - T) / passes;
  }
  for (auto& v : modelVar) v /= pixels.size();

  const char* names[4] = {"R", "G", "B", "A"};
  for (int ch = 0; ch < 4; ++ch) {
    const MeanSe s = ResidualStats(img, expected, pixels, ch);
    const double seModel = std::sqrt(modelVar[ch] / pixels.size());
    // SE from the residual spread; the model SE is a floor for the (near-)opaque cases where the
    // residual is almost constant, and 1e-6 covers float rounding.
    const double se = std::max(s.se, seModel) + 1e-6;
    const double scale = ch < 3 ? std::abs(c[ch] - bg[ch]) : 1.0;
    RecordProperty(std::string("z_") + names[ch], std::to_string(s.mean / se));
    EXPECT_LE(std::abs(s.mean), kSigmas * se)
        << names[ch] << " residual " << Describe(s) << " model se " << seModel << "; expected mean "
        << ValueStats(img, pixels, ch).mean - s.mean << " rendered " << ValueStats(img, pixels, ch).mean;
    EXPECT_LT(s.se, 0.01 * scale) << names[ch] << ": SE too large for a meaningful test: " << Describe(s);
    // Independent passes: the residual variance is the binomial one, (c-bg)^2 T(1-T)/N (a renderer
    // repeating its particles across passes would give N times more, a position-dependent bias would
    // add to it). Stratified passes must not do worse. Only where the binomial term dominates.
    if (ch != 1 && ch != 2 && modelVar[ch] * passes > 0.01 * scale * scale) {
      const double ratio = s.sd * s.sd / modelVar[ch];
      RecordProperty(std::string("var_ratio_") + names[ch], std::to_string(ratio));
      if (independent) {
        EXPECT_GT(ratio, 0.75) << names[ch] << " residual variance / binomial model = " << ratio;
      }
      EXPECT_LT(ratio, 1.33) << names[ch] << " residual variance / binomial model = " << ratio;
    }
  }
}

std::string HomogeneousName(const ::testing::TestParamInfo<HomogeneousParam>& info) {
  std::ostringstream o;
  o << (std::get<0>(info.param) ? "Parallel" : "Perspective") << "_LoverD"
    << static_cast<int>(std::get<1>(info.param) * 100) << "pct_Alpha"
    << static_cast<int>(std::lround(std::get<2>(info.param) * 100)) << "pct_" << SplitName(std::get<3>(info.param))
    << "_" << std::get<4>(info.param);
  return o.str();
}

INSTANTIATE_TEST_SUITE_P(
    E2E, HomogeneousSlab,
    ::testing::Combine(::testing::Bool(), ::testing::Values(0.25, 1.0, 4.0), ::testing::Values(0.1, 0.5, 0.9),
                       ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex), ::testing::Values("stratified")),
    HomogeneousName);

// Independent passes: the same model, plus the binomial variance check.
INSTANTIATE_TEST_SUITE_P(
    E2EIndependentPasses, HomogeneousSlab,
    ::testing::Combine(::testing::Bool(), ::testing::Values(0.25, 4.0), ::testing::Values(0.1, 0.9),
                       ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex), ::testing::Values("independent")),
    HomogeneousName);

// ---------------------------------------------------------------------------------------------
// Linear field through the slab (s = z, varying with depth) with a kinked opacity ramp and a
// colour varying with s: against a fine 1D integration of the emission-absorption equation.
using LinearParam = std::tuple<bool /*parallel*/, CubeSplit>;
class LinearFieldSlab : public ::testing::TestWithParam<LinearParam> {};

TEST_P(LinearFieldSlab, MatchesOneDimensionalIntegral) {
  const auto [parallel, split] = GetParam();
  const std::array<double, 3> bg{0.05, 0.1, 0.2};
  const int passes = 32, seed = 77 + (parallel ? 1 : 0) + 2 * static_cast<int>(split);

  const std::string dir = MakeTempDir("slablin");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, split);
  AddLinearPointField(grid, "f", 0.0, {0, 0, 1});  // s = z in [-0.5, 0.5]
  WriteMesh(grid, dir + "/slab.vtu");

  TfModel tf;
  tf.points = {0, 0.05, 0.5, 0, 0.5, 0.95, 0.5, 0, 1, 0.2, 0.5, 0};   // kink at x = 0.5
  tf.rgbPoints = {0, 1, 0, 0, 0.3, 1, 1, 0, 0.5, 0, 1, 0, 1, 0, 0, 1};
  tf.range = {-0.5, 0.5};
  tf.unitDistance = 0.75;
  const CameraModel cam = SlabCamera(parallel);
  const RunResult r = RenderScene(dir, Scene(tf, cam, bg, passes, seed), "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/out.exr");
  ASSERT_EQ(img.width, kW);
  ASSERT_EQ(img.height, kH);
  ASSERT_EQ(img.channels, 4);

  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GE(pixels.size(), static_cast<size_t>(0.8 * kW * kH));
  auto field = [](const Vec3& x) { return x[2]; };

  // Wrong models the test must be able to tell apart from the right one.
  const double tau0 = tf.Tau(-0.5), tau1 = tf.Tau(0.0), tau2 = tf.Tau(0.5);
  auto tauLinear = [&](double s) {  // tau interpolated linearly between the knots' taus
    return s < 0 ? tau0 + (s + 0.5) / 0.5 * (tau1 - tau0) : tau1 + s / 0.5 * (tau2 - tau1);
  };
  TfModel att = tf;
  att.attenuation = true;  // tau = alpha / d

  const int steps = 2000, stepsWrong = 500;  // midpoint rule: relative error O(steps^-2)
  std::vector<Rgba> expected(static_cast<size_t>(kW) * kH), wrongLin(expected.size()),
      wrongAtt(expected.size()), wrongFar(expected.size());
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
    expected[p] = ExpectedPixel(ray, t0, t1, field, tf, bg, steps);
    wrongLin[p] = ExpectedPixel(ray, t0, t1, field, tf, bg, stepsWrong, tauLinear);
    wrongAtt[p] = ExpectedPixel(ray, t0, t1, field, att, bg, stepsWrong);
    // back-to-front mistake (farthest particle instead of nearest): the reversed ray
    Ray rev{{ray.origin[0] + t1 * ray.dir[0], ray.origin[1] + t1 * ray.dir[1], ray.origin[2] + t1 * ray.dir[2]},
            {-ray.dir[0], -ray.dir[1], -ray.dir[2]}};
    wrongFar[p] = ExpectedPixel(rev, 0, t1 - t0, field, tf, bg, stepsWrong);
  }

  const char* names[4] = {"R", "G", "B", "A"};
  double maxPowerLin = 0, maxPowerAtt = 0, maxPowerFar = 0;
  for (int ch = 0; ch < 4; ++ch) {
    const MeanSe s = ResidualStats(img, expected, pixels, ch);
    const double se = s.se + 1e-6;
    RecordProperty(std::string("z_") + names[ch], std::to_string(s.mean / se));
    EXPECT_LE(std::abs(s.mean), kSigmas * se)
        << names[ch] << " residual " << Describe(s) << "; rendered mean " << ValueStats(img, pixels, ch).mean;
    EXPECT_LT(s.se, 0.01) << names[ch] << ": SE too large for a meaningful test: " << Describe(s);
    EXPECT_GT(s.se, 0.0) << names[ch] << ": zero spread: the image is not stochastic?";
    double dLin = 0, dAtt = 0, dFar = 0;
    for (int p : pixels) {
      dLin += wrongLin[p][ch] - expected[p][ch];
      dAtt += wrongAtt[p][ch] - expected[p][ch];
      dFar += wrongFar[p][ch] - expected[p][ch];
    }
    maxPowerLin = std::max(maxPowerLin, std::abs(dLin / pixels.size()) / se);
    maxPowerAtt = std::max(maxPowerAtt, std::abs(dAtt / pixels.size()) / se);
    maxPowerFar = std::max(maxPowerFar, std::abs(dFar / pixels.size()) / se);
  }
  RecordProperty("power_tau_linear", std::to_string(maxPowerLin));
  RecordProperty("power_attenuation", std::to_string(maxPowerAtt));
  RecordProperty("power_farthest", std::to_string(maxPowerFar));
  // The test's power: each wrong model is at least 2*kSigmas SE away in some channel.
  EXPECT_GT(maxPowerLin, 2 * kSigmas) << "cannot distinguish tau interpolated linearly between knots";
  EXPECT_GT(maxPowerAtt, 2 * kSigmas) << "cannot distinguish attenuation semantics";
  EXPECT_GT(maxPowerFar, 2 * kSigmas) << "cannot distinguish farthest-particle compositing";
}

INSTANTIATE_TEST_SUITE_P(E2E, LinearFieldSlab,
                         ::testing::Combine(::testing::Bool(),
                                            ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex)),
                         [](const ::testing::TestParamInfo<LinearParam>& info) {
                           return std::string(std::get<0>(info.param) ? "Parallel_" : "Perspective_") +
                                  SplitName(std::get<1>(info.param));
                         });

// Attenuation semantics on a homogeneous slab: tau = alpha / d.
TEST(AttenuationSlab, HomogeneousMatchesAnalytic) {
  const std::array<double, 3> c{0.2, 0.8, 0.6}, bg{0.0, 0.0, 0.0};
  const int passes = 32;
  const std::string dir = MakeTempDir("slabatt");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  WriteMesh(grid, dir + "/slab.vtu");
  TfModel tf = TfModel::Constant(c, 0.9, 1.0, {0.0, 2.0});
  tf.attenuation = true;
  const CameraModel cam = SlabCamera(true);
  const RunResult r = RenderScene(dir, Scene(tf, cam, bg, passes, 5), "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/out.exr");
  ASSERT_EQ(img.channels, 4);
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  std::vector<Rgba> expected(static_cast<size_t>(kW) * kH), wrong(expected.size());
  for (int p : pixels) {
    expected[p] = HomogeneousPixel(0.9 / 1.0, kL, c, bg);
    wrong[p] = HomogeneousPixel(-std::log1p(-0.9) / 1.0, kL, c, bg);
  }
  const MeanSe s = ResidualStats(img, expected, pixels, 3);
  EXPECT_LE(std::abs(s.mean), kSigmas * (s.se + 1e-6)) << "A residual " << Describe(s);
  EXPECT_GT(std::abs(wrong[pixels[0]][3] - expected[pixels[0]][3]), 10 * (s.se + 1e-6));
  for (int ch = 0; ch < 3; ++ch) {
    const MeanSe sc = ResidualStats(img, expected, pixels, ch);
    EXPECT_LE(std::abs(sc.mean), kSigmas * (sc.se + 1e-6)) << "channel " << ch << " " << Describe(sc);
  }
}

// ---------------------------------------------------------------------------------------------
// `render.subdivide`: each tet refined into 8^k children while streaming renders the same linear
// field, and children whose own range maps to tau = 0 (s < -0.25 here) are culled one by one.
TEST(SubdividedSlab, ChildrenRenderTheSameFieldAndCullByTheirOwnRange) {
  const std::array<double, 3> bg{0.05, 0.1, 0.2};
  const int passes = 32, subdivide = 2;
  const std::string dir = MakeTempDir("slabsub");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0, 0, 1});  // s = z in [-0.5, 0.5]
  WriteMesh(grid, dir + "/slab.vtu");
  TfModel tf;
  tf.points = {0, 0, 0.5, 0, 0.25, 0, 0.5, 0, 0.2501, 0.6, 0.5, 0, 1, 0.3, 0.5, 0};  // tau = 0 below s = -0.25
  tf.rgbPoints = {0, 1, 0, 0, 0.5, 0, 1, 0, 1, 0, 0, 1};
  tf.range = {-0.5, 0.5};
  tf.unitDistance = 0.75;
  const CameraModel cam = SlabCamera(false);
  nlohmann::json scene = Scene(tf, cam, bg, passes, 91);
  scene["render"]["subdivide"] = subdivide;
  const RunResult r = RenderScene(dir, scene, "out.exr", {"--timings", dir + "/t.json"});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const nlohmann::json t = nlohmann::json::parse(ReadBytes(dir + "/t.json"));
  const uint64_t tets = 4 * 4 * 2 * 6, children = tets << (3 * subdivide);
  EXPECT_EQ(t["cells"].get<uint64_t>(), children);
  EXPECT_EQ(t["mesh_cells"].get<uint64_t>(), tets);
  // A transfer function positive everywhere culls no child; here the children lying wholly in the
  // bottom quarter (s < -0.25) go: about a quarter of them (a child straddling s = -0.25 stays).
  TfModel positive = tf;
  positive.points = {0, 0.3, 0.5, 0, 1, 0.3, 0.5, 0};
  nlohmann::json all = scene;
  all["transfer_function"] = positive.ToJson();
  const RunResult r2 = RenderScene(dir, all, "all.exr", {"--timings", dir + "/t2.json"});
  ASSERT_EQ(r2.exitCode, 0) << r2.command << "\n" << r2.err;
  const uint64_t culled = t["subdivided_children_culled"].get<uint64_t>();
  const uint64_t outside = nlohmann::json::parse(ReadBytes(dir + "/t2.json"))["subdivided_children_culled"].get<uint64_t>();
  EXPECT_EQ(outside, 0u);
  const double fraction = double(culled - outside) / double(children - outside);
  EXPECT_GT(fraction, 0.125) << culled << " culled, " << outside << " outside the view";
  EXPECT_LE(fraction, 0.3) << culled << " culled, " << outside << " outside the view";

  const Image img = ReadImage(dir + "/out.exr");
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GE(pixels.size(), static_cast<size_t>(0.8 * kW * kH));
  auto field = [](const Vec3& x) { return x[2]; };
  std::vector<Rgba> expected(static_cast<size_t>(kW) * kH);
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
    expected[p] = ExpectedPixel(ray, t0, t1, field, tf, bg, 2000);
  }
  const char* names[4] = {"R", "G", "B", "A"};
  for (int ch = 0; ch < 4; ++ch) {
    const MeanSe s = ResidualStats(img, expected, pixels, ch);
    const double se = s.se + 1e-6;
    EXPECT_LE(std::abs(s.mean), kSigmas * se) << names[ch] << " residual " << Describe(s);
    EXPECT_LT(s.se, 0.01) << names[ch] << ": SE too large for a meaningful test: " << Describe(s);
  }
}

// Deep subdivision (`render.subdivide` 3 and 5: up to 786 k children of 24 tets, each with a small mean
// count per pass) renders the homogeneous slab as analytic, not darker: the children's 64-bit
// stratification uniforms (PassSampling.h) give every child its exact Poisson count. 8 comparisons
// at a family-wise false-alarm rate of 1e-3 (Bonferroni); seeds from $PBVR_TEST_SEED.
TEST(SubdividedSlab, DeepSubdivisionIsNotDarker) {
  const std::array<double, 3> c{0.9, 0.5, 0.1}, bg{0.1, 0.3, 0.6};
  const double alpha = 0.4, d = 1.0;
  const int passes = 16;
  const double z = BonferroniZ(1e-3, 8);
  const std::string dir = MakeTempDir("slabdeep");
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 2, 2, 1, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  WriteMesh(grid, dir + "/slab.vtu");
  const TfModel tf = TfModel::Constant(c, alpha, d, {0.0, 2.0});
  const CameraModel cam = SlabCamera(true);
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  const double tau = -std::log1p(-alpha) / d;
  std::vector<Rgba> expected(static_cast<size_t>(kW) * kH);
  std::vector<double> modelVar(4, 0.0);
  for (int p : pixels) {
    expected[p] = HomogeneousPixel(tau, kL, c, bg);
    const double T = 1 - expected[p][3];
    for (int ch = 0; ch < 3; ++ch) modelVar[ch] += (c[ch] - bg[ch]) * (c[ch] - bg[ch]) * T * (1 - T) / passes;
    modelVar[3] += T * (1 - T) / passes;
  }
  for (int subdivide : {3, 5}) {
    nlohmann::json scene = Scene(tf, cam, bg, passes, int(TestSeed(4321 + subdivide)));
    scene["render"]["subdivide"] = subdivide;
    const RunResult r = RenderScene(dir, scene, "out.exr");
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    const Image img = ReadImage(dir + "/out.exr");
    const char* names[4] = {"R", "G", "B", "A"};
    for (int ch = 0; ch < 4; ++ch) {
      const MeanSe s = ResidualStats(img, expected, pixels, ch);
      const double se = std::max(s.se, std::sqrt(modelVar[ch] / pixels.size() / pixels.size())) + 1e-6;
      EXPECT_LE(std::abs(s.mean), z * se) << "subdivide " << subdivide << " " << names[ch] << " residual " << Describe(s);
      EXPECT_LT(s.se, 0.01) << names[ch] << ": SE too large for a meaningful test: " << Describe(s);
    }
  }
}

}  // namespace
}  // namespace pbvr::test
