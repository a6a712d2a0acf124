// A hexahedron's and a tetrahedron's majorant line (node/model/LinearMajorant.h and
// GenerateProject.cl's LinearMajorantLanes, TetraLineLanes): the line bounds tau~ |J| over the cell's
// range, its mass is the chord's where tau~ is linear, and the candidates it draws give particles that
// are Poisson with the analytic mean (a box of hexes or of tets: N = passes k^2 tau(centre);
// distorted hexes: an independent Gauss rule of tau(s(xi)) |det J(xi)| written here) and that lie
// where tau~ puts them (column by column across the image against the emission-absorption integral,
// with the power to reject the mirrored density).
//
// False alarms: the z tests of each TEST share a family-wise rate of 1e-3 (Bonferroni, StatTest.h);
// the line's bound and mass are exact checks (no tolerance but float rounding of the stored line).
#include <gtest/gtest.h>

#include <vtkCell.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "node/device/DeviceMath.h"
#include "node/model/LinearMajorant.h"
#include "node/model/TransferFunction.h"
#include "tests/GaussLegendre.h"
#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

using nlohmann::json;

constexpr double kFamilyAlpha = 1e-3;

TransferFunction RandomTf(std::mt19937& rng, bool attenuation) {
  std::uniform_real_distribution<double> u(0, 1);
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  const int n = 2 + int(rng() % 5);
  for (int i = 0; i < n; ++i) {
    const double x = n == 1 ? 0 : double(i) / (n - 1) + (i > 0 && i + 1 < n ? 0.1 * (u(rng) - 0.5) : 0);
    spec.points.insert(spec.points.end(), {x, 0.95 * u(rng), 0.5, 0.0});
  }
  spec.unitDistance = 0.05 + u(rng);
  spec.semantics = attenuation ? OpacitySemantics::kAttenuation : OpacitySemantics::kOpacity;
  return TransferFunction(spec, 0, 1);
}

TEST(LinearMajorant, LineBoundsTauTimesTheJacobianBoundOverTheRange) {
  std::mt19937 rng(TestSeed(11));
  std::uniform_real_distribution<double> u(0, 1);
  int used[2] = {0, 0};  // hexahedra, tetrahedra
  for (int trial = 0; trial < 800; ++trial) {
    const TransferFunction tf = RandomTf(rng, trial % 2 == 1);
    const bool tet = trial >= 400;  // the first 400 cells hexahedra, the rest tetrahedra
    const int nodes = tet ? 4 : 8;
    const double volume = tet ? 1.0 / 6.0 : 1.0;
    float s[8];
    const double centre = -0.1 + 1.2 * u(rng), width = trial % 3 == 0 ? 1e-3 : 0.6 * u(rng);
    for (float& v : s) v = float(centre + width * (u(rng) - 0.5));
    const float lo = *std::min_element(s, s + nodes), hi = *std::max_element(s, s + nodes);
    const double jBound = std::ldexp(0.5 + u(rng), int(rng() % 41) - 20);  // scale-free: 2^-20 .. 2^20
    const double tauMax = tf.MaxTau(lo, hi);
    const LinearMajorant m = CellLinearMajorant(tf, tet ? PBVR_KIND_TETRA : PBVR_KIND_HEXAHEDRON, false, s, lo, hi,
                                                jBound, tauMax);
    if (m.slope == 0) continue;
    ++used[tet];
    const auto line = [&](double x) { return double(m.t0) + double(m.slope) * (x - double(lo)); };
    // Every breakpoint inside and a fine grid: the line is above tau~ |J|max (tau~ is piecewise linear).
    std::vector<double> xs;
    for (int i = 0; i <= 2000; ++i) xs.push_back(lo + (double(hi) - lo) * i / 2000.0);
    for (float b : tf.Tables().tauS)
      if (b > lo && b < hi) xs.push_back(b);
    for (double x : xs) ASSERT_GE(line(x), tf.Tau(x) * jBound) << "trial " << trial << " at s = " << x;
    double mean = 0;
    for (int i = 0; i < nodes; ++i) mean += std::max(0.0, line(s[i]));
    mean *= volume / nodes;  // the line's integral over the reference element: s is (tri)linear in it
    EXPECT_NEAR(m.mass, mean, 1e-12 * mean) << "trial " << trial;
    EXPECT_LT(m.mass, (1 - (tet ? kMinTetLineGain : kMinLineGain)) * tauMax * jBound * volume)
        << "trial " << trial << ": a line that saves too little";
  }
  std::printf("lines taken: %d of 400 hexahedra, %d of 400 tetrahedra\n", used[0], used[1]);
  EXPECT_GT(used[0], 100) << "the random hexahedra should mostly take a line";
  EXPECT_GT(used[1], 10) << "some random tetrahedra (about 35 of 400) should take a line";
}

TEST(LinearMajorant, OnALinearTauTheMassIsTheChordsMean) {
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  spec.points = {0, 0.0, 0.5, 0.0, 1, 0.9, 0.5, 0.0};
  spec.unitDistance = 0.5;
  spec.semantics = OpacitySemantics::kAttenuation;  // tau = alpha / d = 1.8 s
  const TransferFunction tf(spec, 0, 1);
  const float s[8] = {0.1f, 0.3f, 0.35f, 0.2f, 0.4f, 0.6f, 0.7f, 0.5f};
  const double jBound = 0.125;
  const LinearMajorant m = HexLinearMajorant(tf, s, 0.1f, 0.7f, jBound, tf.MaxTau(0.1, 0.7));
  ASSERT_NE(m.slope, 0.0f);
  double mean = 0;
  for (float v : s) mean += 1.8 * v * jBound / 8;
  EXPECT_NEAR(m.mass, mean, 2e-5 * mean);  // the margin of float rounding only
  EXPECT_LT(m.mass, 0.7 * tf.MaxTau(0.1, 0.7) * jBound);  // against the constant bound's 1.8 * 0.7
  // A tetrahedron of the first four values: the mean of the line at its vertices over the
  // reference tet's volume 1/6.
  const LinearMajorant t = CellLinearMajorant(tf, PBVR_KIND_TETRA, false, s, 0.1f, 0.35f, jBound, tf.MaxTau(0.1, 0.35));
  ASSERT_NE(t.slope, 0.0f);
  const double tetMean = 1.8 * (0.1 + 0.3 + 0.35 + 0.2) / 4 * jBound / 6;
  EXPECT_NEAR(t.mass, tetMean, 2e-5 * tetMean);
  EXPECT_EQ(CellLinearMajorant(tf, PBVR_KIND_TETRA, true, s, 0.1f, 0.35f, jBound, tf.MaxTau(0.1, 0.35)).slope, 0.0f)
      << "cell data has no node values to follow";
}

json Timings(const std::string& dir, const json& scene) {
  const RunResult r = RenderScene(dir, scene, "out.exr", {"--timings", dir + "/t.json"});
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return r.exitCode == 0 ? json::parse(ReadBytes(dir + "/t.json")) : json();
}

CameraModel TopCamera(double scale) {  // parallel, looking down -z at the unit square
  CameraModel c;
  c.position = {0.5, 0.5, 6};
  c.focalPoint = {0.5, 0.5, 0.5};
  c.viewUp = {0, 1, 0};
  c.parallel = true;
  c.parallelScale = scale;
  return c;
}

// Trilinear shape functions of the unit cube in VTK's node order.
std::array<double, 8> Shape(double r, double s, double t) {
  const double a = 1 - r, b = 1 - s, c = 1 - t;
  return {a * b * c, r * b * c, r * s * c, a * s * c, a * b * t, r * b * t, r * s * t, a * s * t};
}

// integral over the hexes of tau(s) dV: s and x trilinear in xi from the nodes, a 16^3 Gauss rule
// per cell (tests/GaussLegendre.h), |det J| from finite differences of x(xi).
double HexIntegral(vtkUnstructuredGrid* grid, const TfModel& tf) {
  constexpr int kN = 16;
  const GaussRule rule = GaussLegendre01(kN);
  const std::vector<double>&x = rule.x, &wt = rule.w;
  vtkDataArray* f = grid->GetPointData()->GetArray("f");
  double sum = 0;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    vtkIdList* ids = grid->GetCell(c)->GetPointIds();
    std::array<std::array<double, 3>, 8> p{};
    std::array<double, 8> sv{};
    for (int k = 0; k < 8; ++k) {
      grid->GetPoint(ids->GetId(k), p[size_t(k)].data());
      sv[size_t(k)] = f->GetTuple1(ids->GetId(k));
    }
    auto map = [&](double r, double s, double t) {
      const auto n = Shape(r, s, t);
      std::array<double, 3> y{0, 0, 0};
      for (int k = 0; k < 8; ++k)
        for (int d = 0; d < 3; ++d) y[size_t(d)] += n[size_t(k)] * p[size_t(k)][size_t(d)];
      return y;
    };
    for (int i = 0; i < kN; ++i)
      for (int j = 0; j < kN; ++j)
        for (int k = 0; k < kN; ++k) {
          const double r = x[size_t(i)], s = x[size_t(j)], t = x[size_t(k)], h = 1e-6;
          std::array<std::array<double, 3>, 3> J{};
          for (int d = 0; d < 3; ++d) {
            std::array<double, 3> a{r, s, t}, b{r, s, t};
            a[size_t(d)] -= h;
            b[size_t(d)] += h;
            const auto ya = map(a[0], a[1], a[2]), yb = map(b[0], b[1], b[2]);
            for (int e = 0; e < 3; ++e) J[size_t(d)][size_t(e)] = (yb[size_t(e)] - ya[size_t(e)]) / (2 * h);
          }
          const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) -
                             J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                             J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
          const auto n = Shape(r, s, t);
          double value = 0;
          for (int q = 0; q < 8; ++q) value += n[size_t(q)] * sv[size_t(q)];
          sum += wt[size_t(i)] * wt[size_t(j)] * wt[size_t(k)] * tf.Tau(value) * std::fabs(det);
        }
  }
  return sum;
}

TEST(LinearMajorant, HexCountsAreTheAnalyticIntegralWithFewCandidates) {
  struct Case {
    std::string name;
    bool distort, attenuation;
    CubeSplit split;
  };
  const std::vector<Case> cases = {{"box hexes, tau linear", false, true, CubeSplit::kHex},
                                   {"distorted hexes, opacity", true, false, CubeSplit::kHex},
                                   {"box tets, tau linear", false, true, CubeSplit::kSixTets},
                                   {"box tets, opacity", false, false, CubeSplit::kSixTets}};
  const double z = BonferroniZ(kFamilyAlpha, int(cases.size()));
  const int W = 64, H = 64, passes = 16;
  for (size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const std::string dir = MakeTempDir("line-count");
    // Tets: one cube in six, each tet spanning the field's whole range [0, 1] along the cube's
    // diagonal, so that each saves more than kMinTetLineGain and takes its line.
    const int cubes = c.split == CubeSplit::kHex ? 2 : 1;
    auto grid = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, cubes, cubes, cubes, c.split);
    // The field is linear, so the tets' linear interpolation and the hexes' trilinear one are the
    // same field over the same box: the hexes' Gauss rule is the tets' integral too.
    auto hexes = c.split == CubeSplit::kHex ? grid : MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, 2, 2, 2, CubeSplit::kHex);
    if (c.split != CubeSplit::kHex) AddLinearPointField(hexes, "f", 0.0, {0.45, 0.35, 0.2});
    if (c.distort) {  // a smooth map of the nodes: the hexes' faces are no longer planes
      vtkPoints* pts = grid->GetPoints();
      for (vtkIdType p = 0; p < pts->GetNumberOfPoints(); ++p) {
        double q[3];
        pts->GetPoint(p, q);
        pts->SetPoint(p, q[0] * (0.8 + 0.3 * q[1]) + 0.1 * q[2] * q[2], q[1] + 0.15 * q[0] * q[2], q[2] * (0.9 + 0.2 * q[0]));
      }
    }
    AddLinearPointField(grid, "f", 0.0, {0.45, 0.35, 0.2});  // f in [0, 1]: each hex's range about 0.5
    WriteMesh(grid, dir + "/m.vtu");
    TfModel tf;
    tf.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
    tf.points = c.attenuation ? std::vector<double>{0, 0.0, 0.5, 0.0, 1, 0.9, 0.5, 0.0}
                              : std::vector<double>{0, 0.0, 0.5, 0.0, 0.4, 0.3, 0.5, 0.0, 1, 0.95, 0.5, 0.0};
    tf.range = {0, 1};
    tf.unitDistance = 0.5;
    tf.attenuation = c.attenuation;
    json scene = FieldScene("m.vtu", W, H, {0, 0, 0}, TopCamera(1.0), tf, passes, int(TestSeed(40 + uint32_t(i))));
    scene["render"]["pass_sampling"] = "independent";
    const json t = Timings(dir, scene);
    ASSERT_FALSE(t.is_null());
    const double k = (H / 2.0) / 1.0;
    const double analytic = passes * k * k * HexIntegral(hexes, tf);
    const double drawn = t["particles"].get<double>(), candidates = t["candidates"].get<double>();
    std::printf("[ %s ] drawn %.0f analytic %.1f (z %.2f) candidates %.0f (%.4f per particle)\n", c.name.c_str(),
                drawn, analytic, (drawn - analytic) / std::sqrt(analytic), candidates, candidates / drawn);
    ASSERT_GT(analytic, 1e4) << c.name;
    // pbvr's tau~ approximates -ln(1 - alpha) / d within 1e-4 (relative): allowed beside the noise.
    EXPECT_LE(std::fabs(drawn - analytic), z * std::sqrt(analytic) + 1e-4 * analytic) << c.name;
    // The box: |J| is constant and tau linear, so the line keeps every candidate but the rounding
    // margin's (the constant bound tau_max |J|max kept about 60 %). The distorted hexes' |J| varies
    // (their thinning by |J| / |J|max remains); with opacity semantics tau~ is not linear.
    if (!c.distort && c.attenuation) {
      EXPECT_LT(candidates, 1.01 * drawn) << c.name;
    }
  }
}

class LineColumns : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(LineColumns, ParticlesFollowTauAcrossTheImage) {
  // Two cubes side by side along x (two hexes, or twelve tets), s = x: each cell's line tilts its
  // candidates towards larger x. Seen from above (parallel), column x's pixels have A = 1 -
  // exp(-tau(x) L), RGB = c A; binned in 8 bands of columns, each band's mean residual of A is a z
  // test; a sampler drawing the mirrored density in each cube (tau(x0 + x1 - x)) must fail some
  // band by 2z.
  const std::string dir = MakeTempDir("line-columns");
  auto grid = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, 2, 1, 1, GetParam());
  AddLinearPointField(grid, "f", 0.0, {1, 0, 0});
  WriteMesh(grid, dir + "/m.vtu");
  TfModel tf;
  tf.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  tf.points = {0, 0.0, 0.5, 0.0, 1, 0.9, 0.5, 0.0};
  tf.range = {0, 1};
  tf.unitDistance = 1.0;
  tf.attenuation = true;  // tau = 0.9 x
  const int W = 96, H = 96, passes = 64;
  const CameraModel cam = TopCamera(0.6);
  const json scene = FieldScene("m.vtu", W, H, {0, 0, 0}, cam, tf, passes,
                                int(TestSeed(GetParam() == CubeSplit::kHex ? 52 : 53)));
  const RunResult r = RenderScene(dir, scene, "out.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/out.exr");
  const std::vector<int> pixels = InteriorPixels(cam, W, H, {0, 0, 0}, {1, 1, 1}, 1);
  constexpr int kBands = 8;
  const double z = BonferroniZ(kFamilyAlpha, kBands);
  std::vector<std::vector<int>> band(kBands);
  std::vector<Rgba> expected(size_t(W) * H), mirrored(size_t(W) * H);
  for (int p : pixels) {
    const Ray ray = PixelRay(cam, W, H, p % W, p / W);
    double t0, t1;
    ASSERT_TRUE(IntersectBox(ray, {0, 0, 0}, {1, 1, 1}, t0, t1));
    const double x = ray.origin[0] + 0.5 * (t0 + t1) * ray.dir[0];
    expected[size_t(p)] = ExpectedPixel(ray, t0, t1, [](const Vec3& q) { return q[0]; }, tf, {0, 0, 0}, 200);
    const double m = x < 0.5 ? 0.5 - x : 1.5 - x;  // the mirrored density within each hex
    mirrored[size_t(p)] = ExpectedPixel(ray, t0, t1, [m](const Vec3&) { return m; }, tf, {0, 0, 0}, 200);
    band[size_t(std::clamp(int(x * kBands), 0, kBands - 1))].push_back(p);
  }
  double power = 0;
  for (int b = 0; b < kBands; ++b) {
    ASSERT_GT(band[size_t(b)].size(), 200u) << "band " << b;
    const MeanSe s = ResidualStats(img, expected, band[size_t(b)], 3);
    EXPECT_LE(std::abs(s.mean), z * (s.se + 1e-6)) << "band " << b << ": " << Describe(s);
    double d = 0;
    for (int p : band[size_t(b)]) d += mirrored[size_t(p)][3] - expected[size_t(p)][3];
    power = std::max(power, std::abs(d / double(band[size_t(b)].size())) / (s.se + 1e-6));
  }
  RecordProperty("power_mirrored", std::to_string(power));
  EXPECT_GT(power, 2 * z) << "cannot tell the mirrored density from the right one";
}

INSTANTIATE_TEST_SUITE_P(Cells, LineColumns, ::testing::Values(CubeSplit::kHex, CubeSplit::kSixTets),
                         [](const auto& info) { return info.param == CubeSplit::kHex ? "Hexes" : "Tets"; });

}  // namespace
}  // namespace pbvr::test
