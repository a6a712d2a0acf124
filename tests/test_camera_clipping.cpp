// Camera clipping as VTK's vtkRenderer::ResetCameraClippingRange sets it (near and far follow the
// data's bounds, not the focal distance), and the work budget's refusal. End to end with the pbvr
// binary: a homogeneous slab seen with a far focal point renders as with a near one, against
// the closed form I = c (1 - exp(-tau L)) + bg exp(-tau L); a camera inside the slab renders the
// part in front of it (L = distance to the far face less the near plane), which also exercises the
// near-eye refinement (node/device/NearRefinement.h), so it tests that refinement keeps the image
// unbiased.
//
// False alarms: each image is tested per channel (4) by |mean residual| <= z SE; 2 images x 4
// channels = 8 comparisons at a family-wise rate of 1e-3 (Bonferroni, z = BonferroniZ(1e-3, 8) =
// 3.8). The render seeds come from $PBVR_TEST_SEED where set (FieldScene, StatTest.h). Power: the
// old near plane (beyond the slab) renders the background, hundreds of SE away.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "node/scene/Camera.h"
#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

const double kSigmas = BonferroniZ(1e-3, 8);
constexpr int kW = 40, kH = 40;
const Vec3 kLo{-2, -2, -0.5}, kHi{2, 2, 0.5};  // slab: thickness 1 along z, 4 x 4 across

TEST(ClippingRange, OutsideTheBoxAsVtk) {
  // Box [-1,1]^3 seen from z = 5 down -z: corner depths [4, 6]; near = 0.99*4 - 0.5*(6-4) = 2.96,
  // far = 1.01*6 + 0.5*(6-2.96) = 7.58; 0.001 far < near.
  CameraSpec cam;
  cam.position = {0, 0, 5};
  cam.focalPoint = {0, 0, 0};
  const ClippingPlanes p = ClippingRange(cam, {-1, 1, -1, 1, -1, 1});
  EXPECT_NEAR(p.nearZ, 2.96, 1e-12);
  EXPECT_NEAR(p.farZ, 7.58, 1e-12);
  // The focal distance plays no part.
  cam.focalPoint = {0, 0, -1e6};
  const ClippingPlanes q = ClippingRange(cam, {-1, 1, -1, 1, -1, 1});
  EXPECT_EQ(p.nearZ, q.nearZ);
  EXPECT_EQ(p.farZ, q.farZ);
}

TEST(ClippingRange, InsideTheBoxNearIsToleranceTimesFar) {
  // Eye at the centre: depths [-1, 1] -> near clamped to 0, then 0 - 0.5*1 < 0;
  // far = 1.01 + 0.5*(1 + 0.5) = 1.76; near = 0.001 * far.
  CameraSpec cam;
  cam.position = {0, 0, 0};
  cam.focalPoint = {0, 0, -3};
  const ClippingPlanes p = ClippingRange(cam, {-1, 1, -1, 1, -1, 1});
  EXPECT_NEAR(p.farZ, 1.76, 1e-12);
  EXPECT_NEAR(p.nearZ, 0.00176, 1e-12);
}

TEST(ClippingRange, ThinBoxGetsTheMinimumGap) {
  // A flat box at depth 10: range [10, 10] widened to 0.2 tan(15 deg) * 10 = 0.5359 around it.
  CameraSpec cam;
  cam.position = {0, 0, 10};
  cam.focalPoint = {0, 0, 0};
  const ClippingPlanes p = ClippingRange(cam, {-1, 1, -1, 1, 0, 0});
  const double gap = 0.2 * std::tan(15.0 * M_PI / 180.0) * 10;
  const double n0 = 10 - gap / 2, f0 = 10 + gap / 2;
  const double n1 = 0.99 * n0 - 0.5 * (f0 - n0), f1 = 1.01 * f0 + 0.5 * (f0 - n1);
  EXPECT_NEAR(p.nearZ, n1, 1e-9);
  EXPECT_NEAR(p.farZ, f1, 1e-9);
}

struct SlabRender {
  Image img;
  std::string bytes;
};

SlabRender RenderSlab(const std::string& dir, const CameraModel& cam, const TfModel& tf, int passes, int seed,
                      const std::string& name) {
  nlohmann::json scene = FieldScene("slab.vtu", kW, kH, {0.1, 0.3, 0.6}, cam, tf, passes, seed);
  const RunResult r = RenderScene(dir, scene, name);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  SlabRender out;
  if (r.exitCode != 0) return out;
  out.img = ReadImage(dir + "/" + name);
  out.bytes = ReadBytes(dir + "/" + name);
  return out;
}

// Residual of every pixel against the closed form, with the path length `length(ray)`.
void ExpectClosedForm(const Image& img, const CameraModel& cam, double tau, const std::array<double, 3>& c,
                      const std::array<double, 3>& bg, int passes,
                      const std::function<double(const Ray&)>& length, const std::string& what) {
  ASSERT_EQ(img.width, kW);
  ASSERT_EQ(img.channels, 4);
  std::vector<int> pixels;
  std::vector<Rgba> expected(size_t(kW) * kH);
  std::vector<double> modelVar(4, 0.0);
  const double q = 1.0 / 1023.0;
  for (int p = 0; p < kW * kH; ++p) {
    const Ray ray = PixelRay(cam, kW, kH, p % kW, p / kW);
    expected[size_t(p)] = HomogeneousPixel(tau, length(ray), c, bg);
    pixels.push_back(p);
    const double T = 1 - expected[size_t(p)][3];
    for (int ch = 0; ch < 3; ++ch)
      modelVar[ch] += ((c[ch] - bg[ch]) * (c[ch] - bg[ch]) * T * (1 - T) + (1 - T) * q * q / 4) / passes;
    modelVar[3] += T * (1 - T) / passes;
  }
  for (int ch = 0; ch < 4; ++ch) {
    const MeanSe s = ResidualStats(img, expected, pixels, ch);
    const double se = std::max(s.se, std::sqrt(modelVar[ch] / pixels.size() / pixels.size())) + 1e-6;
    EXPECT_LE(std::abs(s.mean), kSigmas * se)
        << what << " channel " << ch << ": residual " << Describe(s) << " rendered "
        << ValueStats(img, pixels, ch).mean;
  }
}

class CameraClippingSlab : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("clip");
    auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 2, CubeSplit::kSixTets);
    AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
    WriteMesh(grid, dir_ + "/slab.vtu");
  }
  std::string dir_;
  const std::array<double, 3> c_{0.9, 0.5, 0.1}, bg_{0.1, 0.3, 0.6};
  const double alpha_ = 0.5, d_ = 1.0;
  double Tau() const { return -std::log1p(-alpha_) / d_; }
  TfModel Tf() const { return TfModel::Constant(c_, alpha_, d_, {0.0, 2.0}); }
};

// With the near plane at 1 % of the focal distance (the old rule), a focal point 1000 units away put
// it at 10, beyond the whole slab: a black... background image. Now the near plane follows the data.
TEST_F(CameraClippingSlab, FarFocalPointRendersAsNearOne) {
  CameraModel near;
  near.position = {0, 0, 5};
  near.focalPoint = {0, 0, 0};
  near.viewAngle = 30;  // the far face's view is +-1.47: inside the slab's +-2
  CameraModel far = near;
  far.focalPoint = {0, 0, -1000};
  const int passes = 16, seed = 4101;
  const SlabRender a = RenderSlab(dir_, near, Tf(), passes, seed, "near.exr");
  const SlabRender b = RenderSlab(dir_, far, Tf(), passes, seed, "far.exr");
  ASSERT_FALSE(a.bytes.empty());
  ASSERT_FALSE(b.bytes.empty());
  // Same position and direction: same view, same near plane, so the same bytes.
  EXPECT_TRUE(a.bytes == b.bytes) << "the focal distance changed the image";
  ExpectClosedForm(b.img, far, Tau(), c_, bg_, passes,
                   [](const Ray& r) { return 1.0 / std::abs(r.dir[2]); }, "far focal point");
}

// The eye inside the slab at z = 0.2 looking down -z: what lies in front, from the near plane to
// the far face z = -0.5, at view depths [near, 0.7].
TEST_F(CameraClippingSlab, CameraInsideRendersWhatLiesInFront) {
  CameraModel cam;
  cam.position = {0, 0, 0.2};
  cam.focalPoint = {0, 0, -1};
  cam.viewAngle = 30;
  CameraSpec spec;
  spec.position = cam.position;
  spec.focalPoint = cam.focalPoint;
  const double nearZ = ClippingRange(spec, {kLo[0], kHi[0], kLo[1], kHi[1], kLo[2], kHi[2]}).nearZ;
  // VTK's rule by hand: depths [-0.3, 0.7] -> [0, 0.7]; near 0 - 0.35 < 0; far = 1.01*0.7 +
  // 0.5*(0.7 + 0.35) = 1.232; near = 0.001 far.
  EXPECT_NEAR(nearZ, 0.001232, 1e-9);
  const int passes = 16;
  const SlabRender a = RenderSlab(dir_, cam, Tf(), passes, 4202, "inside.exr");
  ASSERT_FALSE(a.bytes.empty());
  ExpectClosedForm(a.img, cam, Tau(), c_, bg_, passes,
                   [&](const Ray& r) { return (0.7 - nearZ) / std::abs(r.dir[2]); }, "camera inside");
}

// A frame past its work budget is refused before it renders: exit 2, one line naming what to change.
TEST_F(CameraClippingSlab, FramePastTheBudgetIsRefused) {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.focalPoint = {0, 0, 0};
  nlohmann::json scene = FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, Tf(), 4, 1);
  scene["render"]["work_budget"] = 10;
  RunResult r = RenderScene(dir_, scene, "refused.png");
  ExpectError(r, 2, {"work budget", "candidates", "render.passes", "unit_distance", "render.work_budget"});
  EXPECT_FALSE(FileExists(dir_ + "/refused.png"));
  // The flag raises it.
  r = RenderScene(dir_, scene, "allowed.png", {"--work-budget", "1e9"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  // A bad budget is a scene error naming the key.
  scene["render"]["work_budget"] = -1;
  r = RenderScene(dir_, scene, "bad.png");
  ExpectError(r, 2, {"render.work_budget"});
}

// serve: a request past the budget is a bad request: the frames before it are written, then the
// server ends with exit 2 and one line naming the request.
TEST_F(CameraClippingSlab, ServeRequestPastTheBudgetIsABadRequest) {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.focalPoint = {0, 0, 0};
  WriteJson(FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, Tf(), 4, 1), dir_ + "/scene.json");
  WriteText(dir_ + "/requests.jsonl", "{\"output\": \"" + dir_ + "/f1.png\"}\n{\"output\": \"" + dir_ +
                                          "/f2.png\", \"render\": {\"work_budget\": 10}}\n");
  const RunResult r = RunPbvr({"serve", dir_ + "/scene.json"}, {}, "", 240, dir_ + "/requests.jsonl");
  ExpectError(r, 2, {"request 2", "work budget"});
  EXPECT_TRUE(FileExists(dir_ + "/f1.png"));
  EXPECT_FALSE(FileExists(dir_ + "/f2.png"));
}

// The library (pbvr::Renderer::Render through tests/api/api_driver.cpp), 2 ranks: a frame past the
// budget is a UsageError on every rank.
TEST_F(CameraClippingSlab, LibraryFramePastTheBudgetIsAUsageErrorOnEveryRank) {
  CameraModel cam;
  cam.position = {0, 0, 5};
  cam.focalPoint = {0, 0, 0};
  nlohmann::json frame = FieldScene("slab.vtu", kW, kH, {0, 0, 0}, cam, Tf(), 4, 1);
  frame.erase("mesh");
  frame.erase("field");
  frame.erase("component");
  frame["render"]["work_budget"] = 10;
  WriteJson(frame, dir_ + "/frame.json");
  const RunResult r = RunMpiBinary(PBVR_API_DRIVER, dir_, 2,
                                   {"cpp", dir_ + "/slab.vtu", "f", dir_ + "/frame.json", dir_ + "/lib.exr", "none"},
                                   "/dev/null", "", 120);
  EXPECT_EQ(r.exitCode, 2) << r.command << "\n" << r.err;
  for (int rank : {0, 1})
    EXPECT_NE(r.err.find("rank " + std::to_string(rank) + ": UsageError: work budget"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("this rank only"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace pbvr::test
