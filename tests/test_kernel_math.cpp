// The kernels' maths (node/device/kernels/*.h) compiled as C++: sampling, Poisson counts, fragment packing,
// projection and the density weight.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/Image.h"
#include "node/scene/Camera.h"
#include "node/device/DeviceMath.h"
#include "tests/StatTest.h"

namespace pbvr::device {
namespace {

TEST(KernelMath, UniformTetrahedronIsUniform) {
  RngStream rng = RngStart(pbvr::test::TestSeed(7), 0, 42, 0, PBVR_TAG_PARTICLE);
  const int n = 200000;
  int nearVertex0 = 0;
  double mean[4] = {0, 0, 0, 0};
  for (int i = 0; i < n; ++i) {
    float b[4];
    SampleUniformTetrahedron(RngUniform(&rng), RngUniform(&rng), RngUniform(&rng), b);
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      ASSERT_GE(b[k], -1e-6f);
      sum += b[k];
      mean[k] += b[k] / n;
    }
    ASSERT_NEAR(sum, 1.0f, 1e-5f);
    nearVertex0 += b[0] > 0.5f;  // the corner tet scaled by 1/2 holds 1/8 of the volume
  }
  for (double m : mean) EXPECT_NEAR(m, 0.25, 0.003);
  EXPECT_NEAR(double(nearVertex0) / n, 0.125, 0.003);
}

// PTRS's log k! (k >= 10, Stirling's series) against the C library's lgamma.
TEST(KernelMath, LogFactorialMatchesLgamma) {
  for (double k = 10; k < 2e6; k = std::floor(k * 1.1) + 1) {
    const double want = std::lgamma(k + 1.0);
    ASSERT_NEAR(LogFactorial(k), want, 1e-12 * want) << "k = " << k;
  }
}

// 16 comparisons (mean and sample variance at 8 means, each against its sampling distribution under
// Poisson) at a family-wise false-alarm rate of 1e-3 (Bonferroni); seed from $PBVR_TEST_SEED.
TEST(KernelMath, PoissonMeanAndVariance) {
  const double z = pbvr::test::BonferroniZ(1e-3, 16);
  for (double lambda : {0.05, 0.7, 4.0, 9.9, 10.1, 37.0, 2500.0, 1e6}) {
    const int n = 40000;
    double s = 0, s2 = 0;
    for (int i = 0; i < n; ++i) {
      RngStream rng = RngStart(pbvr::test::TestSeed(3), 1, uint64_t(i), 0, PBVR_TAG_COUNT);
      double k = SamplePoisson(lambda, &rng);
      s += k;
      s2 += k * k;
    }
    const double mean = s / n, var = (s2 - n * mean * mean) / (n - 1);
    EXPECT_NEAR(mean, lambda, z * std::sqrt(lambda / n)) << lambda;
    EXPECT_NEAR(var, lambda, z * std::sqrt((lambda + 2 * lambda * lambda) / n)) << lambda;  // (mu4 - sigma^4) / n
  }
  RngStream rng = RngStart(1, 1, 1, 0, 0);
  EXPECT_EQ(SamplePoisson(0.0, &rng), 0u);
  EXPECT_EQ(SamplePoisson(std::nan(""), &rng), 0u);
}

TEST(KernelMath, RngIsDeterministicAndOpen) {
  RngStream a = RngStart(5, 2, 1ull << 40, 9, PBVR_TAG_PARTICLE), b = a;
  for (int i = 0; i < 1000; ++i) {
    float u = RngUniform(&a);
    ASSERT_EQ(u, RngUniform(&b));
    ASSERT_GT(u, 0.0f);
    ASSERT_LT(u, 1.0f);
  }
  RngStream c = RngStart(5, 3, 1ull << 40, 9, PBVR_TAG_PARTICLE);
  EXPECT_NE(RngUniform(&c), RngUniform(&b));
}

TEST(KernelMath, DepthKeyPreservesOrder) {
  std::vector<float> z = {-1e30f, -5.0f, -1e-20f, -0.0f, 0.0f, 1e-30f, 0.5f, 1.0f, 3.0f, 1e30f};
  for (size_t i = 1; i < z.size(); ++i) EXPECT_LE(DepthKey(z[i - 1]), DepthKey(z[i])) << z[i];
  EXPECT_LT(PackFragment(0, 1.0f, 1023, 1023, 1023), PackFragment(0, 1.5f, 0, 0, 0));
  EXPECT_LT(PackFragment(0, 1e30f, 1023, 1023, 1023), PBVR_EMPTY_FRAGMENT);
  pbvr_u64 f = PackFragment(3, 2.0f, 1, 512, 1023);
  EXPECT_FLOAT_EQ(FragmentChannel(f, 0), 1.0f / 1023);
  EXPECT_FLOAT_EQ(FragmentChannel(f, 1), 512.0f / 1023);
  EXPECT_FLOAT_EQ(FragmentChannel(f, 2), 1.0f);
}

// A batch's fragments beat those left by every earlier batch since the fill (min-z keeps its own),
// and the averager's test (common/Image.h) tells them apart.
TEST(KernelMath, LaterEpochsWinTheDepthTest) {
  static_assert(kFragmentEpochs == PBVR_FRAGMENT_EPOCHS, "compositor and kernels agree");
  for (pbvr_u32 e = 0; e + 1 < PBVR_FRAGMENT_EPOCHS; ++e)
    EXPECT_LT(PackFragment(e + 1, 1e30f, 1023, 1023, 1023), PackFragment(e, -1e30f, 0, 0, 0)) << e;
  for (pbvr_u32 e = 0; e < PBVR_FRAGMENT_EPOCHS; ++e)
    for (pbvr_u32 a = 0; a < PBVR_FRAGMENT_EPOCHS; ++a)
      EXPECT_EQ(FragmentOfEpoch(PackFragment(a, 0.5f, 7, 8, 9), e), a == e) << a << " " << e;
  EXPECT_FALSE(FragmentOfEpoch(PBVR_EMPTY_FRAGMENT, 0));
}

TEST(KernelMath, DitheredQuantizationIsUnbiased) {
  for (float c : {0.0f, 0.1234f, 0.5f, 0.77777f, 1.0f}) {
    const int n = 100000;
    double s = 0;
    for (int i = 0; i < n; ++i) s += Quantize10(c, (i + 0.5f) / n);
    EXPECT_NEAR(s / n / 1023.0, c, 2e-6) << c;
  }
}

// 200 x 100 pixels, 40 degrees, from (0, 0, 10) down -z.
ViewParams FrontView() {
  CameraSpec cam;
  cam.position = {0, 0, 10};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 1, 0};
  cam.viewAngle = 40;
  return MakeViewParams(cam, 200, 100, {0, 0, 0});
}

// One pixel's frustum at depth z has cross-section (z / pixelScale)^2 and the density weight is
// 1 / (A(z) cos(phi)) / pixelScale^2.
TEST(KernelMath, PerspectiveFootprintAndWeight) {
  ViewParams vp = FrontView();
  const float centre[3] = {0, 0, 0};
  Projection p = ProjectPoint(&vp, centre);
  EXPECT_FLOAT_EQ(p.sx, 100.0f);
  EXPECT_FLOAT_EQ(p.sy, 50.0f);
  EXPECT_FLOAT_EQ(p.depth, 10.0f);
  // The image top edge is at half the vertical field of view.
  const float top[3] = {0, float(10.0 * std::tan(20.0 * M_PI / 180.0)), 0};
  EXPECT_NEAR(ProjectPoint(&vp, top).sy, 0.0f, 1e-3f);
  // A point one pixel side to the right moves one pixel.
  const double side = 10.0 / vp.pixelScale;
  const float right[3] = {float(side), 0, 0};
  EXPECT_NEAR(ProjectPoint(&vp, right).sx, 101.0f, 1e-3f);
  // Off axis: weight = |v| / z^3.
  const float off[3] = {3, 2, -5};
  Projection q = ProjectPoint(&vp, off);
  const double r = std::sqrt(9.0 + 4.0 + 225.0);
  EXPECT_NEAR(q.weight, r / (15.0 * 15.0 * 15.0), 1e-9);
  const float behind[3] = {0, 0, 11};
  EXPECT_FALSE(ProjectPoint(&vp, behind).valid);
}

// The plan's per-cell view bound: every point of a tet in front of the eye weighs at most wMax;
// cells entirely off the image or behind the eye are rejected, cells straddling the eye plane kept.
TEST(KernelMath, CellViewBoundBoundsTheWeightAndCullsOffImageCells) {
  const ViewParams vp = FrontView();
  RngStream rng = RngStart(5, 0, 1, 0, PBVR_TAG_PARTICLE);
  int kept = 0, culled = 0;
  for (int t = 0; t < 2000; ++t) {
    float v[12];
    for (int i = 0; i < 4; ++i)
      for (int d = 0; d < 3; ++d) v[3 * i + d] = (d == 2 ? 12.0f : 16.0f) * (RngUniform(&rng) - 0.5f) + (i ? v[d] : 0.0f);
    float wMax = -1.0f;
    const int seen = CellViewBound(&vp, v, 4, &wMax);
    bool inFront = true, anyOnImage = false, allBehind = true;
    for (int i = 0; i < 4; ++i) {
      const Projection p = ProjectPoint(&vp, &v[3 * i]);
      inFront = inFront && p.valid;
      allBehind = allBehind && !p.valid;
      anyOnImage = anyOnImage || SplatPixel(&vp, p) >= 0;
    }
    if (allBehind) { EXPECT_EQ(seen, 0) << t; continue; }
    if (!inFront) { EXPECT_EQ(seen, 1) << "straddles the eye plane: kept, " << t; continue; }
    if (anyOnImage) {
      EXPECT_EQ(seen, 1) << t;  // a vertex on the image: never culled
    }
    if (!seen) { ++culled; continue; }
    ++kept;
    for (int k = 0; k < 50; ++k) {
      float b[4], x[3] = {0, 0, 0};
      SampleUniformTetrahedron(RngUniform(&rng), RngUniform(&rng), RngUniform(&rng), b);
      for (int i = 0; i < 4; ++i)
        for (int d = 0; d < 3; ++d) x[d] += b[i] * v[3 * i + d];
      ASSERT_LE(ProjectPoint(&vp, x).weight, wMax * (1.0f + 1e-5f)) << t;
    }
  }
  EXPECT_GT(kept, 100);
  EXPECT_GT(culled, 100);
}

TEST(KernelMath, ParallelFootprint) {
  CameraSpec cam;
  cam.position = {1, 2, 3};
  cam.focalPoint = {1, 2, 0};
  cam.parallel = true;
  cam.parallelScale = 2.0;
  ViewParams vp = MakeViewParams(cam, 64, 64, {1, 2, 0});
  const float top[3] = {0, 2, 0};   // relative to origin: at the top edge
  EXPECT_NEAR(ProjectPoint(&vp, top).sy, 0.0f, 1e-5f);
  EXPECT_FLOAT_EQ(ProjectPoint(&vp, top).weight, 1.0f);
  EXPECT_FLOAT_EQ(vp.pixelScale, 16.0f);  // 32 pixels per 2 world units
}

TEST(KernelMath, FittedCameraSeesTheBounds) {
  std::array<double, 6> b{-1, 3, 0, 2, 5, 6};
  CameraSpec cam = FitCamera(b);
  ViewParams vp = MakeViewParams(cam, 100, 100, {1, 1, 5.5});
  for (int i = 0; i < 8; ++i) {
    const float x[3] = {float((i & 1 ? b[1] : b[0]) - 1), float((i & 2 ? b[3] : b[2]) - 1),
                        float((i & 4 ? b[5] : b[4]) - 5.5)};
    Projection p = ProjectPoint(&vp, x);
    EXPECT_TRUE(p.valid);
    EXPECT_GE(p.sx, 0.0f);
    EXPECT_LE(p.sx, 100.0f);
    EXPECT_GE(p.sy, 0.0f);
    EXPECT_LE(p.sy, 100.0f);
  }
}

TEST(KernelMath, DegenerateCameraIsAnError) {
  CameraSpec cam;
  cam.position = cam.focalPoint = {1, 1, 1};
  EXPECT_THROW(MakeViewParams(cam, 10, 10, {0, 0, 0}), std::runtime_error);
  cam.position = {1, 1, 2};
  cam.viewUp = {0, 0, 1};
  EXPECT_THROW(MakeViewParams(cam, 10, 10, {0, 0, 0}), std::runtime_error);
}

}  // namespace
}  // namespace pbvr::device
