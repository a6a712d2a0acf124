// The reference ray caster against analytic values (homogeneous media: I = c (1 - exp(-tau L)),
// L the ray's chord through the mesh, computed here from the camera spec, not from ViewParams) and
// against a fine 1D integration of the transfer function along each ray (linear fields), on meshes
// that stress the interval logic: rays along faces and edges, curved (jittered) hexes, re-entry,
// inverted and zero-volume cells.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>

#include "node/scene/Camera.h"
#include "node/reference/CellBvh.h"
#include "node/device/DeviceMath.h"
#include "pbvr/Error.hpp"
#include "node/mesh/MeshReader.h"
#include "node/reference/RayCaster.h"
#include "node/reference/RayCellInterval.h"
#include "node/reference/RayIntegrator.h"
#include "tests/TestMeshes.h"
#include "tests/StatTest.h"

namespace pbvr::test {
namespace {

using V3 = std::array<double, 3>;
using Rgba = std::array<double, 4>;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTol = 1e-4;

V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 Cross(const V3& a, const V3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 Unit(const V3& a) { const double n = std::sqrt(Dot(a, a)); return {a[0] / n, a[1] / n, a[2] / n}; }
V3 At(const V3& o, const V3& d, double t) { return {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]}; }

// ---- meshes ------------------------------------------------------------------------------------

MeshPartition ToPartition(vtkUnstructuredGrid* grid, const std::string& tag) {
  const std::string path = MakeTempDir("raycast-" + tag) + "/mesh.vtu";
  WriteMesh(grid, path);
  return ReadMesh(path, {"f", ""});
}

vtkSmartPointer<vtkUnstructuredGrid> Box(V3 lo, V3 hi, std::array<int, 3> n, CubeSplit split) {
  auto g = MakeBoxMesh(test::Box{lo, hi}, n[0], n[1], n[2], split);
  AddLinearPointField(g, "f", 1.0, {0, 0, 0});
  return g;
}

V3 Centroid(vtkUnstructuredGrid* g, vtkIdType cell) {
  vtkNew<vtkIdList> ids;
  g->GetCellPoints(cell, ids);
  V3 c{0, 0, 0};
  for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k) {
    double x[3];
    g->GetPoint(ids->GetId(k), x);
    for (int a = 0; a < 3; ++a) c[a] += x[a] / ids->GetNumberOfIds();
  }
  return c;
}

// The same points; cells kept where `keep`, their node lists passed through `edit`.
vtkSmartPointer<vtkUnstructuredGrid> Rebuild(vtkUnstructuredGrid* g, const std::function<bool(const V3&)>& keep,
                                             const std::function<void(int, vtkIdType, vtkIdList*)>& edit = {}) {
  auto out = vtkSmartPointer<vtkUnstructuredGrid>::New();
  out->SetPoints(g->GetPoints());
  out->GetPointData()->ShallowCopy(g->GetPointData());
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c) {
    if (!keep(Centroid(g, c))) continue;
    g->GetCellPoints(c, ids);
    if (edit) edit(g->GetCellType(c), c, ids);
    out->InsertNextCell(g->GetCellType(c), ids);
  }
  return out;
}

// Moves every point by up to `amount` per axis, except along the axes where it lies on the box's
// boundary: internal faces become non-planar, the union stays the box.
void Jitter(vtkUnstructuredGrid* g, V3 lo, V3 hi, double amount, unsigned seed) {
  std::mt19937 rng(pbvr::test::TestSeed(seed));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(-amount, amount);
  for (vtkIdType p = 0; p < g->GetNumberOfPoints(); ++p) {
    double x[3];
    g->GetPoint(p, x);
    for (int a = 0; a < 3; ++a) {
      const double du = u(rng);
      const bool onBoundary = std::fabs(x[a] - lo[a]) < 1e-9 || std::fabs(x[a] - hi[a]) < 1e-9;
      if (!onBoundary) x[a] += du;
    }
    g->GetPoints()->SetPoint(p, x);
  }
  g->GetPoints()->Modified();
}

// ---- transfer functions ------------------------------------------------------------------------

TransferFunction ConstantTf(V3 c, double alpha, double d) {
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, c[0], c[1], c[2], 2, c[0], c[1], c[2]};
  spec.points = {0, alpha, 0.5, 0, 2, alpha, 0.5, 0};
  spec.range = std::array<double, 2>{0, 2};
  spec.unitDistance = d;
  return TransferFunction(spec, 0, 2);
}

// Kinks at 0.9 and 1.3 (plus the -ln(1 - alpha) refinement), colour kinked at 1.
TransferFunction KinkedTf() {
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 0, 0, 1, 0, 1, 0, 2, 0, 0, 1};
  spec.points = {0, 0.0, 0.5, 0, 0.9, 0.7, 0.5, 0, 1.3, 0.2, 0.5, 0, 2, 0.9, 0.5, 0};
  spec.range = std::array<double, 2>{0, 2};
  spec.unitDistance = 0.5;
  return TransferFunction(spec, 0, 2);
}

double TauOf(double alpha, double d) { return -std::log1p(-alpha) / d; }

// ---- the camera, read independently of ViewParams -----------------------------------------------

CameraSpec Camera(V3 position, V3 focal, V3 up, bool parallel, double scale = 1.0) {
  CameraSpec c;
  c.position = position;
  c.focalPoint = focal;
  c.viewUp = up;
  c.parallel = parallel;
  c.parallelScale = scale;
  c.viewAngle = 30;
  return c;
}

struct TestRay {
  V3 o, d;
  double tMin;
};

// Pixel point (x, y) (pixel centres at +0.5): VTK semantics, PBVR's near plane (1% of the focal distance).
TestRay PixelRay(const CameraSpec& cam, int W, int H, double x, double y) {
  const V3 raw = Sub(cam.focalPoint, cam.position);
  const V3 dir = Unit(raw), right = Unit(Cross(dir, cam.viewUp)), up = Cross(right, dir);
  const double scale = cam.parallel ? 0.5 * H / *cam.parallelScale : 0.5 * H / std::tan(cam.viewAngle * M_PI / 360);
  const double a = (x - 0.5 * W) / scale, b = (0.5 * H - y) / scale;
  if (cam.parallel) {
    V3 o;
    for (int k = 0; k < 3; ++k) o[k] = cam.position[k] + a * right[k] + b * up[k];
    return {o, dir, -kInf};
  }
  V3 d;
  for (int k = 0; k < 3; ++k) d[k] = dir[k] + a * right[k] + b * up[k];
  d = Unit(d);
  return {cam.position, d, 0.01 * std::sqrt(Dot(raw, raw)) / Dot(d, dir)};
}

// [t0, t1] of the ray in the box (clipped at tMin); false when it misses.
bool BoxSpan(const TestRay& r, V3 lo, V3 hi, double& t0, double& t1) {
  t0 = r.tMin;
  t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    if (r.d[a] == 0) {
      if (r.o[a] < lo[a] || r.o[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - r.o[a]) / r.d[a], tb = (hi[a] - r.o[a]) / r.d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t1 > t0;
}

double Chord(const TestRay& r, V3 lo, V3 hi) {
  double t0, t1;
  return BoxSpan(r, lo, hi, t0, t1) ? t1 - t0 : 0.0;
}

Rgba Homogeneous(double tau, double length, V3 c, V3 bg) {
  const double T = std::exp(-tau * length);
  return {c[0] * (1 - T) + bg[0] * T, c[1] * (1 - T) + bg[1] * T, c[2] * (1 - T) + bg[2] * T, 1 - T};
}

// Midpoint steps, exact per step for constant tau and colour: error O(h^2).
Rgba FineIntegral(const TestRay& r, double t0, double t1, const std::function<double(const V3&)>& field,
                  const TransferFunction& tf, V3 bg, int steps) {
  double T = 0;
  Rgba out{0, 0, 0, 0};
  const double h = (t1 - t0) / steps;
  for (int k = 0; k < steps; ++k) {
    const double s = field(At(r.o, r.d, t0 + (k + 0.5) * h));
    const double tau = tf.Tau(s), w = std::exp(-T) * -std::expm1(-tau * h);
    const std::array<double, 3> c = tf.Colour(s);
    for (int i = 0; i < 3; ++i) out[i] += c[i] * w;
    T += tau * h;
  }
  const double trans = std::exp(-T);
  for (int i = 0; i < 3; ++i) out[i] += bg[i] * trans;
  out[3] = 1 - trans;
  return out;
}

// Casts and returns the largest |pixel - expected(x, y)| over all channels and pixels.
double MaxError(const MeshPartition& mesh, const TransferFunction& tf, const CameraSpec& cam, int W, int H, V3 bg,
                const std::function<Rgba(const TestRay&)>& expected, int raysPerSide = 1,
                RayCastStats* stats = nullptr) {
  const device::ViewParams vp = MakeViewParams(cam, W, H, mesh.origin);
  const AveragedImage img = RayCast(mesh, tf, vp, bg, raysPerSide, 2, stats);
  EXPECT_EQ(img.width, W);
  EXPECT_EQ(img.height, H);
  double worst = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const Rgba e = expected(PixelRay(cam, W, H, x + 0.5, y + 0.5));
      for (int c = 0; c < 4; ++c) {
        const double v = img.rgba[(size_t(y) * W + x) * 4 + c];
        EXPECT_TRUE(std::isfinite(v));
        const double err = std::fabs(v - e[c]);
        if (!(err <= worst)) worst = std::isfinite(err) ? err : kInf;
      }
    }
  return worst;
}

const auto kAllSplits = ::testing::Values(CubeSplit::kHex, CubeSplit::kFiveTets, CubeSplit::kSixTets,
                                          CubeSplit::kTwoWedges, CubeSplit::kSixPyramids);

const V3 kC{0.9, 0.5, 0.1}, kBg{0.1, 0.3, 0.6};

// =================================================================================================
// Homogeneous slab, oblique views: I = c (1 - exp(-tau L_ray)) with L_ray the chord (L / cos phi).

using SlabParam = std::tuple<bool, CubeSplit>;
class RayCastHomogeneousSlab : public ::testing::TestWithParam<SlabParam> {};

TEST_P(RayCastHomogeneousSlab, EveryPixelMatchesTheAnalyticIntegral) {
  const auto [parallel, split] = GetParam();
  const V3 lo{-2, -2, -0.5}, hi{2, 2, 0.5};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {4, 4, 2}, split), "slab");
  const double alpha = 0.6, d = 0.7, tau = TauOf(alpha, d);
  const CameraSpec cam = Camera({1.0, 0.5, 5}, {0, 0, 0}, {0, 1, 0}, parallel, 1.0);
  const double err = MaxError(mesh, ConstantTf(kC, alpha, d), cam, 20, 20, kBg,
                              [&](const TestRay& r) { return Homogeneous(tau, Chord(r, lo, hi), kC, kBg); });
  EXPECT_LE(err, kTol);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastHomogeneousSlab, ::testing::Combine(::testing::Bool(), kAllSplits),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "Parallel" : "Perspective") +
                                  SplitName(std::get<1>(info.param));
                         });

// =================================================================================================
// Linear field through a slab, kinked opacity and colour ramps: vs a fine 1D integration.

class RayCastLinearField : public ::testing::TestWithParam<SlabParam> {};

TEST_P(RayCastLinearField, MatchesFineOneDimensionalIntegration) {
  const auto [parallel, split] = GetParam();
  const V3 lo{-2, -2, -0.5}, hi{2, 2, 0.5}, grad{0.25, -0.1, 0.9};
  auto grid = Box(lo, hi, {4, 4, 2}, split);
  AddLinearPointField(grid, "f", 1.0, grad);
  const MeshPartition mesh = ToPartition(grid, "linear");
  const TransferFunction tf = KinkedTf();
  auto field = [&](const V3& x) { return 1.0 + Dot(grad, x); };
  const CameraSpec cam = Camera({1.5, -1.0, 4}, {0, 0, 0}, {0, 1, 0}, parallel, 1.0);
  const double err = MaxError(mesh, tf, cam, 12, 12, kBg, [&](const TestRay& r) {
    double t0, t1;
    if (!BoxSpan(r, lo, hi, t0, t1)) return Rgba{kBg[0], kBg[1], kBg[2], 0};
    return FineIntegral(r, t0, t1, field, tf, kBg, 20000);
  });
  EXPECT_LE(err, kTol);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastLinearField, ::testing::Combine(::testing::Bool(), kAllSplits),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "Parallel" : "Perspective") +
                                  SplitName(std::get<1>(info.param));
                         });

// =================================================================================================
// Axis-aligned parallel view of a structured mesh, pixel centres on the lattice lines (spacing 1,
// pixel 1/4): rays run exactly along shared faces (x = i, y = j, the split's diagonal planes) and
// edges. Neither gaps nor double counting: every pixel sees exactly the thickness L = 1.

class RayCastAlongFaces : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(RayCastAlongFaces, EveryPixelSeesTheThicknessOnce) {
  const V3 lo{-3, -3, -0.5}, hi{3, 3, 0.5};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {6, 6, 2}, GetParam()), "faces");
  const double alpha = 0.5, d = 1.0, tau = TauOf(alpha, d);
  const CameraSpec cam = Camera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, true, 17.0 / 8.0);  // 4 pixels per unit
  const double err = MaxError(mesh, ConstantTf(kC, alpha, d), cam, 17, 17, kBg,
                              [&](const TestRay&) { return Homogeneous(tau, 1.0, kC, kBg); });
  EXPECT_LE(err, kTol);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastAlongFaces, kAllSplits,
                         [](const auto& info) { return SplitName(info.param); });

// The same along the x axis, where the six-tet split's diagonal planes y = z contain the rays.
TEST(RayCastAlongFaces, SideViewOfSixTets) {
  const V3 lo{-0.5, -3, -3}, hi{0.5, 3, 3};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {1, 6, 6}, CubeSplit::kSixTets), "side");
  const double tau = TauOf(0.5, 1.0);
  const CameraSpec cam = Camera({5, 0, 0}, {0, 0, 0}, {0, 0, 1}, true, 17.0 / 8.0);
  const double err = MaxError(mesh, ConstantTf(kC, 0.5, 1.0), cam, 17, 17, kBg,
                              [&](const TestRay&) { return Homogeneous(tau, 1.0, kC, kBg); });
  EXPECT_LE(err, kTol);
}

// =================================================================================================
// Curved cells: jittered interior nodes make the hexes' shared faces bilinear (non-planar) patches;
// the union is still the box, and the trilinear interpolant still reproduces a linear field.

class RayCastJittered : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(RayCastJittered, ConstantFieldSeesTheChord) {
  const V3 lo{-1, -1, -0.5}, hi{1, 1, 0.5};
  auto grid = Box(lo, hi, {4, 4, 2}, GetParam());
  Jitter(grid, lo, hi, 0.1, 7);
  const MeshPartition mesh = ToPartition(grid, "jitter");
  const double tau = TauOf(0.7, 0.5);
  RayCastStats stats;
  const CameraSpec cam = Camera({1.2, 0.8, 3}, {0, 0, 0}, {0, 1, 0}, false);
  const double err = MaxError(mesh, ConstantTf(kC, 0.7, 0.5), cam, 16, 16, kBg,
                              [&](const TestRay& r) { return Homogeneous(tau, Chord(r, lo, hi), kC, kBg); }, 1,
                              &stats);
  EXPECT_LE(err, kTol);
  if (GetParam() == CubeSplit::kHex || GetParam() == CubeSplit::kTwoWedges) {
    EXPECT_GT(stats.curvedCells, 0);
  }
}

TEST_P(RayCastJittered, LinearFieldMatchesFineIntegration) {
  const V3 lo{-1, -1, -0.5}, hi{1, 1, 0.5}, grad{0.3, 0.2, 0.8};
  auto grid = Box(lo, hi, {4, 4, 2}, GetParam());
  Jitter(grid, lo, hi, 0.1, 11);
  AddLinearPointField(grid, "f", 1.0, grad);
  const MeshPartition mesh = ToPartition(grid, "jitter-linear");
  const TransferFunction tf = KinkedTf();
  auto field = [&](const V3& x) { return 1.0 + Dot(grad, x); };
  const CameraSpec cam = Camera({-0.8, 1.1, 3}, {0, 0, 0}, {0, 1, 0}, true, 0.8);
  const double err = MaxError(mesh, tf, cam, 12, 12, kBg, [&](const TestRay& r) {
    double t0, t1;
    if (!BoxSpan(r, lo, hi, t0, t1)) return Rgba{kBg[0], kBg[1], kBg[2], 0};
    return FineIntegral(r, t0, t1, field, tf, kBg, 20000);
  });
  EXPECT_LE(err, kTol);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastJittered, kAllSplits, [](const auto& info) { return SplitName(info.param); });

// A hex whose top face is a saddle z = 1 + h (1 - 2u)(1 - 2v): along the rising diagonal at height
// 1 + h/4 the ray is inside for u <= 1/4 and u >= 3/4 only (leaves and re-enters one cell).
vtkSmartPointer<vtkUnstructuredGrid> SaddleHex(double h) {
  auto g = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> pts;
  const double xy[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int k = 0; k < 4; ++k) pts->InsertNextPoint(xy[k][0], xy[k][1], 0.0);
  for (int k = 0; k < 4; ++k) pts->InsertNextPoint(xy[k][0], xy[k][1], k % 2 ? 1 - h : 1 + h);
  g->SetPoints(pts);
  vtkIdType ids[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  g->InsertNextCell(VTK_HEXAHEDRON, 8, ids);
  AddLinearPointField(g, "f", 1.0, {0, 0, 0});
  return g;
}

TEST(RayCellInterval, SaddleFacedHexGivesTwoIntervals) {
  const double h = 0.4, z = 1 + h / 4;
  const MeshPartition mesh = ToPartition(SaddleHex(h), "saddle");
  const CellNodes cell = GatherCell(mesh, 0);
  ASSERT_EQ(ClassifyCell(cell), CellShape::kCurved);
  const double r2 = std::sqrt(0.5);
  const Ray ray{{-0.5 - mesh.origin[0], -0.5 - mesh.origin[1], z - mesh.origin[2]}, {r2, r2, 0}, -kInf, kInf};
  std::vector<Interval> iv;
  AppendRayCellIntervals(cell, CellShape::kCurved, ray, iv);
  ASSERT_EQ(iv.size(), 2u);
  const double s2 = std::sqrt(2.0);
  EXPECT_NEAR(iv[0].t0, 0.5 * s2, 1e-6);
  EXPECT_NEAR(iv[0].t1, 0.75 * s2, 1e-6);
  EXPECT_NEAR(iv[1].t0, 1.25 * s2, 1e-6);
  EXPECT_NEAR(iv[1].t1, 1.5 * s2, 1e-6);
}

TEST(RayCastNonConvex, SaddleFacedHexCountsOnlyTheInsideParts) {
  const double h = 0.4, z = 1 + h / 4;
  const MeshPartition mesh = ToPartition(SaddleHex(h), "saddle-cast");
  const double r2 = std::sqrt(0.5), tau = TauOf(0.5, 1.0);
  const CameraSpec cam = Camera({0.5 - 5 * r2, 0.5 - 5 * r2, z}, {0.5, 0.5, z}, {0, 0, 1}, true, 1.0);
  const double err = MaxError(mesh, ConstantTf(kC, 0.5, 1.0), cam, 1, 1, kBg,
                              [&](const TestRay&) { return Homogeneous(tau, 0.5 * std::sqrt(2.0), kC, kBg); });
  EXPECT_LE(err, kTol);
}

// =================================================================================================
// Non-convex meshes: the ray leaves the mesh and re-enters.

class RayCastNonConvex : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(RayCastNonConvex, TwoSeparatedBoxes) {
  const V3 lo{-2, -1, -1}, hi{2, 1, 1};
  const V3 loA{-2, -1, -1}, hiA{-0.5, 1, 1}, loB{0.5, -1, -1}, hiB{2, 1, 1};
  auto grid = Rebuild(Box(lo, hi, {8, 2, 2}, GetParam()), [](const V3& c) { return std::fabs(c[0]) > 0.5; });
  const MeshPartition mesh = ToPartition(grid, "two-boxes");
  const double tau = TauOf(0.4, 1.0);
  for (bool parallel : {false, true}) {
    const CameraSpec cam = Camera({7, 1.5, 2.5}, {0, 0, 0}, {0, 0, 1}, parallel, 1.5);
    const double err = MaxError(mesh, ConstantTf(kC, 0.4, 1.0), cam, 16, 16, kBg, [&](const TestRay& r) {
      return Homogeneous(tau, Chord(r, loA, hiA) + Chord(r, loB, hiB), kC, kBg);
    });
    EXPECT_LE(err, kTol) << (parallel ? "parallel" : "perspective");
  }
}

TEST_P(RayCastNonConvex, LShape) {
  const V3 lo{0, 0, 0}, hi{2, 2, 1};
  const V3 loA{0, 0, 0}, hiA{2, 1, 1}, loB{0, 1, 0}, hiB{1, 2, 1};
  auto grid = Rebuild(Box(lo, hi, {4, 4, 2}, GetParam()), [](const V3& c) { return c[0] < 1 || c[1] < 1; });
  const MeshPartition mesh = ToPartition(grid, "l-shape");
  const double tau = TauOf(0.6, 0.5);
  const CameraSpec cam = Camera({4, 3.2, 1.6}, {1, 1, 0.5}, {0, 0, 1}, false);
  const double err = MaxError(mesh, ConstantTf(kC, 0.6, 0.5), cam, 16, 16, kBg, [&](const TestRay& r) {
    return Homogeneous(tau, Chord(r, loA, hiA) + Chord(r, loB, hiB), kC, kBg);
  });
  EXPECT_LE(err, kTol);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastNonConvex, kAllSplits, [](const auto& info) { return SplitName(info.param); });

// =================================================================================================
// Inverted cells count like positive ones; zero-volume cells (flat, collapsed) count nothing, even
// when the rays lie in their plane.

// Node order reversing the orientation of a VTK tet, wedge or hex.
void Invert(int type, vtkIdList* ids) {
  std::vector<vtkIdType> v(ids->GetNumberOfIds());
  for (size_t k = 0; k < v.size(); ++k) v[k] = ids->GetId(vtkIdType(k));
  if (type == VTK_TETRA) std::swap(v[1], v[2]);
  else if (type == VTK_WEDGE) { std::swap(v[1], v[2]); std::swap(v[4], v[5]); }
  else if (type == VTK_HEXAHEDRON) std::rotate(v.begin(), v.begin() + 4, v.end());
  else if (type == VTK_PYRAMID) std::swap(v[1], v[3]);
  for (size_t k = 0; k < v.size(); ++k) ids->SetId(vtkIdType(k), v[k]);
}

// Flat cells in the plane x = 0.3 (containing the view direction) and z = 1.5, in front of the slab.
void AddZeroVolumeCells(vtkUnstructuredGrid* g) {
  vtkPoints* p = g->GetPoints();
  auto at = [&](double x, double y, double z) { return p->InsertNextPoint(x, y, z); };
  vtkIdType tet[4] = {at(0.3, -1, 1), at(0.3, 1, 1), at(0.3, 0, 2), at(0.3, 0.2, 1.4)};
  g->InsertNextCell(VTK_TETRA, 4, tet);
  vtkIdType collapsed[4] = {at(-1, -1, 1.2), at(1, -1, 1.2), at(0, 1, 1.9), 0};
  collapsed[3] = collapsed[2];
  g->InsertNextCell(VTK_TETRA, 4, collapsed);
  vtkIdType q[4] = {at(-1, -1, 1.5), at(1, -1, 1.5), at(1, 1, 1.5), at(-1, 1, 1.5)};
  vtkIdType hex[8] = {q[0], q[1], q[2], q[3], q[0], q[1], q[2], q[3]};
  g->InsertNextCell(VTK_HEXAHEDRON, 8, hex);
  vtkIdType w[6] = {at(0.3, -1, 1), at(0.3, 1, 1), at(0.3, 0, 2), at(0.3, -1, 1.8), at(0.3, 1, 1.8), at(0.3, 0, 2.8)};
  g->InsertNextCell(VTK_WEDGE, 6, w);
}

class RayCastOrientation : public ::testing::TestWithParam<CubeSplit> {};

TEST_P(RayCastOrientation, InvertedCellsCountAndZeroVolumeCellsDoNot) {
  const V3 lo{-2, -2, -0.5}, hi{2, 2, 0.5};
  auto grid = Rebuild(Box(lo, hi, {4, 4, 2}, GetParam()), [](const V3&) { return true; },
                      [](int type, vtkIdType c, vtkIdList* ids) { if (c % 2) Invert(type, ids); });
  AddZeroVolumeCells(grid);
  AddLinearPointField(grid, "f", 1.0, {0, 0, 0});
  const MeshPartition mesh = ToPartition(grid, "orientation");
  const double tau = TauOf(0.5, 1.0);
  RayCastStats stats;
  for (bool parallel : {true, false}) {
    const CameraSpec cam = Camera({0.3, 0.1, 5}, {0.3, 0.1, 0}, {0, 1, 0}, parallel, 1.0);
    const double err = MaxError(mesh, ConstantTf(kC, 0.5, 1.0), cam, 21, 21, kBg,
                                [&](const TestRay& r) { return Homogeneous(tau, Chord(r, lo, hi), kC, kBg); }, 1,
                                &stats);
    EXPECT_LE(err, kTol) << (parallel ? "parallel" : "perspective");
  }
  EXPECT_EQ(stats.degenerateCells, 4);
}

INSTANTIATE_TEST_SUITE_P(Splits, RayCastOrientation, kAllSplits, [](const auto& info) { return SplitName(info.param); });

// =================================================================================================
// Cell data: two homogeneous layers, composited in order.

TEST(RayCast, CellDataLayersCompositeFrontToBack) {
  const V3 lo{-2, -2, -1}, hi{2, 2, 1};
  auto grid = Box(lo, hi, {2, 2, 2}, CubeSplit::kSixTets);
  grid->GetPointData()->RemoveArray("f");
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) f->InsertNextValue(Centroid(grid, c)[2] > 0 ? 0.0 : 2.0);
  grid->GetCellData()->AddArray(f);
  const MeshPartition mesh = ToPartition(grid, "cells");
  ASSERT_TRUE(mesh.cellScalars);
  TransferFunctionSpec spec;  // s = 0: red, alpha 0.3; s = 2: blue, alpha 0.8
  spec.rgbPoints = {0, 1, 0, 0, 2, 0, 0, 1};
  spec.points = {0, 0.3, 0.5, 0, 2, 0.8, 0.5, 0};
  spec.range = std::array<double, 2>{0, 2};
  const TransferFunction tf(spec, 0, 2);
  const double tauFront = TauOf(0.3, 1), tauBack = TauOf(0.8, 1);
  const CameraSpec cam = Camera({0.4, 0.2, 6}, {0, 0, 0}, {0, 1, 0}, false);
  const double err = MaxError(mesh, tf, cam, 12, 12, kBg, [&](const TestRay& r) {
    const double Tf = std::exp(-tauFront * Chord(r, {-2, -2, 0}, {2, 2, 1}));
    const double Tb = std::exp(-tauBack * Chord(r, {-2, -2, -1}, {2, 2, 0}));
    return Rgba{(1 - Tf) + Tf * Tb * kBg[0], Tf * Tb * kBg[1], Tf * (1 - Tb) + Tf * Tb * kBg[2], 1 - Tf * Tb};
  });
  EXPECT_LE(err, kTol);
}

// =================================================================================================
// Camera details: the perspective near plane, stratified rays, determinism.

TEST(RayCast, PerspectiveCountsOnlyBeyondTheNearPlane) {
  const V3 lo{-2, -2, -0.5}, hi{2, 2, 0.5};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {4, 4, 2}, CubeSplit::kFiveTets), "near");
  const double tau = TauOf(0.3, 1.0);
  // Eye inside the slab, focal distance 1: the near plane is at view depth 0.01.
  const CameraSpec cam = Camera({0.1, 0.2, 0.3}, {0.1, 0.2, -0.7}, {0, 1, 0}, false);
  const double err = MaxError(mesh, ConstantTf(kC, 0.3, 1.0), cam, 10, 10, kBg,
                              [&](const TestRay& r) { return Homogeneous(tau, Chord(r, lo, hi), kC, kBg); });
  EXPECT_LE(err, kTol);
  // And the chord really starts at the near plane, not at the eye: the difference is visible.
  const TestRay centre = PixelRay(cam, 10, 10, 5, 5);
  EXPECT_GT(std::fabs(Homogeneous(tau, Chord(centre, lo, hi), kC, kBg)[0] -
                      Homogeneous(tau, Chord(centre, lo, hi) + 0.01, kC, kBg)[0]), 10 * kTol);
}

TEST(RayCast, ParallelCountsTheWholeLine) {
  // Eye inside the slab: PBVR keeps particles behind the eye in parallel projection, so does the
  // reference (L = the full thickness, not the part in front).
  const V3 lo{-2, -2, -0.5}, hi{2, 2, 0.5};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {4, 4, 2}, CubeSplit::kSixTets), "parallel-inside");
  const double tau = TauOf(0.3, 1.0);
  const CameraSpec cam = Camera({0.1, 0.2, 0.2}, {0.1, 0.2, -0.8}, {0, 1, 0}, true, 1.0);
  const double err = MaxError(mesh, ConstantTf(kC, 0.3, 1.0), cam, 10, 10, kBg,
                              [&](const TestRay&) { return Homogeneous(tau, 1.0, kC, kBg); });
  EXPECT_LE(err, kTol);
}

TEST(RayCast, StratifiedRaysAverageThePixelFootprint) {
  // Box edge x = 0 through the centres of column 2 of a 5-wide image (pixel = 1/2 unit).
  const V3 lo{-3, -3, -0.5}, hi{0, 3, 0.5};
  const MeshPartition mesh = ToPartition(Box(lo, hi, {3, 6, 1}, CubeSplit::kHex), "footprint");
  const double tau = TauOf(0.5, 1.0);
  const CameraSpec cam = Camera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, true, 1.25);
  const device::ViewParams vp = MakeViewParams(cam, 5, 5, mesh.origin);
  const Rgba full = Homogeneous(tau, 1.0, kC, kBg), empty{kBg[0], kBg[1], kBg[2], 0};
  for (int n : {1, 2, 4}) {
    const AveragedImage img = RayCast(mesh, ConstantTf(kC, 0.5, 1.0), vp, kBg, n, 2);
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 5; ++x)
        for (int c = 0; c < 4; ++c) {
          // n = 1: the centre ray runs along the boundary face and counts (inclusive); n even: half.
          const double e = x < 2 ? full[c] : x > 2 ? empty[c] : n == 1 ? full[c] : 0.5 * (full[c] + empty[c]);
          EXPECT_NEAR(img.rgba[(size_t(y) * 5 + x) * 4 + c], e, kTol) << "n=" << n << " x=" << x << " c=" << c;
        }
  }
  EXPECT_THROW(RayCast(mesh, ConstantTf(kC, 0.5, 1.0), vp, kBg, 0, 1), UsageError);
}

TEST(RayCast, OutputDoesNotDependOnTheThreadCount) {
  const V3 lo{-1, -1, -0.5}, hi{1, 1, 0.5};
  auto grid = Box(lo, hi, {4, 4, 2}, CubeSplit::kHex);
  Jitter(grid, lo, hi, 0.1, 3);
  AddLinearPointField(grid, "f", 1.0, {0.3, 0.2, 0.8});
  const MeshPartition mesh = ToPartition(grid, "threads");
  const device::ViewParams vp = MakeViewParams(Camera({1, 1, 3}, {0, 0, 0}, {0, 1, 0}, false), 9, 7, mesh.origin);
  const AveragedImage one = RayCast(mesh, KinkedTf(), vp, kBg, 2, 1);
  const AveragedImage three = RayCast(mesh, KinkedTf(), vp, kBg, 2, 3);
  EXPECT_EQ(one.rgba, three.rgba);
  EXPECT_EQ(one.width, 9);
  EXPECT_EQ(one.height, 7);
}

// =================================================================================================
// Building blocks.

TEST(CellBvh, QueryFindsEveryCellWhoseBoxTheRayMeets) {
  const MeshPartition mesh = ToPartition(Box({-1, -1, -1}, {1, 1, 1}, {5, 4, 3}, CubeSplit::kFiveTets), "bvh");
  std::vector<int64_t> all(mesh.CellCount());
  for (int64_t c = 0; c < mesh.CellCount(); ++c) all[c] = c;
  const CellBvh bvh(mesh, all);
  std::mt19937 rng(pbvr::test::TestSeed(5));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int k = 0; k < 200; ++k) {
    const V3 o{u(rng), u(rng), u(rng)};
    V3 d = Unit({u(rng), u(rng), u(rng)});
    if (k % 4 == 0) d = {0, 0, 1};  // axis-parallel: zero direction components
    std::vector<int64_t> found;
    bvh.Query(o, d, -kInf, kInf, found);
    std::sort(found.begin(), found.end());
    for (int64_t c = 0; c < mesh.CellCount(); ++c) {
      V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
      for (int64_t i = mesh.offsets[c]; i < mesh.offsets[c + 1]; ++i)
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], double(mesh.points[3 * mesh.connectivity[i] + a]));
          hi[a] = std::max(hi[a], double(mesh.points[3 * mesh.connectivity[i] + a]));
        }
      if (Chord({o, d, -kInf}, lo, hi) > 0) {
        EXPECT_TRUE(std::binary_search(found.begin(), found.end(), c)) << "ray " << k << " cell " << c;
      }
    }
  }
}

TEST(RayCellInterval, ShapeFunctionsMatchTheKernels) {
  std::mt19937 rng(pbvr::test::TestSeed(9));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(0, 1);
  for (uint8_t kind : {uint8_t(kHexahedron), uint8_t(kWedge)}) {
    CellNodes c;
    c.kind = kind;
    c.count = NodesOf(kind);
    float v[24], sv[8];
    const double hex[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    const double wedge[6][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
    for (int i = 0; i < c.count; ++i) {  // the reference element, perturbed (still injective)
      for (int a = 0; a < 3; ++a)
        v[3 * i + a] = float(c.x[i][a] = (kind == kWedge ? wedge[i][a] : hex[i][a]) + 0.3 * (u(rng) - 0.5));
      sv[i] = float(c.s[i] = u(rng));
    }
    c.size = 1;
    for (int k = 0; k < 20; ++k) {
      Vec3d xi{u(rng), u(rng), u(rng)};
      if (kind == kWedge && xi[0] + xi[1] > 1) { xi[0] = 1 - xi[0]; xi[1] = 1 - xi[1]; }
      float x[3], f, det;
      device::EvalIsoparametric(kind, v, sv, float(xi[0]), float(xi[1]), float(xi[2]), x, &f, &det);
      const Vec3d X = MapToCell(c, xi);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(X[a], x[a], 1e-5);
      EXPECT_NEAR(FieldAt(c, xi), f, 1e-5);
      Vec3d back = ReferenceCentre(kind);
      ASSERT_TRUE(InvertMap(c, X, back));
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(back[a], xi[a], 1e-9) << int(kind);
    }
  }
}

TEST(RayIntegrator, DoublePrecisionTablesMatchTheTransferFunction) {
  const TransferFunction tf = KinkedTf();
  MeshPartition empty;
  const RayIntegrator ri(empty, tf);
  for (double s = -0.5; s <= 2.5; s += 0.0137) {
    EXPECT_NEAR(ri.Tau(s), tf.Tau(s), 1e-5 * (1 + tf.Tau(s))) << s;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ri.Colour(s)[k], tf.Colour(s)[k], 1e-6) << s;
  }
}

}  // namespace
}  // namespace pbvr::test
