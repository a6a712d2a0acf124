// Error-target mode with converged tiles (render.converged_tiles, issue 21): tiles whose own error
// estimate reached the target stop taking passes and their cells are no longer visited, and still
// the frame's estimate agrees with the error measured against the independent CPU ray caster (the
// only reference for this transfer function on a mesh; PBVR's pixel being a box filter over its
// footprint), and the image is unbiased.
//
// Statistics (tests/TwoRenderBias.h): each mode is rendered twice with independent seeds, which
// gives the squared bias B^2 against the 4 x 4-ray reference and the noise E^2 of a render, each
// with its standard error over the 4096 pixels. Four modes: the passes' opacity and
// render.opacity "rays" (whose estimate is that of the opacity-corrected pixel, PassAverager::
// UseOpticalDepth), each with and without tiles. Per mode 2 sampling comparisons (bias; estimate
// not optimistic), 8 in all, at a family-wise false-alarm rate of 1e-3 (Bonferroni, z = 3.7):
//  - B^2 <= beta^2 + z SE, beta = E(2 x 2 rays, 4 x 4 rays) bounding the reference's own error
//    (test_accuracy.cpp derives it: a bias allowance for the reference, not a sampling bound);
//  - mean of the two estimates^2 >= noise E^2 - z SE.
// Fixed design tolerances (not sampling statistics): the estimate at most 1.3x the measured noise
// E (with z SE of slack on the measurement): an over-pessimistic estimate would waste passes; the
// target met; fewer particles per pass with tiles (counts in the millions: relative scatter about
// 0.1 %, far inside the 1 % margin). Seeds from $PBVR_TEST_SEED (StatTest.h).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"
#include "tests/TwoRenderBias.h"

namespace pbvr::test {
namespace {

constexpr int kSize = 64;
constexpr double kTarget = 3.0;
// render.opacity "rays" reaches kTarget within its first batch of 8 passes: a lower target, so that
// tiles stop early there too. Its opacity takes 2 x 2 rays per pixel, the quadrature beta allows
// for (with one ray at the pixel centre its bias against the 4 x 4 box, B^2 about 0.05, is 2 to 3
// standard errors above beta^2 here).
constexpr double kRaysTarget = 0.6;

// A box with a linear field through a kinked transfer function, seen obliquely in perspective, so
// that background, thin and thick parts give tiles that converge at very different pass counts.
std::string WriteScene(const std::string& dir, uint32_t seed, const std::string& name = "scene") {
  auto grid = MakeBoxMesh(Box{{-1, -1, -1}, {1, 1, 1}}, 8, 8, 8, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.25, 0.15, 0.1});
  WriteMesh(grid, dir + "/box.vtu");
  CameraModel cam;
  cam.position = {3.5, -4.5, 2.8};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 0, 1};
  nlohmann::json scene = {
      {"mesh", "box.vtu"}, {"field", "f"},
      {"image", {{"width", kSize}, {"height", kSize}, {"background", {0.1, 0.1, 0.1}}}},
      {"camera", cam.ToJson()},
      {"transfer_function",
       {{"RGBPoints", {-0.5, 0.1, 0.2, 0.9, 0.0, 0.9, 0.9, 0.9, 0.5, 0.9, 0.1, 0.1}},
        {"Points", {-0.5, 0.02, 0.5, 0.0, 0.0, 0.1, 0.5, 0.0, 0.3, 0.05, 0.5, 0.0, 0.5, 0.9, 0.5, 0.0}},
        {"unit_distance", 0.8}}},
      {"render", {{"passes", 8192}, {"seed", int(seed & 0x7FFFFFFFu)}, {"target_error", kTarget}}}};
  WriteJson(scene, dir + "/" + name + ".json");
  return dir + "/" + name + ".json";
}

nlohmann::json ReadTimings(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(ConvergedTiles, EstimateAgreesWithErrorAgainstRayCastAndTilesStopEarly) {
  const std::string dir = MakeTempDir("converged-tiles");
  const uint32_t seeds[2] = {TestSeed(31), TestSeed(32)};  // $PBVR_TEST_SEED
  const double z = BonferroniZ(1e-3, 8);
  const std::string scene = WriteScene(dir, seeds[0]);
  RunResult ref = RunPbvr({"raycast", scene, "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(ref.exitCode, 0) << ref.err;
  RunResult ref2 = RunPbvr({"raycast", scene, "-o", dir + "/ref2.exr", "--rays-per-pixel", "2"});
  ASSERT_EQ(ref2.exitCode, 0) << ref2.err;
  const Image reference = ReadImage(dir + "/ref.exr");
  const double beta = E17(ReadImage(dir + "/ref2.exr"), reference);

  // The same scene with tiles of 8 x 8 pixels (64 tiles) and without: both must meet the target as
  // measured, and their estimates must say so.
  double particlesPerPass[2] = {0, 0};
  for (const std::string mode : {"scene", "tiled", "rays", "rays-tiled"}) {
    const bool tiled = mode.find("tiled") != std::string::npos, rays = mode.rfind("rays", 0) == 0;
    Image img[2];
    double estimate2 = 0;
    std::string passes;
    for (int k = 0; k < 2; ++k) {
      nlohmann::json doc = nlohmann::json::parse(ReadBytes(WriteScene(dir, seeds[k], mode + std::to_string(k))));
      if (tiled) doc["render"]["converged_tiles"] = 8;
      doc["render"]["opacity"] = "passes";
      if (rays) {
        doc["render"]["opacity"] = "rays";
        doc["render"]["opacity_rays"] = 2;
        doc["render"]["target_error"] = kRaysTarget;
      }
      const std::string sceneK = dir + "/" + mode + std::to_string(k) + ".json";
      WriteJson(doc, sceneK);
      const std::string out = dir + "/" + mode + std::to_string(k) + ".exr", timings = out + ".json";
      RunResult r = RunPbvr({"render", sceneK, "-o", out, "--timings", timings});
      ASSERT_EQ(r.exitCode, 0) << r.err;
      img[k] = ReadImage(out);
      const nlohmann::json t = ReadTimings(timings);
      const double estimate = t["estimated_error"].get<double>();
      estimate2 += 0.5 * estimate * estimate;
      passes += std::to_string(t["passes"].get<int>()) + " ";
      EXPECT_LE(estimate, rays ? kRaysTarget : kTarget) << mode << " seed " << seeds[k];
      EXPECT_LT(t["passes"].get<int>(), 8192) << "the target was not reached";
      if (k > 0) continue;
      if (!rays) particlesPerPass[tiled] = t["particles"].get<double>() / t["passes"].get<double>();
      if (tiled) {
        ASSERT_TRUE(t.contains("tiles_converged_early"));
        EXPECT_EQ(t["tiles"].get<int>(), 64);
        EXPECT_GT(t["tiles_converged_early"].get<int>(), 0) << "no tile stopped before the frame did";
      } else {
        EXPECT_FALSE(t.contains("tiles"));
      }
    }
    const TwoRenderStats s = CompareTwoRenders(img[0], img[1], reference);
    const std::string what = mode + ": seeds " + std::to_string(seeds[0]) + ", " + std::to_string(seeds[1]) +
                             ", passes " + passes + ", B^2 " + std::to_string(s.bias2) + " +- " +
                             std::to_string(s.bias2Se) + ", beta^2 " + std::to_string(beta * beta) + ", noise E^2 " +
                             std::to_string(s.noise2) + " +- " + std::to_string(s.noise2Se) + ", estimate^2 " +
                             std::to_string(estimate2);
    RecordProperty(mode, what);
    EXPECT_LE(s.bias2, beta * beta + z * s.bias2Se) << "biased: " << what;
    EXPECT_GE(estimate2, s.noise2 - z * s.noise2Se) << "the estimate is optimistic: " << what;
    EXPECT_LE(estimate2, 1.3 * 1.3 * (s.noise2 + z * s.noise2Se)) << "the estimate is too pessimistic: " << what;
  }
  // Cells lying only in stopped tiles are not visited: fewer particles per pass.
  EXPECT_LT(particlesPerPass[1], 0.99 * particlesPerPass[0]) << "no work was skipped in converged tiles";
}

TEST(ConvergedTiles, RejectsABadTileSize) {
  const std::string dir = MakeTempDir("converged-tiles-bad");
  nlohmann::json scene = nlohmann::json::parse(ReadBytes(WriteScene(dir, 1)));
  scene["render"]["converged_tiles"] = -4;
  WriteJson(scene, dir + "/bad.json");
  RunResult r = RunPbvr({"render", dir + "/bad.json", "-o", dir + "/bad.png"});
  ExpectError(r, 2, {"render.converged_tiles"});
}

}  // namespace
}  // namespace pbvr::test
