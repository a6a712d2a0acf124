// Error-target mode with converged tiles (render.converged_tiles, issue 21): tiles whose own error
// estimate reached the target stop taking passes and their cells are no longer visited, and still
// the frame's estimate agrees with the error measured against the independent CPU ray caster (the
// only reference for this transfer function on a mesh; 4 x 4 rays per pixel, PBVR's pixel being a
// box filter over its footprint), and the image is unbiased.
//
// Tolerances: E is the RMS over 64 x 64 x 3 values; with about 100 or more passes per pixel the
// scatter of E around its expectation is about 1 % (relative s.d. ~ 1/sqrt(2 * 12288) of E^2, halved
// for E), so the bounds below (estimate within a factor 1.3 either way of the measured E, as
// test_accuracy's converged check) are over 20 s.d. away for an unbiased image: a false alarm rate
// far below 1e-6 for each of the 2 comparisons per mode (4 in all). A bias of 1/3 of the target
// would fail them. Seeds are fresh: the test draws a new one each run.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kSize = 64;
constexpr double kTarget = 3.0;

// A box with a linear field through a kinked transfer function, seen obliquely in perspective, so
// that background, thin and thick parts give tiles that converge at very different pass counts.
std::string WriteScene(const std::string& dir, uint32_t seed) {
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
      {"render", {{"passes", 8192}, {"seed", seed}, {"target_error", kTarget}}}};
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

nlohmann::json ReadTimings(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(ConvergedTiles, EstimateAgreesWithErrorAgainstRayCastAndTilesStopEarly) {
  const std::string dir = MakeTempDir("converged-tiles");
  const uint32_t seed = std::random_device{}();
  const std::string scene = WriteScene(dir, seed);
  RunResult ref = RunPbvr({"raycast", scene, "-o", dir + "/ref.exr", "--rays-per-pixel", "4"});
  ASSERT_EQ(ref.exitCode, 0) << ref.err;

  // The same scene with tiles of 8 x 8 pixels (64 tiles) and without: both must meet the target as
  // measured, and their estimates must say so.
  nlohmann::json tiled = nlohmann::json::parse(ReadBytes(scene));
  tiled["render"]["converged_tiles"] = 8;
  WriteJson(tiled, dir + "/tiled.json");
  double particlesPerPass[2] = {0, 0};
  for (const std::string mode : {"scene", "tiled"}) {
    const std::string img = dir + "/" + mode + ".exr", timings = dir + "/" + mode + "_timings.json";
    RunResult r = RunPbvr({"render", dir + "/" + mode + ".json", "-o", img, "--timings", timings});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const nlohmann::json t = ReadTimings(timings);
    const double estimate = t["estimated_error"].get<double>(), e = CompareE(img, dir + "/ref.exr");
    SCOPED_TRACE(mode + ": seed " + std::to_string(seed) + ", passes " + std::to_string(t["passes"].get<int>()) +
                 ", estimate " + std::to_string(estimate) + ", E against the ray cast " + std::to_string(e));
    EXPECT_LE(estimate, kTarget);
    EXPECT_LT(t["passes"].get<int>(), 8192) << "the target was not reached";
    EXPECT_LT(e, 1.3 * estimate) << "measured E above what the estimate predicts: biased or the estimate too low";
    EXPECT_GT(e, estimate / 1.3) << "measured E far below the estimate: the estimate is too pessimistic";
    particlesPerPass[mode == "tiled"] = t["particles"].get<double>() / t["passes"].get<double>();
    if (mode == "tiled") {
      ASSERT_TRUE(t.contains("tiles_converged_early"));
      EXPECT_EQ(t["tiles"].get<int>(), 64);
      EXPECT_GT(t["tiles_converged_early"].get<int>(), 0) << "no tile stopped before the frame did";
    } else {
      EXPECT_FALSE(t.contains("tiles"));
    }
  }
  // Cells lying only in stopped tiles are not visited: fewer particles per pass. (Particle counts
  // here are in the millions: their relative scatter is about 0.1 %, far inside the 1 % margin.)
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
