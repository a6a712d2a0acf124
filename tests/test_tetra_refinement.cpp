// Streaming tet subdivision (node/device/kernels/TetraRefinement.h): 8 children of 1/8 the volume that tile
// the parent, a linear field unchanged, and the depth-first stack equal to direct refinement.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "node/device/DeviceMath.h"
#include "tests/StatTest.h"

namespace pbvr::device {
namespace {

const float kParent[12] = {0.1f, -0.2f, 0.3f, 2.0f, 0.1f, -0.4f, 0.3f, 1.7f, 0.2f, -0.5f, 0.4f, 1.9f};
float Field(const float* x) { return 1.5f * x[0] - 0.7f * x[1] + 0.25f * x[2] + 0.3f; }

double SignedVolume(const float v[12]) {
  double a[3], b[3], c[3];
  for (int k = 0; k < 3; ++k) a[k] = v[3 + k] - v[k], b[k] = v[6 + k] - v[k], c[k] = v[9 + k] - v[k];
  return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
}

// Barycentric coordinates of p in tet v; inside when all are >= -eps.
bool Inside(const float v[12], const double p[3], double eps) {
  const double total = SignedVolume(v);
  for (int i = 0; i < 4; ++i) {
    float w[12];
    for (int k = 0; k < 12; ++k) w[k] = v[k];
    for (int k = 0; k < 3; ++k) w[3 * i + k] = float(p[k]);
    if (SignedVolume(w) / total < -eps) return false;
  }
  return true;
}

void Parent(float v[12], float s[4]) {
  for (int i = 0; i < 12; ++i) v[i] = kParent[i];
  for (int i = 0; i < 4; ++i) s[i] = Field(&kParent[3 * i]);
}

TEST(TetraRefinement, ChildrenHaveAnEighthOfTheVolumeAndKeepTheLinearField) {
  const double parentVolume = std::abs(SignedVolume(kParent));
  for (int levels = 1; levels <= 3; ++levels) {
    const uint32_t n = 1u << (3 * levels);
    double sum = 0;
    for (uint32_t c = 0; c < n; ++c) {
      float v[12], s[4];
      Parent(v, s);
      RefineTetra(c, levels, v, s);
      const double vol = std::abs(SignedVolume(v));
      EXPECT_NEAR(vol, parentVolume / n, 1e-6 * parentVolume) << "level " << levels << " child " << c;
      sum += vol;
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(s[i], Field(&v[3 * i]), 2e-6f) << "child " << c << " vertex " << i;
    }
    EXPECT_NEAR(sum, parentVolume, 1e-5 * parentVolume);
  }
}

TEST(TetraRefinement, ChildrenTileTheParent) {
  std::mt19937 rng(pbvr::test::TestSeed(5));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(0, 1);
  const int levels = 2;
  std::vector<std::array<float, 12>> children(64);
  for (uint32_t c = 0; c < 64; ++c) {
    float s[4];
    Parent(children[c].data(), s);
    RefineTetra(c, levels, children[c].data(), s);
  }
  for (int trial = 0; trial < 2000; ++trial) {
    float b[4];
    SampleUniformTetrahedron(float(u(rng)), float(u(rng)), float(u(rng)), b);
    double p[3] = {0, 0, 0};
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 3; ++k) p[k] += b[i] * kParent[3 * i + k];
    int strictly = 0, loosely = 0;
    for (const auto& child : children) {
      strictly += Inside(child.data(), p, -1e-4);  // well inside
      loosely += Inside(child.data(), p, 1e-4);
    }
    EXPECT_LE(strictly, 1) << "children overlap at trial " << trial;
    EXPECT_GE(loosely, 1) << "a gap between children at trial " << trial;
  }
}

TEST(TetraRefinement, DepthFirstStackMatchesDirectRefinement) {
  std::mt19937 rng(pbvr::test::TestSeed(9));  // $PBVR_TEST_SEED
  for (int levels = 1; levels <= PBVR_MAX_SUBDIVIDE; ++levels) {
    const uint32_t n = 1u << (3 * levels);
    float v0[12], s0[4];
    Parent(v0, s0);
    RefinementStack st;
    RefinementStart(&st, v0, s0);
    std::vector<uint32_t> order;
    for (uint32_t c = 0; c < std::min(n, 4096u); ++c) order.push_back(c);  // in order, as the kernel walks
    for (int k = 0; k < 200; ++k) order.push_back(uint32_t(rng() % n));  // and jumps
    for (uint32_t c : order) {
      RefineTo(&st, c, levels);
      float v[12], s[4];
      Parent(v, s);
      RefineTetra(c, levels, v, s);
      for (int i = 0; i < 12; ++i) ASSERT_EQ(st.v[levels][i], v[i]) << "level " << levels << " child " << c;
      for (int i = 0; i < 4; ++i) ASSERT_EQ(st.s[levels][i], s[i]) << "level " << levels << " child " << c;
    }
  }
}

}  // namespace
}  // namespace pbvr::device
