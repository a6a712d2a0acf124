// Pyramids sampled in their own reference coordinates (node/device/kernels/PyramidShape.h): t drawn
// with density 3 (1 - t)^2, the candidate weighted by |D| / 3. Checked against closed forms: the
// weighted sample mean of 1 is the pyramid's volume (area x height / 3, planar quadrilateral base)
// and the weighted mean of x is its centroid (a quarter of the way from the base's centroid to the apex); the weight bound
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
    // A planar convex quadrilateral base (corners at angles around a centre, in the plane of e1 and
    // e2 through o; not a parallelogram, so |D| varies), apex anywhere off the plane.
    float o[3], e1[3], e2[3], apex[3];
    for (int k = 0; k < 3; ++k) {
      o[k] = U(rng) - 0.5f;
      e1[k] = U(rng) - 0.5f;
      e2[k] = U(rng) - 0.5f;
      apex[k] = 2.0f * (U(rng) - 0.5f);
    }
    float base[4][3];
    double ab[4][2];
    for (int i = 0; i < 4; ++i) {
      const double angle = (i + 0.6 * (U(rng) - 0.5)) * M_PI / 2, radius = 0.5 + U(rng);
      ab[i][0] = radius * std::cos(angle);
      ab[i][1] = radius * std::sin(angle);
      for (int k = 0; k < 3; ++k) base[i][k] = float(o[k] + ab[i][0] * e1[k] + ab[i][1] * e2[k]);
    }
    const Pyramid p = MakePyramid(base, apex);
    // Closed forms: the base (triangles 012 and 023 in plane coordinates) has area A and centroid
    // cb; volume = A h / 3 with h the apex's height over the plane; centroid = cb + (apex - cb) / 4.
    auto tri = [&](int i, int j, int k, double c[2]) {
      const double a2 = (ab[j][0] - ab[i][0]) * (ab[k][1] - ab[i][1]) - (ab[k][0] - ab[i][0]) * (ab[j][1] - ab[i][1]);
      for (int d = 0; d < 2; ++d) c[d] = (ab[i][d] + ab[j][d] + ab[k][d]) / 3;
      return a2 / 2;
    };
    double c1[2], c2[2];
    const double A1 = tri(0, 1, 2, c1), A2 = tri(0, 2, 3, c2), A = A1 + A2;  // plane units
    const double n[3] = {double(e1[1]) * e2[2] - double(e1[2]) * e2[1], double(e1[2]) * e2[0] - double(e1[0]) * e2[2],
                         double(e1[0]) * e2[1] - double(e1[1]) * e2[0]};
    const double volume =
        std::fabs(A * (n[0] * (apex[0] - o[0]) + n[1] * (apex[1] - o[1]) + n[2] * (apex[2] - o[2]))) / 3.0;
    double centroid[3];
    for (int k = 0; k < 3; ++k) {
      const double a = (A1 * c1[0] + A2 * c2[0]) / A, b = (A1 * c1[1] + A2 * c2[1]) / A;
      const double cb = o[k] + a * e1[k] + b * e2[k];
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
    const double mean = sw / N, se = std::sqrt(std::max(sww / N - mean * mean, 0.0) / N);
    EXPECT_NEAR(mean, volume, 5 * se + 1e-6 * volume) << "shape " << shape << ", seed " << seed;
    for (int k = 0; k < 3; ++k) {
      // The ratio estimator sum(w x) / sum(w); its standard error from the residuals w (x - centroid).
      const double c = centroid[k];
      const double r2 = std::max((swwxx[k] - 2 * c * swwx[k] + c * c * sww) / N, 0.0);
      const double seRatio = std::sqrt(r2 / N) / mean;
      EXPECT_NEAR(swx[k] / sw, c, 5 * seRatio + 1e-6) << "shape " << shape << ", axis " << k << ", seed " << seed;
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
