// End-to-end: one unit cube split six ways (1 hex, 5 tets, 6 tets, 2 wedges, 6 pyramids, and 2^3
// cubes of mixed kinds), seen obliquely so rays cross the internal faces; all six must agree with
// each other and with the analytic emission-absorption integral.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

// Acceptance |mean residual| <= kSigmas * SE. The file's 168 such comparisons (2 tests x (6 cell
// decompositions x 4 channels against the analytic value + 15 pairs x 4 channels)) hold together at
// a family-wise false-alarm rate of 1e-3 (Bonferroni: kSigmas = 4.5); the render seeds come from
// $PBVR_TEST_SEED where set (StatTest.h, scripts/fresh-seeds.sh), else the fixed ones.
constexpr int kComparisons = 168;
const double kSigmas = BonferroniZ(1e-3, kComparisons);
constexpr int kW = 64, kH = 64;
const Vec3 kLo{0, 0, 0}, kHi{1, 1, 1};
constexpr int kMargin = 2;

const std::vector<std::pair<CubeSplit, std::string>> kSplits = {{CubeSplit::kHex, "hex"},
                                                                {CubeSplit::kFiveTets, "5 tets"},
                                                                {CubeSplit::kSixTets, "6 tets"},
                                                                {CubeSplit::kTwoWedges, "2 wedges"},
                                                                {CubeSplit::kSixPyramids, "6 pyramids"},
                                                                {CubeSplit::kMixed, "mixed kinds"}};

CameraModel ObliqueCamera(bool parallel) {
  CameraModel cam;
  const Vec3 c{0.5, 0.5, 0.5};
  Vec3 dir{1.0, 0.7, 1.3};
  const double n = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  const double dist = 4.5;
  cam.position = {c[0] + dist * dir[0] / n, c[1] + dist * dir[1] / n, c[2] + dist * dir[2] / n};
  cam.focalPoint = c;
  cam.viewUp = {0, 1, 0};
  cam.parallel = parallel;
  cam.parallelScale = 1.0;
  cam.viewAngle = 30;
  return cam;
}

struct CaseResult {
  Image img;
  std::vector<Rgba> expected;
};

// Renders the cube split as `split` with the field and TF given; fills the expected image.
void RenderCube(CubeSplit split, const std::string& tag, double a, std::array<double, 3> grad,
                const TfModel& tf, const CameraModel& cam, std::array<double, 3> bg, int passes, int seed,
                const std::vector<int>& pixels, CaseResult& out) {
  const std::string dir = MakeTempDir("cube_" + tag);
  const int n = split == CubeSplit::kMixed ? 2 : 1;  // 2^3 cubes: every kind of kMixed's cycle
  auto grid = MakeBoxMesh(Box{kLo, kHi}, n, n, n, split);
  AddLinearPointField(grid, "f", a, grad);
  WriteMesh(grid, dir + "/cube.vtu");
  const nlohmann::json scene = {{"mesh", "cube.vtu"},
                                {"field", "f"},
                                {"image", {{"width", kW}, {"height", kH}, {"background", bg}}},
                                {"camera", cam.ToJson()},
                                {"transfer_function", tf.ToJson()},
                                {"render", {{"passes", passes}, {"seed", seed}, {"opacity", "passes"}}}};
  // The passes' own opacity: the residuals here are PBVR's sampling noise against standard errors
  // of 1e-6; opacity from rays, exact to its table's 1e-4, has its own slab suite per cell kind
  // (test_projected_opacity.cpp).
  const RunResult r = RenderScene(dir, scene, "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  out.img = ReadImage(dir + "/out.exr");
  ASSERT_EQ(out.img.width, kW);
  ASSERT_EQ(out.img.height, kH);
  ASSERT_EQ(out.img.channels, 4);
  out.expected.assign(static_cast<size_t>(kW) * kH, Rgba{0, 0, 0, 0});
  auto field = [&](const Vec3& x) { return a + grad[0] * x[0] + grad[1] * x[1] + grad[2] * x[2]; };
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, kLo, kHi, t0, t1));
    out.expected[p] = ExpectedPixel(ray, t0, t1, field, tf, bg, 2000);
  }
}

void CheckAll(const std::vector<CaseResult>& res, const std::vector<int>& pixels, double seLimit) {
  const char* names[4] = {"R", "G", "B", "A"};
  // each against the analytic value
  for (size_t k = 0; k < res.size(); ++k)
    for (int ch = 0; ch < 4; ++ch) {
      const MeanSe s = ResidualStats(res[k].img, res[k].expected, pixels, ch);
      ::testing::Test::RecordProperty("z_" + std::to_string(k) + names[ch], std::to_string(s.mean / (s.se + 1e-6)));
      EXPECT_LE(std::abs(s.mean), kSigmas * (s.se + 1e-6))
          << kSplits[k].second << " " << names[ch] << " vs analytic: residual " << Describe(s)
          << " rendered mean " << ValueStats(res[k].img, pixels, ch).mean;
      EXPECT_LT(s.se, seLimit) << kSplits[k].second << " " << names[ch] << ": " << Describe(s);
      EXPECT_GT(s.se, 0.0) << kSplits[k].second << " " << names[ch] << ": no noise at all?";
    }
  // pairwise: the mean over the interior of the difference image, with its SE (= combined SE)
  for (size_t a = 0; a < res.size(); ++a)
    for (size_t b = a + 1; b < res.size(); ++b)
      for (int ch = 0; ch < 4; ++ch) {
        std::vector<double> diff;
        diff.reserve(pixels.size());
        for (int p : pixels) diff.push_back(res[a].img.At(p % kW, p / kW, ch) - res[b].img.At(p % kW, p / kW, ch));
        const MeanSe s = Summarize(diff);
        ::testing::Test::RecordProperty("z_" + std::to_string(a) + std::to_string(b) + names[ch],
                                        std::to_string(s.mean / (s.se + 1e-6)));
        EXPECT_LE(std::abs(s.mean), kSigmas * (s.se + 1e-6))
            << kSplits[a].second << " vs " << kSplits[b].second << " " << names[ch] << ": " << Describe(s);
      }
}

TEST(CubeDecompositions, ConstantFieldAgreeAcrossCellTypes) {
  const std::array<double, 3> c{0.9, 0.6, 0.1}, bg{0.3, 0.3, 0.3};
  const TfModel tf = TfModel::Constant(c, 0.6, 0.5, {0.0, 2.0});
  const CameraModel cam = ObliqueCamera(true);
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GT(pixels.size(), 800u);
  std::vector<CaseResult> res(kSplits.size());
  for (size_t k = 0; k < kSplits.size(); ++k) {
    RenderCube(kSplits[k].first, "const" + std::to_string(k), 1.0, {0, 0, 0}, tf, cam, bg, 64,
               300 + static_cast<int>(k), pixels, res[k]);
    if (HasFatalFailure()) return;
  }
  // The analytic value is the homogeneous one: c(1-T) + bg T with T = (1-alpha)^(len/d).
  const double tau = -std::log1p(-0.6) / 0.5;
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    double t0, t1;
    IntersectBox(ray, kLo, kHi, t0, t1);
    const Rgba h = HomogeneousPixel(tau, t1 - t0, c, bg);
    for (int ch = 0; ch < 4; ++ch) ASSERT_NEAR(h[ch], res[0].expected[p][ch], 1e-6);
  }
  CheckAll(res, pixels, 0.01 * 0.3);
}

TEST(CubeDecompositions, LinearFieldAgreeAcrossCellTypes) {
  const std::array<double, 3> bg{0.0, 0.05, 0.1};
  // s = 0.2 + 0.5x + 0.3y + 0.8z: range over the cube [0.2, 1.8]; the scene leaves "range" out so
  // the renderer must map the control points onto the field's range.
  TfModel tf;
  tf.points = {0, 0.1, 0.5, 0, 0.6, 0.8, 0.5, 0, 1, 0.3, 0.5, 0};
  tf.rgbPoints = {0, 0.1, 0.2, 1.0, 0.6, 1.0, 1.0, 0.2, 1, 1.0, 0.1, 0.0};
  tf.range = {0.2, 1.8};
  tf.writeRange = false;
  tf.unitDistance = 0.5;
  const CameraModel cam = ObliqueCamera(false);
  const std::vector<int> pixels = InteriorPixels(cam, kW, kH, kLo, kHi, kMargin);
  ASSERT_GT(pixels.size(), 800u);
  std::vector<CaseResult> res(kSplits.size());
  for (size_t k = 0; k < kSplits.size(); ++k) {
    RenderCube(kSplits[k].first, "lin" + std::to_string(k), 0.2, {0.5, 0.3, 0.8}, tf, cam, bg, 64,
               400 + static_cast<int>(k), pixels, res[k]);
    if (HasFatalFailure()) return;
  }
  CheckAll(res, pixels, 0.01);
}

}  // namespace
}  // namespace pbvr::test
