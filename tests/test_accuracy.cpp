// Accuracy against the reference ray caster (issue 4): E of eq. 17 falls like L^(-1/2) with the
// number of superimposed passes, and at large L the image converges to the reference: the
// remaining E is what the per-pixel variance predicts, i.e. no bias.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kSize = 40;

// A 6^3-cube box with a linear field through a kinked transfer function, seen obliquely in perspective.
std::string WriteBlobScene(const std::string& dir, CubeSplit split) {
  auto grid = MakeBoxMesh(Box{{-1, -1, -1}, {1, 1, 1}}, 6, 6, 6, split);
  AddLinearPointField(grid, "f", 0.0, {0.25, 0.15, 0.1});
  WriteMesh(grid, dir + "/blob.vtu");
  CameraModel cam;
  cam.position = {3.0, -4.0, 2.5};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 0, 1};
  nlohmann::json scene = {
      {"mesh", "blob.vtu"}, {"field", "f"},
      {"image", {{"width", kSize}, {"height", kSize}, {"background", {0.1, 0.1, 0.1}}}},
      {"camera", cam.ToJson()},
      {"transfer_function",
       {{"RGBPoints", {-0.5, 0.1, 0.2, 0.9, 0.0, 0.9, 0.9, 0.9, 0.5, 0.9, 0.1, 0.1}},
        {"Points", {-0.5, 0.05, 0.5, 0.0, 0.0, 0.4, 0.5, 0.0, 0.3, 0.1, 0.5, 0.0, 0.5, 0.8, 0.5, 0.0}},
        {"unit_distance", 0.8}}},
      {"render", {{"passes", 4}, {"seed", 7}}}};
  WriteJson(scene, dir + "/scene.json");
  return dir + "/scene.json";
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

class Accuracy : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(Accuracy, ErrorFallsAsInverseSquareRootOfPassesAndConvergesToTheReference) {
  const std::string dir = MakeTempDir("accuracy");
  const std::string scene = WriteBlobScene(dir, GetParam());
  // The reference with 4 x 4 rays per pixel: PBVR's pixel is a box filter over its footprint.
  RunResult ref = RunPbvr({"raycast", scene, "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(ref.exitCode, 0) << ref.err;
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

  // Converged: at L = 1024 the error against the reference is the noise the passes' variance
  // predicts (E^2 = bias^2 + noise^2; unbiased => E ~ estimate). 1.3x allows the estimate's own
  // scatter and a small residual of the reference's finite ray count.
  const std::string img = dir + "/L1024.exr", timings = dir + "/L1024.json";
  RunResult r = RunPbvr({"render", scene, "-o", img, "--passes", "1024", "--timings", timings});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const double e = CompareE(img, dir + "/ref.exr"), predicted = EstimatedError(timings);
  EXPECT_GT(predicted, 0.0);
  EXPECT_LT(e, 1.3 * predicted) << "E " << e << " vs noise-only prediction " << predicted
                                << ": the converged image is biased";
  EXPECT_LT(e, 4.0) << "E at 1024 passes";
}

INSTANTIATE_TEST_SUITE_P(Meshes, Accuracy, ::testing::Values(CubeSplit::kSixTets, CubeSplit::kHex, CubeSplit::kSixPyramids),
                         [](const auto& info) {
                           return info.param == CubeSplit::kHex ? "Hexes"
                                  : info.param == CubeSplit::kSixPyramids ? "Pyramids" : "Tets";
                         });

}  // namespace
}  // namespace pbvr::test
