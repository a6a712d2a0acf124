// The work budget's particle prediction (node/device/ParticleExpectation.h): `predicted_particles`
// in the timings against (1) an analytic integral, N = passes * k^2 * integral of tau w dV, on a
// cube of tets with a linear field and a linear opacity ramp (attenuation semantics: tau linear in
// x), computed here by a closed form (parallel) or a tensor Gauss rule (perspective), and (2) the
// drawn particle counts, which are Poisson with the predicted mean summed over cells and passes
// (independent pass sampling), over several scenes: tets, hexes, mixed kinds, a camera near the
// cells with near-eye refinement, a camera inside the mesh, subdivision.
//
// False alarms: the z tests of each TEST share a family-wise rate of 1e-3 (Bonferroni, StatTest.h);
// the prediction's own error is allowed for deterministically: its sure bounds contain the truth,
// and its point value is within kStatedError (relative) of it where every cell is wholly in view.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/GaussLegendre.h"
#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

using nlohmann::json;

constexpr double kFamilyAlpha = 1e-3;
// The weight at the tau~ centroid errs by its curvature over a cell (second order in the cell's size
// over its distance); the scenes below keep that, and the off-image share estimate of the cells
// crossing the image's edge, within this relative error (docs/performance.md § Work budget).
constexpr double kStatedError = 0.02;

// tau = alpha / d with alpha a linear ramp from a0 at s = lo to a1 at s = hi.
TfModel Ramp(double lo, double hi, double a0, double a1, double d) {
  TfModel tf;
  tf.rgbPoints = {0, 0.2, 0.5, 1.0, 1, 1.0, 0.4, 0.1};
  tf.points = {0, a0, 0.5, 0.0, 1, a1, 0.5, 0.0};
  tf.range = {lo, hi};
  tf.unitDistance = d;
  tf.attenuation = true;
  return tf;
}

json Timings(const std::string& dir, const json& scene, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"--timings", dir + "/t.json"};
  args.insert(args.end(), extra.begin(), extra.end());
  const RunResult r = RenderScene(dir, scene, "out.png", args);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return r.exitCode == 0 ? json::parse(ReadBytes(dir + "/t.json")) : json();
}

// The unit cube [0,1]^3 as 5 tets per cube, field f = a + g.x.
std::string CubeOfTets(const std::string& dir, double a, const Vec3& g, int n = 1) {
  auto grid = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, n, n, n, CubeSplit::kFiveTets);
  AddLinearPointField(grid, "f", a, g);
  WriteMesh(grid, dir + "/cube.vtu");
  return "cube.vtu";
}

// integral over the unit cube of tau(a + g.x) * w(x), w = |x - eye| / ((x - eye).dir)^3, by a
// 24^3-point Gauss-Legendre rule (the integrand is smooth: the eye is well outside the cube).
double PerspectiveIntegral(const TfModel& tf, double a, const Vec3& g, const CameraModel& cam) {
  constexpr int kN = 24;
  const GaussRule rule = GaussLegendre01(kN);
  const std::vector<double>&x = rule.x, &wt = rule.w;
  Vec3 dir{cam.focalPoint[0] - cam.position[0], cam.focalPoint[1] - cam.position[1], cam.focalPoint[2] - cam.position[2]};
  const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  for (double& d : dir) d /= len;
  double sum = 0;
  for (int i = 0; i < kN; ++i)
    for (int j = 0; j < kN; ++j)
      for (int k = 0; k < kN; ++k) {
        const Vec3 p{x[size_t(i)], x[size_t(j)], x[size_t(k)]};
        const Vec3 v{p[0] - cam.position[0], p[1] - cam.position[1], p[2] - cam.position[2]};
        const double z = v[0] * dir[0] + v[1] * dir[1] + v[2] * dir[2];
        const double r = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        const double s = a + g[0] * p[0] + g[1] * p[1] + g[2] * p[2];
        sum += wt[size_t(i)] * wt[size_t(j)] * wt[size_t(k)] * tf.Tau(s) * r / (z * z * z);
      }
  return sum;
}

// |drawn - predicted| within the Poisson z bound and the prediction's allowed error.
void ExpectDrawnMatchesPrediction(const json& t, double z, double allowed, const std::string& what) {
  const double drawn = t["particles"].get<double>(), mean = t["predicted_particles"].get<double>();
  const double lo = t["predicted_particles_bounds"][0].get<double>(), hi = t["predicted_particles_bounds"][1].get<double>();
  std::printf("[ %s ] drawn %.0f predicted %.1f bounds [%.1f, %.1f] candidates %.0f (z of the point value %.2f)\n",
              what.c_str(), drawn, mean, lo, hi, t["predicted_candidates"].get<double>(),
              (drawn - mean) / std::sqrt(std::max(mean, 1.0)));
  ASSERT_GT(mean, 1000) << what << ": the scene should draw enough particles to test";
  EXPECT_LE(lo, mean) << what;
  EXPECT_LE(mean, hi) << what;
  // Sure: the drawn mean lies in [lo, hi].
  EXPECT_GE(drawn, lo - z * std::sqrt(std::max(lo, 1.0))) << what;
  EXPECT_LE(drawn, hi + z * std::sqrt(hi)) << what;
  // Stated: the point value errs by at most `allowed` (relative) beside the Poisson noise.
  EXPECT_LE(std::fabs(drawn - mean), z * std::sqrt(mean) + allowed * mean) << what;
}

TEST(ParticlePrediction, CubeOfTetsWithALinearRampMatchesTheAnalyticIntegral) {
  const std::string dir = MakeTempDir("predict-analytic");
  const double a = 0.2;
  const Vec3 g{0.3, 0.25, 0.15};  // f in [0.2, 0.9] over the cube
  const std::string mesh = CubeOfTets(dir, a, g);
  const TfModel tf = Ramp(0.0, 1.0, 0.1, 0.9, 2.0);  // tau = (0.1 + 0.8 s) / 2: linear in x
  const int W = 48, H = 40, passes = 16;
  const double z = BonferroniZ(kFamilyAlpha, 2);

  // Parallel: w = 1 and k = (H/2) / parallel_scale, so N = passes k^2 tau(centre) (tau linear, volume 1).
  CameraModel par;
  par.position = {0.5, 0.5, 6};
  par.focalPoint = {0.5, 0.5, 0.5};
  par.parallel = true;
  par.parallelScale = 1.2;
  json scene = FieldScene(mesh, W, H, {0, 0, 0}, par, tf, passes, int(TestSeed(7)));
  scene["render"]["pass_sampling"] = "independent";
  json t = Timings(dir, scene);
  ASSERT_FALSE(t.is_null());
  const double k = (H / 2.0) / par.parallelScale;
  const double analytic = passes * k * k * tf.Tau(a + 0.5 * (g[0] + g[1] + g[2]));
  EXPECT_NEAR(t["predicted_particles"].get<double>(), analytic, 1e-5 * analytic);
  EXPECT_NEAR(t["predicted_particles_bounds"][0].get<double>(), analytic, 1e-5 * analytic);
  EXPECT_NEAR(t["predicted_particles_bounds"][1].get<double>(), analytic, 1e-5 * analytic);
  const double drawn = t["particles"].get<double>();
  EXPECT_LE(std::fabs(drawn - analytic), z * std::sqrt(analytic)) << "drawn " << drawn << " analytic " << analytic;

  // Perspective: k = (H/2) / tan(fov/2), N = passes k^2 integral tau w dV.
  CameraModel per;
  per.position = {1.9, 1.4, 5.5};
  per.focalPoint = {0.5, 0.5, 0.5};
  per.viewAngle = 30;
  scene = FieldScene(mesh, W, H, {0, 0, 0}, per, tf, passes, int(TestSeed(8)));
  scene["render"]["pass_sampling"] = "independent";
  t = Timings(dir, scene);
  ASSERT_FALSE(t.is_null());
  const double kp = (H / 2.0) / std::tan(per.viewAngle * M_PI / 360.0);
  const double exact = passes * kp * kp * PerspectiveIntegral(tf, a, g, per);
  const double predicted = t["predicted_particles"].get<double>();
  std::printf("[ perspective cube ] analytic %.3f predicted %.3f (relative %.2e) drawn %.0f\n", exact, predicted,
              predicted / exact - 1, t["particles"].get<double>());
  EXPECT_LE(t["predicted_particles_bounds"][0].get<double>(), exact);
  EXPECT_GE(t["predicted_particles_bounds"][1].get<double>(), exact);
  // Five tets of size ~1 at distance ~5.5: the second-order error (size / distance)^2 / 4 or so.
  EXPECT_NEAR(predicted, exact, 0.01 * exact);
  EXPECT_LE(std::fabs(t["particles"].get<double>() - exact), z * std::sqrt(exact));
}

// Drawn particles against the prediction over scenes of every kind of cell and camera.
TEST(ParticlePrediction, DrawnParticlesArePoissonWithThePredictedMean) {
  struct Case {
    std::string name;
    CubeSplit split;
    CameraModel cam;
    int subdivide = 0;
    bool nearRefined = false;  // the scene must refine cells near the eye
  };
  auto camera = [](Vec3 position, Vec3 focal, double angle) {
    CameraModel c;
    c.position = position;
    c.focalPoint = focal;
    c.viewAngle = angle;
    return c;
  };
  const std::vector<Case> cases = {
      {"tets, outside", CubeSplit::kSixTets, camera({1.2, 0.9, 3.2}, {0.5, 0.5, 0.5}, 30)},
      {"hexes, outside", CubeSplit::kHex, camera({-1.0, 1.6, 3.0}, {0.5, 0.5, 0.5}, 30)},
      {"mixed kinds, outside", CubeSplit::kMixed, camera({1.8, -0.9, 2.6}, {0.5, 0.5, 0.5}, 30)},
      {"tets, near the cells (refined)", CubeSplit::kFiveTets, camera({0.45, 0.52, 1.06}, {0.5, 0.5, 0.0}, 120), 0, true},
      {"tets, camera inside", CubeSplit::kSixTets, camera({0.5, 0.45, 0.55}, {0.5, 0.45, -1.0}, 60), 0, true},
      {"tets, subdivide 2", CubeSplit::kSixTets, camera({1.2, 0.9, 3.2}, {0.5, 0.5, 0.5}, 30), 2},
  };
  const double z = BonferroniZ(kFamilyAlpha, int(cases.size()));
  for (size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const std::string dir = MakeTempDir("predict-drawn");
    auto grid = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, c.nearRefined ? 2 : 4, c.nearRefined ? 2 : 4, c.nearRefined ? 2 : 4,
                            c.split);
    AddLinearPointField(grid, "f", 0.1, {0.5, 0.2, 0.2});
    WriteMesh(grid, dir + "/m.vtu");
    json scene = FieldScene("m.vtu", 96, 72, {0, 0, 0}, c.cam, Ramp(0.0, 1.0, 0.05, 0.6, 1.0), 12,
                            int(TestSeed(100 + uint32_t(i))));
    scene["render"]["pass_sampling"] = "independent";
    if (c.subdivide) scene["render"]["subdivide"] = c.subdivide;
    scene["render"]["work_budget"] = 1e12;
    const json t = Timings(dir, scene);
    ASSERT_FALSE(t.is_null()) << c.name;
    if (c.nearRefined) EXPECT_GT(t["near_cells_refined"].get<double>(), 0) << c.name << ": " << t.dump();
    ExpectDrawnMatchesPrediction(t, z, kStatedError, c.name);
  }
}

// The refusal names the particles beside the candidates, and says why the bound is loose.
TEST(ParticlePrediction, RefusalNamesCandidatesAndParticles) {
  const std::string dir = MakeTempDir("predict-refusal");
  const std::string mesh = CubeOfTets(dir, 0.2, {0.3, 0.25, 0.15}, 2);
  CameraModel cam;
  cam.position = {1.9, 1.4, 5.5};
  cam.focalPoint = {0.5, 0.5, 0.5};
  json scene = FieldScene(mesh, 48, 40, {0, 0, 0}, cam, Ramp(0.0, 1.0, 0.1, 0.9, 2.0), 8, 1);
  scene["render"]["work_budget"] = 10;
  ExpectError(RenderScene(dir, scene, "out.png"), 2,
              {"work budget", "candidates", "for about", "particles", "render.work_budget"});
}

}  // namespace
}  // namespace pbvr::test

namespace pbvr::test {
namespace {

// The memory check names the buffer past the (faked: $PBVR_MEM_AVAILABLE_MB) available memory.
TEST(FrameMemory, FramePastAvailableMemoryIsRefusedNamingTheBuffer) {
  const std::string dir = MakeTempDir("predict-memory");
  const std::string mesh = CubeOfTets(dir, 0.2, {0.3, 0.25, 0.15}, 2);
  CameraModel cam;
  cam.position = {1.9, 1.4, 5.5};
  cam.focalPoint = {0.5, 0.5, 0.5};
  // 256^2 pixels x 64 passes x 8 bytes = 32 MB of z-buffers in one batch; the pixel sums take 3.5 MB.
  json scene = FieldScene(mesh, 256, 256, {0, 0, 0}, cam, Ramp(0.0, 1.0, 0.1, 0.9, 2.0), 64, 1);
  scene["render"]["batch_memory_mb"] = 32;
  ExpectError(RenderScene(dir, scene, "out.png", {}, {{"PBVR_MEM_AVAILABLE_MB", "20"}}), 2,
              {"work budget", "MB on rank 0", "20 MB are available", "the largest is the z-buffers of a batch",
               "render.batch_memory_mb"});
  // Control: with room for them it renders.
  const RunResult ok = RenderScene(dir, scene, "out.png", {}, {{"PBVR_MEM_AVAILABLE_MB", "60"}});
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  // The compositor's pixel sums (56 bytes per fine pixel: 1024^2 x 4^2 = 896 MB), before they are allocated.
  scene["image"]["width"] = 1024;
  scene["image"]["height"] = 1024;
  scene["render"]["subpixel_level"] = 4;
  scene["render"]["passes"] = 1;
  ExpectError(RenderScene(dir, scene, "out.png", {}, {{"PBVR_MEM_AVAILABLE_MB", "200"}}), 2,
              {"work budget", "pixel sums", "896 MB on rank 0", "subpixel_level"});
}

}  // namespace
}  // namespace pbvr::test
