// Pyramids sampled in their own reference coordinates (node/device/kernels/PyramidShape.h): t drawn
// with density 3 (1 - t)^2, the candidate weighted by |D| / 3. Checked against closed forms: the
// weighted sample mean of 1 is the pyramid's volume (area x height / 3) and the weighted mean of x
// is its centroid (a quarter of the way from the base's centroid to the apex); the weight bound
// bounds the weight on twisted (non-planar) bases; the majorant of a plain hexahedron is unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "node/device/DeviceMath.h"

namespace pbvr {
namespace {

// A collapsed hexahedron (VTK pyramid as the mesh stores it): base b0..b3, apex a as nodes 4..7.
struct Pyramid {
  float v[24];
  float s[8];
};

Pyramid MakePyramid(const float base[4][3], const float apex[3]) {
  Pyramid p{};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) p.v[3 * i + k] = base[i][k];
  for (int i = 4; i < 8; ++i)
    for (int k = 0; k < 3; ++k) p.v[3 * i + k] = apex[k];
  return p;
}

TEST(PyramidShape, CollapsedHexahedraAreSampledAsPyramids) {
  const float base[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, apex[3] = {0.5f, 0.5f, 1};
  Pyramid p = MakePyramid(base, apex);
  EXPECT_EQ(device::SamplingKind(PBVR_KIND_HEXAHEDRON, p.v), PBVR_KIND_PYRAMID);
  EXPECT_EQ(device::SamplingKind(PBVR_KIND_WEDGE, p.v), PBVR_KIND_WEDGE);
  p.v[3 * 6] += 0.25f;  // one top node apart: a hexahedron
  EXPECT_EQ(device::SamplingKind(PBVR_KIND_HEXAHEDRON, p.v), PBVR_KIND_HEXAHEDRON);
  // A plain hexahedron keeps its |det J| bound and reference volume 1.
  EXPECT_EQ(device::SamplingWeightBound(PBVR_KIND_HEXAHEDRON, p.v), device::CellAbsDetJBound(PBVR_KIND_HEXAHEDRON, p.v));
  EXPECT_EQ(device::SamplingVolume(PBVR_KIND_HEXAHEDRON), 1.0f);
}

// Weighted means over N samples; each comparison at 5 standard errors (false-alarm rate 6e-7 per
// comparison, 4 per pyramid, 5 pyramids: below 1e-5 for the test), fresh seed each run.
TEST(PyramidShape, WeightedSamplesGiveVolumeAndCentroid) {
  std::random_device rd;
  const unsigned seed = rd();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (int shape = 0; shape < 5; ++shape) {
    // A planar parallelogram base (edges e1, e2 at the origin o) in a random plane, apex anywhere off it.
    float o[3], e1[3], e2[3], apex[3];
    for (int k = 0; k < 3; ++k) {
      o[k] = U(rng) - 0.5f;
      e1[k] = U(rng) - 0.5f;
      e2[k] = U(rng) - 0.5f;
      apex[k] = 2.0f * (U(rng) - 0.5f);
    }
    float base[4][3];
    for (int k = 0; k < 3; ++k) {
      base[0][k] = o[k];
      base[1][k] = o[k] + e1[k];
      base[2][k] = o[k] + e1[k] + e2[k];
      base[3][k] = o[k] + e2[k];
    }
    const Pyramid p = MakePyramid(base, apex);
    // Closed forms: volume = |e1 x e2 . (apex - o)| / 3; centroid = c_base + (apex - c_base) / 4.
    const double n[3] = {double(e1[1]) * e2[2] - double(e1[2]) * e2[1], double(e1[2]) * e2[0] - double(e1[0]) * e2[2],
                         double(e1[0]) * e2[1] - double(e1[1]) * e2[0]};
    const double volume = std::fabs(n[0] * (apex[0] - o[0]) + n[1] * (apex[1] - o[1]) + n[2] * (apex[2] - o[2])) / 3.0;
    double centroid[3];
    for (int k = 0; k < 3; ++k) {
      const double cb = o[k] + 0.5 * (e1[k] + e2[k]);
      centroid[k] = cb + 0.25 * (apex[k] - cb);
    }
    const int N = 400000;
    double sw = 0, sww = 0, swx[3] = {0, 0, 0}, swwx[3] = {0, 0, 0}, swwxx[3] = {0, 0, 0};
    const float bound = device::PyramidWeightBound(p.v);
    for (int i = 0; i < N; ++i) {
      float x[3], value, w;
      device::SamplePyramid(p.v, p.s, U(rng), U(rng), std::max(U(rng), 1e-7f), x, &value, &w);
      ASSERT_LE(w, bound * (1 + 1e-5f));
      sw += w;
      sww += double(w) * w;
      for (int k = 0; k < 3; ++k) {
        swx[k] += double(w) * x[k];
        swwx[k] += double(w) * w * x[k];
        swwxx[k] += double(w) * w * x[k] * x[k];
      }
    }
    const double mean = sw / N, se = std::sqrt((sww / N - mean * mean) / N);
    EXPECT_NEAR(mean, volume, 5 * se) << "shape " << shape << ", seed " << seed;
    for (int k = 0; k < 3; ++k) {
      // The ratio estimator sum(w x) / sum(w); its standard error from the residuals w (x - centroid).
      const double c = centroid[k];
      const double r2 = (swwxx[k] - 2 * c * swwx[k] + c * c * sww) / N;
      const double seRatio = std::sqrt(r2 / N) / mean;
      EXPECT_NEAR(swx[k] / sw, c, 5 * seRatio) << "shape " << shape << ", axis " << k << ", seed " << seed;
    }
  }
}

// Twisted bases (corners moved off the plane): the bound of |D| / 3 holds at random points.
TEST(PyramidShape, WeightBoundBoundsTwistedPyramids) {
  std::mt19937 rng(std::random_device{}());
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (int shape = 0; shape < 200; ++shape) {
    float base[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, apex[3] = {0.5f, 0.5f, 1};
    for (auto& b : base)
      for (float& c : b) c += 0.6f * (U(rng) - 0.5f);
    for (float& c : apex) c += 0.6f * (U(rng) - 0.5f);
    const Pyramid p = MakePyramid(base, apex);
    const float bound = device::PyramidWeightBound(p.v);
    for (int i = 0; i < 200; ++i) {
      float x[3], value, w;
      device::SamplePyramid(p.v, p.s, U(rng), U(rng), std::max(U(rng), 1e-7f), x, &value, &w);
      ASSERT_LE(w, bound * (1 + 1e-5f) + 1e-7f) << "shape " << shape;
    }
  }
}

}  // namespace
}  // namespace pbvr
