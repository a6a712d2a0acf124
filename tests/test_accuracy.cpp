// Accuracy against the reference ray caster (issue 4): E of eq. 17 falls like L^(-1/2) with the
// number of superimposed passes, and at large L the image converges to the reference: the
// remaining E is what the per-pixel variance predicts, i.e. no bias.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"
#include "tests/TwoRenderBias.h"

namespace pbvr::test {
namespace {

constexpr int kSize = 40;
// The converged check's image: smaller, as its power allows (a 10 % wrong unit distance gives a
// squared bias of about 43 against a bound 2 z SE of about 3 at 40 x 40; SE grows as 1 / sqrt(pixels),
// so about 5 at 24 x 24); the reference ray cast, its dearest part, costs a third.
constexpr int kConvergedSize = 24;

// A 6^3-cube box with a linear field through a kinked transfer function, seen obliquely in perspective.
std::string WriteBlobScene(const std::string& dir, CubeSplit split, uint32_t seed = 7, double unitDistance = 0.8,
                           int size = kSize) {
  auto grid = MakeBoxMesh(Box{{-1, -1, -1}, {1, 1, 1}}, 6, 6, 6, split);
  AddLinearPointField(grid, "f", 0.0, {0.25, 0.15, 0.1});
  WriteMesh(grid, dir + "/blob.vtu");
  CameraModel cam;
  cam.position = {3.0, -4.0, 2.5};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 0, 1};
  nlohmann::json scene = {
      {"mesh", "blob.vtu"}, {"field", "f"},
      {"image", {{"width", size}, {"height", size}, {"background", {0.1, 0.1, 0.1}}}},
      {"camera", cam.ToJson()},
      {"transfer_function",
       {{"RGBPoints", {-0.5, 0.1, 0.2, 0.9, 0.0, 0.9, 0.9, 0.9, 0.5, 0.9, 0.1, 0.1}},
        {"Points", {-0.5, 0.05, 0.5, 0.0, 0.0, 0.4, 0.5, 0.0, 0.3, 0.1, 0.5, 0.0, 0.5, 0.8, 0.5, 0.0}},
        {"unit_distance", unitDistance}}},
      {"render", {{"passes", 4}, {"seed", int(TestSeed(seed) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
  const std::string path = dir + "/scene" + std::to_string(seed) + (unitDistance != 0.8 ? "-wrong" : "") + ".json";
  WriteJson(scene, path);
  return path;
}

double CompareE(const std::string& a, const std::string& b) {
  RunResult r = RunPbvr({"compare", a, b});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  std::istringstream in(r.out);
  std::string tag;
  double e = NAN;
  in >> tag >> e;
  return e;
}

double EstimatedError(const std::string& timings) {
  std::ifstream in(timings);
  return nlohmann::json::parse(in)["estimated_error"].get<double>();
}

// The converged check's false alarms: 2 comparisons per mesh, 6 over the 3 meshes, at a
// family-wise rate of 1e-3 (Bonferroni over the 6; tests/README.md).
constexpr int kConvergedComparisons = 6;

Image Raycast(const std::string& scene, const std::string& out, int rays) {
  RunResult r = RunPbvr({"raycast", scene, "-o", out, "--rays-per-pixel", std::to_string(rays)});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return ReadImage(out);
}

class Accuracy : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(Accuracy, ErrorFallsAsInverseSquareRootOfPasses) {
  const std::string dir = MakeTempDir("accuracy");
  const std::string scene = WriteBlobScene(dir, GetParam());
  // The reference with 4 x 4 rays per pixel: PBVR's pixel is a box filter over its footprint.
  RunResult ref = RunPbvr({"raycast", scene, "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(ref.exitCode, 0) << ref.err;
  // The slope of log E against log L over L = 4..256. A model check with a fixed window, not a
  // sampling bound: the noise moves each log E by about 1/sqrt(2 * 4800 values) ~ 1 % and the
  // slope by about 0.01 (far inside the window of +-0.15), while the reference's own error (which
  // flattens the curve at large L) and stratified passes (which steepen it) move it by a fixed
  // amount that no seed changes.
  std::vector<double> logL, logE;
  for (int L : {4, 16, 64, 256}) {
    const std::string img = dir + "/L" + std::to_string(L) + ".exr";
    RunResult r = RunPbvr({"render", scene, "-o", img, "--passes", std::to_string(L)});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    logL.push_back(std::log(double(L)));
    logE.push_back(std::log(CompareE(img, dir + "/ref.exr")));
  }
  double mx = 0, my = 0, sxy = 0, sxx = 0;
  for (size_t i = 0; i < logL.size(); ++i) mx += logL[i] / logL.size(), my += logE[i] / logE.size();
  for (size_t i = 0; i < logL.size(); ++i) sxy += (logL[i] - mx) * (logE[i] - my), sxx += (logL[i] - mx) * (logL[i] - mx);
  const double slope = sxy / sxx;
  EXPECT_GE(slope, -0.65);
  EXPECT_LE(slope, -0.35);
}

TEST_P(Accuracy, ConvergedImageIsUnbiasedAndItsEstimateIsNotOptimistic) {
  const std::string dir = MakeTempDir("accuracy-converged");
  const std::string scene = WriteBlobScene(dir, GetParam(), 7, 0.8, kConvergedSize);
  RunResult ref = RunPbvr({"raycast", scene, "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(ref.exitCode, 0) << ref.err;
  // Converged (L = 1024): no bias, and the renderer's error estimate is not optimistic. Two renders
  // with independent seeds give, exactly in expectation and whatever the noise's shape
  // (tests/TwoRenderBias.h), the squared bias B^2 against a reference and the noise E^2 of one
  // render, each with its standard error over the pixels.
  //  1. Bias: B^2 <= beta^2 + z SE against the 4 x 4-ray reference, where beta = E(2 x 2 rays,
  //     4 x 4 rays) bounds that reference's own error: the error of N x N stratified rays falls at
  //     least by half from N = 2 to 4 (as 1/N at a silhouette, 1/N^2 inside; on this scene about
  //     4.6x per doubling, E(2, 8) = 0.13, E(4, 8) = 0.025), so by the triangle inequality
  //     ||e4|| <= ||e2|| - ||e4|| <= ||e2 - e4|| = beta. beta is a bias allowance for the
  //     reference's discretisation, not a sampling statistic; the z SE term is the sampling part.
  //  2. Estimate: the renderer's estimated_error^2 (per-pixel variance over its own passes) >= the
  //     noise E^2 measured by the two renders - z SE (an optimistic estimate stops error-target
  //     renders too early; stratified passes may make the estimate pessimistic, which is allowed).
  // Power: a unit_distance 10 % off changes the reference by E(2 x 2 rays, the same with the wrong
  // unit distance), whose square must lie more than 2 z SE above the bias bound.
  const double z = BonferroniZ(1e-3, kConvergedComparisons);
  const std::string other = WriteBlobScene(dir, GetParam(), 8, 0.8, kConvergedSize);
  const std::string wrong = WriteBlobScene(dir, GetParam(), 7, 0.8 * 1.1, kConvergedSize);
  const Image ref4 = ReadImage(dir + "/ref.exr"), ref2 = Raycast(scene, dir + "/ref2.exr", 2);
  const Image refWrong = Raycast(wrong, dir + "/ref2-wrong.exr", 2);
  const std::string imgA = dir + "/L1024.exr", imgB = dir + "/L1024-other.exr", timings = dir + "/L1024.json";
  RunResult r = RunPbvr({"render", scene, "-o", imgA, "--passes", "1024", "--timings", timings});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = RunPbvr({"render", other, "-o", imgB, "--passes", "1024"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image a = ReadImage(imgA), b = ReadImage(imgB);
  const double beta = E17(ref2, ref4), predicted = EstimatedError(timings), wrongE = E17(ref2, refWrong);
  const TwoRenderStats s = CompareTwoRenders(a, b, ref4);
  const std::string what = "B^2 " + std::to_string(s.bias2) + " +- " + std::to_string(s.bias2Se) + ", beta^2 " +
                           std::to_string(beta * beta) + ", noise E^2 " + std::to_string(s.noise2) + " +- " +
                           std::to_string(s.noise2Se) + ", estimate^2 " + std::to_string(predicted * predicted) +
                           ", wrong-model E^2 " + std::to_string(wrongE * wrongE);
  RecordProperty("converged", what);
  std::printf("converged: %s\n", what.c_str());
  EXPECT_LE(s.bias2, beta * beta + z * s.bias2Se) << "the converged image is biased: " << what;
  EXPECT_GE(predicted * predicted, s.noise2 - z * s.noise2Se) << "the error estimate is optimistic: " << what;
  EXPECT_GT(wrongE * wrongE, beta * beta + 2 * z * s.bias2Se) << "cannot tell a 10 % wrong unit distance: " << what;
  EXPECT_LT(std::sqrt(std::max(0.0, s.noise2)), 4.0) << "E at 1024 passes: " << what;
}

INSTANTIATE_TEST_SUITE_P(Meshes, Accuracy, ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex, CubeSplit::kSixPyramids),
                         [](const auto& info) {
                           return info.param == CubeSplit::kHex ? "Hexes"
                                  : info.param == CubeSplit::kSixPyramids ? "Pyramids" : "Tets";
                         });

}  // namespace
}  // namespace pbvr::test
