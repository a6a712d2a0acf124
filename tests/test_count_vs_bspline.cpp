// The count integral (eq. 8 without the projection factor) against an independent brute force:
// for a linear field on a tet the volume fraction F(t) of {s <= t} is the cubic B-spline CDF
// F(t) = 1 - sum_i (s_i - t)_+^3 / prod_{j != i} (s_i - s_j)  (truncated powers, long double), and
// mean tau~ = tau~(s_max) - integral tau~'(t) F(t) dt, integrated with fine composite Simpson.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "node/model/CountIntegral.h"
#include "tests/StatTest.h"

namespace pbvr {
namespace {

long double VolumeFractionBelow(const std::array<long double, 4>& s, long double t) {
  long double above = 0;
  for (int i = 0; i < 4; ++i) {
    if (s[i] <= t) continue;
    long double p = 1;
    for (int j = 0; j < 4; ++j)
      if (j != i) p *= s[i] - s[j];
    above += std::pow(s[i] - t, 3.0L) / p;
  }
  return 1.0L - above;
}

// d tau~/ds from the breakpoint table itself (tau~ is linear between breakpoints, constant outside).
long double TableSlope(const TransferFunction& tf, long double t) {
  const auto& xs = tf.Tables().tauS;
  const auto& ys = tf.Tables().tauV;
  for (size_t i = 0; i + 1 < xs.size(); ++i)
    if (t > xs[i] && t < xs[i + 1]) return ((long double)ys[i + 1] - ys[i]) / ((long double)xs[i + 1] - xs[i]);
  return 0;
}

// tau~(t) from the table in long double (the float lookup rounds t to float first).
long double TableTau(const TransferFunction& tf, long double t) {
  const auto& xs = tf.Tables().tauS;
  const auto& ys = tf.Tables().tauV;
  if (t <= xs.front()) return ys.front();
  if (t >= xs.back()) return ys.back();
  for (size_t i = 0; i + 1 < xs.size(); ++i)
    if (t >= xs[i] && t <= xs[i + 1] && xs[i + 1] > xs[i])
      return ys[i] + (t - xs[i]) * ((long double)ys[i + 1] - ys[i]) / ((long double)xs[i + 1] - xs[i]);
  return ys.back();
}

double BruteForceMeanTau(const TransferFunction& tf, std::array<long double, 4> s) {
  std::sort(s.begin(), s.end());
  // tau~ is linear between its breakpoints: split there and at the s_i, Simpson on each piece.
  std::vector<long double> cuts = {s[0], s[1], s[2], s[3]};
  for (float x : tf.Tables().tauS)
    if (x > s[0] && x < s[3]) cuts.push_back(x);
  std::sort(cuts.begin(), cuts.end());
  long double integral = 0;
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    const long double a = cuts[k], b = cuts[k + 1];
    if (!(b > a)) continue;
    const long double slope = TableSlope(tf, 0.5L * (a + b));
    const int n = 64;
    long double sum = 0;
    for (int i = 0; i <= 2 * n; ++i) {
      const long double t = a + (b - a) * i / (2 * n);
      sum += (i == 0 || i == 2 * n ? 1 : (i % 2 ? 4 : 2)) * VolumeFractionBelow(s, t);
    }
    integral += slope * sum * (b - a) / (6 * n);
  }
  return double(TableTau(tf, s[3]) - integral);
}

TransferFunction RandomTransferFunction(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  const int knots = 2 + int(u(rng) * 6);
  for (int k = 0; k < knots; ++k) {
    const double a = u(rng) < 0.15 ? (u(rng) < 0.5 ? 0.0 : 1.0) : u(rng);  // alpha 0 and 1 too
    spec.points.insert(spec.points.end(), {double(k) / (knots - 1), a, 0.5, 0.0});
  }
  spec.unitDistance = 0.1 + u(rng);
  return TransferFunction(spec, 0.0, 1.0);
}

TEST(CountIntegral, TetMeanMatchesBSplineBruteForce) {
  std::mt19937 rng(pbvr::test::TestSeed(12345));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(-0.2, 1.2);
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    TransferFunction tf = RandomTransferFunction(rng);
    std::array<long double, 4> s;
    for (auto& v : s) v = u(rng);
    // The truncated-power formula needs well separated values; near-coincident ones are tested below.
    std::array<long double, 4> sorted = s;
    std::sort(sorted.begin(), sorted.end());
    bool separated = true;
    for (int i = 0; i < 3; ++i) separated &= sorted[i + 1] - sorted[i] > 0.02;
    if (!separated) continue;
    const double exact = MeanTauOverTetrahedron(tf, double(s[0]), double(s[1]), double(s[2]), double(s[3]));
    const double brute = BruteForceMeanTau(tf, s);
    ASSERT_TRUE(std::isfinite(exact));
    const double rel = std::fabs(exact - brute) / std::max(1e-12, std::fabs(brute));
    worst = std::max(worst, brute > 1e-9 ? rel : 0.0);
    EXPECT_LT(rel, 1e-6) << "trial " << trial << " exact " << exact << " brute " << brute;
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
}

TEST(CountIntegral, EdgeCasesAreFiniteAndNonNegative) {
  std::mt19937 rng(pbvr::test::TestSeed(7));  // $PBVR_TEST_SEED
  for (int trial = 0; trial < 50; ++trial) {
    TransferFunction tf = RandomTransferFunction(rng);
    for (auto s : {std::array<double, 4>{0.5, 0.5, 0.5, 0.5}, std::array<double, 4>{0.3, 0.3, 0.3 + 1e-7, 0.3},
                   std::array<double, 4>{0.1, 0.1, 0.9, 0.9}, std::array<double, 4>{-5, -5, 7, 0.5}}) {
      const double m = MeanTauOverTetrahedron(tf, s[0], s[1], s[2], s[3]);
      ASSERT_TRUE(std::isfinite(m));
      ASSERT_GE(m, 0.0);
      const double lo = *std::min_element(s.begin(), s.end()), hi = *std::max_element(s.begin(), s.end());
      ASSERT_LE(m, tf.MaxTau(lo, hi) * (1 + 1e-6) + 1e-12);  // float table vs double evaluation
    }
    // Constant cells: the mean is tau~ of the constant.
    EXPECT_NEAR(MeanTauOverTetrahedron(tf, 0.37, 0.37, 0.37, 0.37), double(TableTau(tf, 0.37L)),
                1e-12 + 1e-6 * tf.Tau(0.37));
    // Degenerate (zero-volume) tet: integral 0.
    const float flat[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    const float sv[4] = {0.1f, 0.5f, 0.9f, 0.3f};
    const double zero = IntegrateTauOverCell(tf, 0, flat, sv, 0.0);
    EXPECT_TRUE(std::isfinite(zero));
    EXPECT_EQ(zero, 0.0);
  }
}

}  // namespace
}  // namespace pbvr
