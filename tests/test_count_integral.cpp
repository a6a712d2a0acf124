// The count integral of tau~ over cells against independent brute force: for tets the volume
// below each level set by clipping the tet (exact polyhedra) summed as a Stieltjes integral; for
// hexes and wedges a fine midpoint rule in reference space with |det J|. Plus degenerate, inverted
// and constant cells, and the |det J| bound of CellShape.h.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "node/model/CountIntegral.h"
#include "node/device/DeviceMath.h"
#include "node/model/TransferFunction.h"
#include "tests/StatTest.h"

namespace pbvr {
namespace {

using Vec = std::array<double, 3>;

Vec Sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec Lerp(const Vec& a, const Vec& b, double t) {
  return {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
}

double TetVolume(const Vec& a, const Vec& b, const Vec& c, const Vec& d) {
  Vec u = Sub(b, a), v = Sub(c, a), w = Sub(d, a);
  return std::fabs(u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
                   u[2] * (v[0] * w[1] - v[1] * w[0])) / 6.0;
}

struct Tet {
  Vec p[4];
  double s[4];
};

// Volume of {x in the tet : s(x) <= level} for the linear field s, by clipping: one vertex below
// leaves a small tet, three below the tet minus one, two below a prism of three tets.
double VolumeBelow(const Tet& t, double level) {
  int below[4], above[4], nb = 0, na = 0;
  for (int i = 0; i < 4; ++i) (t.s[i] <= level ? below[nb++] : above[na++]) = i;
  auto cut = [&](int i, int j) { return Lerp(t.p[i], t.p[j], (level - t.s[i]) / (t.s[j] - t.s[i])); };
  double total = TetVolume(t.p[0], t.p[1], t.p[2], t.p[3]);
  if (nb == 0) return 0.0;
  if (nb == 4) return total;
  if (nb == 1) {
    int a = below[0];
    return TetVolume(t.p[a], cut(a, above[0]), cut(a, above[1]), cut(a, above[2]));
  }
  if (nb == 3) {
    int d = above[0];
    return total - TetVolume(t.p[d], cut(below[0], d), cut(below[1], d), cut(below[2], d));
  }
  int a = below[0], b = below[1], c = above[0], d = above[1];
  Vec A0 = t.p[a], A1 = cut(a, c), A2 = cut(a, d), B0 = t.p[b], B1 = cut(b, c), B2 = cut(b, d);
  return TetVolume(A0, A1, A2, B2) + TetVolume(A0, A1, B1, B2) + TetVolume(A0, B0, B1, B2);
}

// integral over the tet of tau~(s) dV = Stieltjes sum of tau~ dV(t) on a fine grid of levels that
// includes the vertex values and every breakpoint (tau~ is linear between them; V is smooth).
double BruteTetIntegral(const TransferFunction& tf, const Tet& t) {
  double lo = *std::min_element(t.s, t.s + 4), hi = *std::max_element(t.s, t.s + 4);
  if (!(hi > lo)) return tf.Tau(lo) * TetVolume(t.p[0], t.p[1], t.p[2], t.p[3]);
  std::vector<double> levels(t.s, t.s + 4);
  for (int k = 0; k <= 20000; ++k) levels.push_back(lo + (hi - lo) * k / 20000.0);
  for (float x : tf.Tables().tauS)
    if (x > lo && x < hi) levels.push_back(x);
  std::sort(levels.begin(), levels.end());
  double sum = 0.0, vPrev = 0.0;
  for (size_t k = 1; k < levels.size(); ++k) {
    double v = VolumeBelow(t, levels[k]);
    sum += tf.Tau(0.5 * (levels[k - 1] + levels[k])) * (v - vPrev);
    vPrev = v;
  }
  return sum;
}

// Knots at random x (duplicates make steps when `steps`), alpha 0, 1 or random, random semantics.
TransferFunction RandomTf(std::mt19937& rng, bool steps) {
  std::uniform_real_distribution<double> U(0, 1);
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1};
  int n = 3 + rng() % 6;
  std::vector<double> xs{0.0, 1.0};
  for (int i = 2; i < n; ++i) xs.push_back(steps && i % 3 == 0 ? xs.back() : U(rng));
  std::sort(xs.begin(), xs.end());
  for (double x : xs) {
    int c = rng() % 4;
    spec.points.insert(spec.points.end(), {x, c == 0 ? 0.0 : c == 1 ? 1.0 : U(rng), 0.5, 0});
  }
  spec.semantics = rng() % 3 == 0 ? OpacitySemantics::kAttenuation : OpacitySemantics::kOpacity;
  spec.unitDistance = 0.5 + 1.5 * U(rng);
  return TransferFunction(spec, 0, 1);
}

Tet RandomTet(std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0, 1);
  Tet t;
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 3; ++k) t.p[i][k] = static_cast<float>(U(rng));
    t.s[i] = static_cast<float>(1.2 * U(rng) - 0.1);
  }
  return t;
}

void ToFloats(const Tet& t, float v[12], float sv[4]) {
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(t.p[i][k]);
    sv[i] = static_cast<float>(t.s[i]);
  }
}

TEST(CountIntegralBrute, ClippedVolumesAreConsistent) {
  std::mt19937 rng(pbvr::test::TestSeed(1));  // $PBVR_TEST_SEED
  for (int trial = 0; trial < 100; ++trial) {
    Tet t = RandomTet(rng), mirror = t;
    for (double& s : mirror.s) s = -s;
    double total = TetVolume(t.p[0], t.p[1], t.p[2], t.p[3]), prev = 0.0;
    for (int k = -5; k <= 105; ++k) {
      double level = -0.1 + 1.2 * k / 100.0, v = VolumeBelow(t, level);
      EXPECT_GE(v, prev - 1e-15);
      EXPECT_NEAR(v + VolumeBelow(mirror, -level), total, 1e-12 * (1 + total));  // {s <= l} + {s >= l}
      prev = v;
    }
    EXPECT_NEAR(prev, total, 1e-15);
  }
}

// The hex and wedge rule's designed accuracy (node/model/CountIntegral.cpp: seams whose effect is
// below kSeamFloor = 1e-4 of max tau~ are dropped; mild kinks stay in runs until their distance from
// a cubic is below kRunTolerance = 3e-4 of mean tau~ times the field range): at most
// (1e-4 max tau~ + 3e-4 mean tau~) * volume, allowed here as 4e-4 * max tau~ * volume.
double RuleAllowance(const TransferFunction& tf, double volume) { return 4e-4 * tf.MaxTau(0, 1) * volume; }

// The float rounding of a tet's volume: each of the 3x3 determinant's 6 products of edge vectors
// (themselves differences of floats) carries a few ulps, so |error| <= 16 eps |a||b||c| / 6.
// Each edge is a difference of floats, off by a float ulp of the coordinates' magnitude M, so the
// determinant is off by at most eps (6 |a||b||c| + 2 sqrt(3) M (|b||c| + |a||c| + |a||b|)), over 6.
double TetVolumeRounding(const float* v) {
  double len[3], m = 0;
  for (int e = 0; e < 3; ++e) {
    double s = 0;
    for (int k = 0; k < 3; ++k) s += std::pow(double(v[3 * (e + 1) + k]) - v[k], 2);
    len[e] = std::sqrt(s);
  }
  for (int i = 0; i < 12; ++i) m = std::max(m, double(std::fabs(v[i])));
  const double eps = 1.1920929e-7;
  return 2.0 * eps *
         (6.0 * len[0] * len[1] * len[2] + 2.0 * std::sqrt(3.0) * m * (len[1] * len[2] + len[0] * len[2] + len[0] * len[1])) / 6.0;
}

// The steepest slope of tau~ between its table's breakpoints, over pieces at least 1e-4 wide (a step
// or a ramp a few ulps wide moves only the few brute-force levels within an ulp of it).
double MaxTauSlope(const TransferFunction& tf) {
  const auto& t = tf.Tables();
  double slope = 0;
  for (size_t i = 1; i < t.tauS.size() && i < t.tauV.size(); ++i)
    if (double(t.tauS[i]) - t.tauS[i - 1] >= 1e-4) slope = std::max(slope, std::fabs(double(t.tauV[i]) - t.tauV[i - 1]) / (double(t.tauS[i]) - t.tauS[i - 1]));
  return slope;
}

TransferFunction ConstantAlpha(double alpha);  // below

TEST(CountIntegral, TetMeanMatchesClippedVolumes) {
  std::mt19937 rng(pbvr::test::TestSeed(2));  // $PBVR_TEST_SEED
  for (int trial = 0; trial < 80; ++trial) {
    TransferFunction tf = RandomTf(rng, trial % 2 == 1);
    Tet t = RandomTet(rng);
    if (trial % 10 == 0) t.s[1] = t.s[0];                  // coincident values
    if (trial % 10 == 5) t.s[2] = t.s[3] = t.s[1] + 1e-7f;  // nearly so
    double volume = TetVolume(t.p[0], t.p[1], t.p[2], t.p[3]);
    double brute = BruteTetIntegral(tf, t) / volume;
    double mean = MeanTauOverTetrahedron(tf, t.s[0], t.s[1], t.s[2], t.s[3]);
    // tau~ is tabulated and evaluated in float (TransferFunction::Tau rounds its argument to float):
    // each value carries a float ulp of tau~ plus the slope times a float ulp of s
    EXPECT_NEAR(mean, brute, 1e-6 * brute + 1.2e-7 * (tf.MaxTau(0, 1) + 1.2 * MaxTauSlope(tf))) << "trial " << trial;
    // Order of the vertex values does not matter.
    EXPECT_NEAR(MeanTauOverTetrahedron(tf, t.s[3], t.s[1], t.s[0], t.s[2]), mean, 1e-12 * (1 + mean));
    float v[12], sv[4];
    ToFloats(t, v, sv);
    EXPECT_NEAR(IntegrateTauOverCell(tf, PBVR_KIND_TETRA, v, sv, 0), volume * mean,
                1e-6 * volume * mean + TetVolumeRounding(v) * mean + 1e-15);
  }
}

// Reference-space midpoint rule of tau~(s) |det J| with the kernels' shape functions (wedges:
// centroids of the N^2 sub-triangles of each layer).
double BruteIsoparametric(const TransferFunction& tf, int kind, const float* v, const float* sv, int N) {
  double sum = 0.0;
  auto add = [&](float r, float s, float t, double w) {
    float x[3], value, detJ;
    device::EvalIsoparametric(kind, v, sv, r, s, t, x, &value, &detJ);
    sum += w * tf.Tau(value) * detJ;
  };
  for (int k = 0; k < N; ++k) {
    float t = (k + 0.5f) / N;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        if (kind == PBVR_KIND_HEXAHEDRON) {
          add((i + 0.5f) / N, (j + 0.5f) / N, t, 1.0 / (double(N) * N * N));
        } else if (i + j < N) {
          double w = 0.5 / (double(N) * N * N);
          add((i + 1.0f / 3) / N, (j + 1.0f / 3) / N, t, w);
          if (i + j < N - 1) add((i + 2.0f / 3) / N, (j + 2.0f / 3) / N, t, w);
        }
      }
  }
  return sum;
}

// A unit hex or wedge with every coordinate moved by up to +-amount/2: non-planar faces.
int RandomCell(std::mt19937& rng, int kind, double amount, float v[24], float sv[8]) {
  static const float kHex[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  static const float kWedge[6][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  std::uniform_real_distribution<double> U(0, 1);
  int n = kind == PBVR_KIND_WEDGE ? 6 : 8;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) v[3 * i + k] = (n == 6 ? kWedge[i][k] : kHex[i][k]) + amount * (U(rng) - 0.5);
    sv[i] = U(rng);
  }
  return n;
}

TEST(CountIntegral, HexesAndWedgesMatchMidpointRule) {
  std::mt19937 rng(pbvr::test::TestSeed(3));  // $PBVR_TEST_SEED
  for (int trial = 0; trial < 8; ++trial) {
    int kind = trial % 2 ? PBVR_KIND_WEDGE : PBVR_KIND_HEXAHEDRON;
    TransferFunction tf = RandomTf(rng, false);
    float v[24], sv[8];
    RandomCell(rng, kind, 0.4, v, sv);
    double brute = BruteIsoparametric(tf, kind, v, sv, 200);
    // the midpoint rule's own error, O(h^2) where tau~ has kinks: Richardson |B(N) - B(N/2)| is
    // about 3x its estimate |B(N) - B(N/2)| / 3
    double reference = std::fabs(brute - BruteIsoparametric(tf, kind, v, sv, 100));
    TransferFunction unit = ConstantAlpha(0.5);
    double volume = BruteIsoparametric(unit, kind, v, sv, 40) / unit.Tau(0.5);
    EXPECT_NEAR(IntegrateTauOverCell(tf, kind, v, sv, 0), brute, 1e-5 * brute + reference + RuleAllowance(tf, volume))
        << "trial " << trial;
  }
}

// A parallelepiped (and the prism on half of it) with a linear field: exactly 6 (3) tets.
TEST(CountIntegral, AffineCellsWithLinearFieldsMatchTets) {
  static const int kHexTets[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
  static const int kWedgeTets[3][4] = {{0, 1, 2, 5}, {0, 1, 5, 4}, {0, 4, 5, 3}};
  static const float kHex[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  static const float kWedge[6][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  std::mt19937 rng(pbvr::test::TestSeed(4));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> U(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    TransferFunction tf = RandomTf(rng, true);
    double M[3][3], g[3] = {U(rng) - 0.5, U(rng) - 0.5, U(rng) - 0.5};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) M[i][j] = (i == j) + 0.5 * (U(rng) - 0.5);
    bool wedge = trial % 2;
    int n = wedge ? 6 : 8;
    float v[24], sv[8];
    for (int i = 0; i < n; ++i) {
      const float* c = wedge ? kWedge[i] : kHex[i];
      double s = 0.5;
      for (int k = 0; k < 3; ++k) {
        v[3 * i + k] = static_cast<float>(M[k][0] * c[0] + M[k][1] * c[1] + M[k][2] * c[2]);
        s += g[k] * (c[k] - 0.5);  // linear in reference coordinates = linear in x
      }
      sv[i] = static_cast<float>(s);
    }
    double tets = 0.0;
    for (int k = 0; k < (wedge ? 3 : 6); ++k) {
      const int* T = wedge ? kWedgeTets[k] : kHexTets[k];
      float tv[12], ts[4];
      for (int q = 0; q < 4; ++q) {
        for (int a = 0; a < 3; ++a) tv[3 * q + a] = v[3 * T[q] + a];
        ts[q] = sv[T[q]];
      }
      tets += IntegrateTauOverCell(tf, PBVR_KIND_TETRA, tv, ts, 0);
    }
    const double detM = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                        M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    EXPECT_NEAR(IntegrateTauOverCell(tf, wedge ? PBVR_KIND_WEDGE : PBVR_KIND_HEXAHEDRON, v, sv, 0), tets,
                1e-5 * tets + 1e-12 + RuleAllowance(tf, std::fabs(detM) * (wedge ? 0.5 : 1.0))) << "trial " << trial;
  }
}

// ---- edge cases ------------------------------------------------------------------------------

TransferFunction ConstantAlpha(double alpha) {
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1};
  spec.points = {0, alpha, 0.5, 0, 1, alpha, 0.5, 0};
  return TransferFunction(spec, 0, 1);
}

struct Cell {
  int kind;
  float v[24], sv[8];
};

std::vector<Cell> SampleCells() {
  std::mt19937 rng(pbvr::test::TestSeed(5));  // $PBVR_TEST_SEED
  std::vector<Cell> cells;
  for (int kind : {PBVR_KIND_TETRA, PBVR_KIND_HEXAHEDRON, PBVR_KIND_WEDGE}) {
    Cell c{kind, {}, {}};
    if (kind == PBVR_KIND_TETRA) {
      Tet t = RandomTet(rng);
      ToFloats(t, c.v, c.sv);
    } else {
      RandomCell(rng, kind, 0.4, c.v, c.sv);
    }
    cells.push_back(c);
  }
  return cells;
}

double ReferenceVolume(const Cell& c) {  // |V| = integral of |det J|
  if (c.kind == PBVR_KIND_TETRA) return device::TetraAbsDetJ(c.v) / 6.0;
  TransferFunction one = ConstantAlpha(1.0);
  return IntegrateTauOverCell(one, c.kind, c.v, c.sv, 0) / one.Tau(0.5);
}

TEST(CountIntegral, AlphaZeroGivesZeroAndAlphaOneIsFinite) {
  TransferFunction zero = ConstantAlpha(0.0), one = ConstantAlpha(1.0);
  EXPECT_NEAR(one.Tau(0.3), -std::log(1e-6), 1e-4);
  for (const Cell& c : SampleCells()) {
    EXPECT_EQ(IntegrateTauOverCell(zero, c.kind, c.v, c.sv, 0), 0.0);
    double full = IntegrateTauOverCell(one, c.kind, c.v, c.sv, 0);
    EXPECT_TRUE(std::isfinite(full));
    EXPECT_GT(full, 0.0);
    double brute = c.kind == PBVR_KIND_TETRA ? device::TetraAbsDetJ(c.v) / 6.0 * one.Tau(0.3)
                                             : BruteIsoparametric(one, c.kind, c.v, c.sv, 60);
    EXPECT_NEAR(full, brute, 1e-5 * brute);  // |det J| is polynomial: the midpoint rule converges fast
  }
}

TEST(CountIntegral, ConstantAndNearlyConstantCells) {
  std::mt19937 rng(pbvr::test::TestSeed(6));  // $PBVR_TEST_SEED
  TransferFunction tf = RandomTf(rng, true);
  for (Cell c : SampleCells()) {
    double volume = ReferenceVolume(c);
    const std::vector<float>& xs = tf.Tables().tauS;
    for (double value : {-0.5, 0.0, 0.37, static_cast<double>(xs[xs.size() / 2]), 1.0, 2.0}) {
      for (float& s : c.sv) s = static_cast<float>(value);
      EXPECT_NEAR(IntegrateTauOverCell(tf, c.kind, c.v, c.sv, 0), tf.Tau(value) * volume, 1e-6 * volume * (1 + tf.Tau(value)));
      EXPECT_NEAR(IntegrateTauOverCell(tf, c.kind, c.v, nullptr, value), tf.Tau(value) * volume,
                  1e-6 * volume * (1 + tf.Tau(value)));  // cell data
      for (int i = 0; i < 8; ++i) c.sv[i] = static_cast<float>(value + 1e-7 * (i % 3));
      double nearly = IntegrateTauOverCell(tf, c.kind, c.v, c.sv, 0);
      EXPECT_TRUE(std::isfinite(nearly));
      // The values span [value, value + 2e-7]: where a breakpoint of tau~ (a step, or a steep ramp
      // one float ulp wide) lies in that span, the mean of tau~ lies anywhere between its least and
      // largest value there (at the span's ends and the breakpoints inside), not at tau~(value).
      const float s0 = c.sv[0], s2 = c.sv[2];
      double tauLo = std::min(tf.Tau(s0), tf.Tau(s2)), tauHi = std::max(tf.Tau(s0), tf.Tau(s2));
      for (float x : xs)
        if (x >= s0 && x <= s2)
          for (float y : {x, std::nextafter(x, -INFINITY), std::nextafter(x, INFINITY)})
            tauLo = std::min(tauLo, double(tf.Tau(y))), tauHi = std::max(tauHi, double(tf.Tau(y)));
      const double slack = 1e-4 * volume * (1 + tf.MaxTau(0, 1));
      EXPECT_GE(nearly, tauLo * volume - slack) << "value " << value << " kind " << c.kind;
      EXPECT_LE(nearly, tauHi * volume + slack) << "value " << value << " kind " << c.kind;
    }
  }
  // tau~ is tabulated in float: the mean of equal values is tau~ to a float ulp (2^-23 relative)
  EXPECT_NEAR(MeanTauOverTetrahedron(tf, 0.4, 0.4, 0.4, 0.4), tf.Tau(0.4), 2.4e-7 * (1 + tf.Tau(0.4)));
  EXPECT_NEAR(MeanTauOverTetrahedron(tf, 0.4, 0.4, 0.4, 0.4 + 1e-12), tf.Tau(0.4), 1e-5 * (1 + tf.Tau(0.4)));
}

TEST(CountIntegral, DegenerateCellsGiveZero) {
  std::mt19937 rng(pbvr::test::TestSeed(7));  // $PBVR_TEST_SEED
  TransferFunction tf = RandomTf(rng, false);
  for (Cell c : SampleCells()) {
    int n = device::CellNodeCount(c.kind);
    Cell flat = c, point = c, pinched = c;
    for (int i = 0; i < n; ++i) {
      flat.v[3 * i + 2] = 0.25f;  // all nodes in a plane
      for (int k = 0; k < 3; ++k) point.v[3 * i + k] = 0.5f;
    }
    for (int k = 0; k < 3; ++k) pinched.v[3 + k] = pinched.v[k];  // coincident vertices 0 and 1
    for (const Cell& d : {flat, point}) {
      double r = IntegrateTauOverCell(tf, d.kind, d.v, d.sv, 0);
      EXPECT_TRUE(std::isfinite(r));
      EXPECT_NEAR(r, 0.0, 1e-7);
    }
    double r = IntegrateTauOverCell(tf, pinched.kind, pinched.v, pinched.sv, 0);
    EXPECT_TRUE(std::isfinite(r) && r >= 0.0);
    if (c.kind == PBVR_KIND_TETRA) {
      EXPECT_EQ(r, 0.0);
    }
  }
}

TEST(CountIntegral, InvertedCellsUseAbsDetJ) {
  std::mt19937 rng(pbvr::test::TestSeed(8));  // $PBVR_TEST_SEED
  TransferFunction tf = RandomTf(rng, false);
  for (const Cell& c : SampleCells()) {
    Cell mirror = c;
    for (int i = 0; i < 8; ++i) mirror.v[3 * i] = -mirror.v[3 * i];  // det J < 0 everywhere
    double a = IntegrateTauOverCell(tf, c.kind, c.v, c.sv, 0), b = IntegrateTauOverCell(tf, mirror.kind, mirror.v, mirror.sv, 0);
    double nodeTau = 0;  // a random transfer function may be transparent over the cell's values
    for (int i = 0; i < device::CellNodeCount(c.kind); ++i) nodeTau = std::max(nodeTau, double(tf.Tau(c.sv[i])));
    if (nodeTau > 0) EXPECT_GT(a, 0.0);
    EXPECT_NEAR(a, b, 1e-6 * a);
  }
}

TEST(CountIntegral, TangledHexIsFiniteAndMatchesMidpointRule) {
  std::mt19937 rng(pbvr::test::TestSeed(9));  // $PBVR_TEST_SEED
  TransferFunction tf = RandomTf(rng, false);
  float v[24], sv[8];
  RandomCell(rng, PBVR_KIND_HEXAHEDRON, 0.2, v, sv);
  v[3 * 6 + 0] = v[3 * 6 + 1] = v[3 * 6 + 2] = 0.2f;  // node 6 pushed through the cell: det J changes sign
  double r = IntegrateTauOverCell(tf, PBVR_KIND_HEXAHEDRON, v, sv, 0);
  ASSERT_TRUE(std::isfinite(r));
  double brute = BruteIsoparametric(tf, PBVR_KIND_HEXAHEDRON, v, sv, 120);
  double reference = std::fabs(brute - BruteIsoparametric(tf, PBVR_KIND_HEXAHEDRON, v, sv, 60));  // Richardson, as above
  TransferFunction unit = ConstantAlpha(0.5);
  double volume = BruteIsoparametric(unit, PBVR_KIND_HEXAHEDRON, v, sv, 60) / unit.Tau(0.5);
  EXPECT_NEAR(r, brute, 1e-3 * brute + reference + RuleAllowance(tf, volume));
}

TEST(CountIntegral, NonFiniteValuesGiveFiniteResults) {
  std::mt19937 rng(pbvr::test::TestSeed(10));  // $PBVR_TEST_SEED
  TransferFunction tf = RandomTf(rng, true);
  for (Cell c : SampleCells()) {
    for (float bad : {NAN, INFINITY, -INFINITY, 1e30f}) {
      c.sv[1] = bad;
      double r = IntegrateTauOverCell(tf, c.kind, c.v, c.sv, 0);
      EXPECT_TRUE(std::isfinite(r) && r >= 0.0) << bad;
    }
    double r = IntegrateTauOverCell(tf, c.kind, c.v, nullptr, NAN);
    EXPECT_TRUE(std::isfinite(r) && r >= 0.0);
  }
  EXPECT_TRUE(std::isfinite(MeanTauOverTetrahedron(tf, NAN, 0.1, INFINITY, -1e300)));
  EXPECT_THROW(IntegrateTauOverCell(tf, 7, SampleCells()[0].v, SampleCells()[0].sv, 0), std::invalid_argument);
}

// ---- the |det J| bound of CellShape.h --------------------------------------------------------

TEST(CellShape, AbsDetJBoundBoundsTwistedCells) {
  std::mt19937 rng(pbvr::test::TestSeed(11));  // $PBVR_TEST_SEED
  for (int trial = 0; trial < 200; ++trial) {
    int kind = trial % 2 ? PBVR_KIND_WEDGE : PBVR_KIND_HEXAHEDRON;
    float v[24], sv[8];
    RandomCell(rng, kind, trial < 100 ? 0.6 : 1.5, v, sv);  // the second half tangled
    double bound = device::CellAbsDetJBound(kind, v), seen = 0.0;
    const int N = 24;
    for (int i = 0; i <= N; ++i)
      for (int j = 0; j <= N; ++j)
        for (int k = 0; k <= N; ++k) {
          float r = float(i) / N, s = float(j) / N, t = float(k) / N, x[3], value, detJ;
          if (kind == PBVR_KIND_WEDGE && r + s > 1.0f) continue;
          device::EvalIsoparametric(kind, v, sv, r, s, t, x, &value, &detJ);
          seen = std::max(seen, double(detJ));
        }
    EXPECT_LE(seen, bound * (1 + 1e-5) + 1e-6) << "trial " << trial << " kind " << kind;
  }
}

}  // namespace
}  // namespace pbvr
