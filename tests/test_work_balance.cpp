// Ranks sharing one file split it by estimated work (node/mesh/WorkBalance.h), a partition outside the
// view plans no work (node/device/WorkPlan.h), and the transfer tables' search grids give exactly the
// binary search's answers (node/device/kernels/TransferLookup.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "node/scene/Camera.h"
#include "node/model/CellSetup.h"
#include "node/device/DeviceMath.h"
#include "node/model/TransferFunction.h"
#include "node/mesh/WorkBalance.h"
#include "node/device/WorkPlan.h"
#include "node/opacity/ProjectedOpacity.h"
#include "tests/StatTest.h"

namespace pbvr {
namespace {

// n tets in a row; cell c has the constant value value(c) at its 4 nodes.
MeshPartition Tets(int n, double (*value)(int)) {
  MeshPartition m;
  m.offsets = {0};
  for (int c = 0; c < n; ++c) {
    for (int k = 0; k < 4; ++k) {
      m.connectivity.push_back(int32_t(m.scalars.size()));
      m.scalars.push_back(float(value(c)));
      for (int d = 0; d < 3; ++d) m.points.push_back(float(c + (k == d + 1 ? 1 : 0)));
    }
    m.offsets.push_back(int64_t(m.connectivity.size()));
    m.kinds.push_back(kTetra);
    m.globalCellIds.push_back(uint64_t(c));
  }
  m.scalarRange = {0, 1};
  return m;
}

TransferFunction StepAtHalf() {  // tau = 0 below s = 0.5
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  spec.points = {0, 0, 0.5, 0, 0.5, 0, 0.5, 0, 0.5001, 0.5, 0.5, 0, 1, 0.5, 0.5, 0};
  return TransferFunction(spec, 0, 1);
}

TEST(WorkBalance, RangesTileTheMeshAndBalanceVisibleCells) {
  const MeshPartition m = Tets(100, [](int c) { return c < 80 ? 0.2 : 0.8; });  // last 20 visible
  const TransferFunction tf = StepAtHalf();
  // work: 80 culled * 0.2 + 20 visible * 4 = 96; half of it ends after the 8th visible cell
  auto [a0, a1] = CellRangeByWork(m, tf, 0, 0, 2);
  auto [b0, b1] = CellRangeByWork(m, tf, 0, 1, 2);
  EXPECT_EQ(a0, 0);
  EXPECT_EQ(a1, b0);
  EXPECT_EQ(b1, 100);
  EXPECT_NEAR(double(a1), 88.0, 1.0);
  // subdivided tets weigh their 8^k children: the culled cells then hardly count
  auto [s0, s1] = CellRangeByWork(m, tf, 2, 0, 2);
  EXPECT_NEAR(double(s1), 90.0, 1.0);
  EXPECT_EQ(s0, 0);
  // more ranks than cells: empty ranges, still a tiling
  int64_t next = 0;
  for (int r = 0; r < 150; ++r) {
    auto [f, l] = CellRangeByWork(m, tf, 0, r, 150);
    EXPECT_EQ(f, next);
    EXPECT_LE(f, l);
    next = l;
  }
  EXPECT_EQ(next, 100);
}

// With a view, a cell weighs its expected candidates too: cells near the camera (denser particles
// under perspective) count more, so the cut moves towards them; a camera twice as far back weighs
// the cells more evenly.
TEST(WorkBalance, ExpectedCandidatesMoveTheCutTowardsTheCamera) {
  const MeshPartition m = Tets(40, [](int) { return 0.9; });  // all visible, along x = y = z in [0, 41]
  const TransferFunction tf = StepAtHalf();
  auto cutSeenFrom = [&](std::array<double, 3> eye) {
    CameraSpec cam;
    cam.position = eye;
    cam.focalPoint = {20.5, 20.5, 20.5};
    cam.viewAngle = 80;
    WorkEstimate e{MakeViewParams(cam, 64, 64, {0, 0, 0}), 1000};
    const auto [first, last] = CellRangeByWork(m, tf, 0, 0, 2, &e);
    EXPECT_EQ(first, 0);
    return last;
  };
  EXPECT_EQ(CellRangeByWork(m, tf, 0, 0, 2).second, 20);
  const int64_t nearLow = cutSeenFrom({-8, -8, -8}), nearHigh = cutSeenFrom({49, 49, 49});
  EXPECT_LT(nearLow, 18) << "cells near the camera at the low end should weigh more";
  EXPECT_GT(nearHigh, 22);
  EXPECT_GT(cutSeenFrom({-40, -40, -40}), nearLow);
}

// n hexahedra in a row along x (cube i: [i, i+1] x [0, 1] x [0, 1], VTK order), the value 0.9 at
// every node; in the first `curved` of them node 6 is raised by 0.4, which puts them far from affine:
// the opacity from rays integrates them through their octants (48 tets each, 6 for the others).
MeshPartition Hexes(int n, int curved) {
  static constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  MeshPartition m;
  m.offsets = {0};
  for (int c = 0; c < n; ++c) {
    for (int k = 0; k < 8; ++k) {
      m.connectivity.push_back(int32_t(m.scalars.size()));
      m.scalars.push_back(0.9f);
      m.points.push_back(float(c + kCorner[k][0]));
      m.points.push_back(float(kCorner[k][1]));
      m.points.push_back(float(kCorner[k][2]) + (c < curved && k == 6 ? 0.4f : 0.0f));
    }
    m.offsets.push_back(int64_t(m.connectivity.size()));
    m.kinds.push_back(kHexahedron);
    m.globalCellIds.push_back(uint64_t(c));
  }
  m.scalarRange = {0, 1};
  return m;
}

// With opacity from rays, a cell weighs the opacity pass's tets and rays too. The first half's
// curved hexahedra take 8 times the others' tets, so the cut moves into that half, and each side's
// pass, its tets and rays as AddOpticalDepth counts them (weighted as the balance weighs them),
// costs about the same; without the rays, the cut stays near the middle and the curved half's pass
// costs several times the other's.
TEST(WorkBalance, OpacityRaysBalanceTheOpacityPass) {
  const int n = 40;
  const MeshPartition m = Hexes(n, n / 2);
  const TransferFunction tf = StepAtHalf();
  const CellSetup cells = PrepareCells(m, tf, false);
  ASSERT_EQ(cells.visible.size(), size_t(n));
  CameraSpec cam;
  cam.position = {20, -30, 0.5};
  cam.focalPoint = {20, 0.5, 0.5};
  cam.viewUp = {0, 0, 1};
  cam.viewAngle = 70;
  WorkEstimate e{MakeViewParams(cam, 128, 128, {0, 0, 0}), 1, 0};
  const auto passWork = [&](int64_t first, int64_t last) {  // the opacity pass over cells [first, last)
    std::vector<uint32_t> part;
    for (uint32_t c : cells.visible)
      if (c >= first && c < last) part.push_back(c);
    OpticalDepthImage image;
    OpticalDepthStats st;
    AddOpticalDepth(m, tf, e.view, 1, part, 1, image, &st);
    return kOpacityTetWork * double(st.cells) + kOpacityRayWork * double(st.rays);
  };
  const int64_t cutWithout = CellRangeByWork(m, tf, 0, 0, 2, &e).second;
  e.opacityRays = 1;
  const int64_t cut = CellRangeByWork(m, tf, 0, 0, 2, &e).second;
  EXPECT_NEAR(double(cutWithout), n / 2, 2.0);
  EXPECT_LT(cut, n / 2 - 4) << "the curved hexahedra's octants should weigh more";
  const double without = passWork(0, cutWithout) / passWork(cutWithout, n), with = passWork(0, cut) / passWork(cut, n);
  EXPECT_GT(without, 2.0);
  EXPECT_NEAR(with, 1.0, 0.15) << "cut " << cut << " of " << n;
  RecordProperty("cut", std::to_string(cut));
  RecordProperty("opacity_ratio", std::to_string(with));
}

// The visible cells' box decides first: a partition behind the camera or beside the frustum plans
// nothing and counts all its visible cells outside the view; one in view plans each visible cell.
TEST(WorkPlan, PartitionOutsideTheViewPlansNothing) {
  const MeshPartition mesh = Tets(40, [](int c) { return c % 2 ? 0.9 : 0.1; });  // along x = y = z in [0, 41]
  const CellSetup cells = PrepareCells(mesh, StepAtHalf(), false);
  ASSERT_EQ(cells.visible.size(), 20u);
  CameraSpec cam;
  cam.viewUp = {1, 1, 0};  // never parallel to the directions below
  auto plan = [&](std::array<double, 3> eye, std::array<double, 3> focal) {
    cam.position = eye;
    cam.focalPoint = focal;
    return PlanWork(mesh, cells, MakeViewParams(cam, 64, 64, {0, 0, 0}), CountMode::kPoisson, 0);
  };
  const WorkPlan seen = plan({20, 20, 300}, {20, 20, 20});
  EXPECT_EQ(seen.cellsOutsideView, 0u);
  EXPECT_GE(seen.cell.size(), 20u);
  for (const WorkPlan& p : {plan({20, 20, 300}, {20, 20, 600}),     // looking away
                            plan({100, -100, 20}, {100, 600, 20}),  // the mesh to the left
                            plan({400, 20, 300}, {400, 20, 0})}) {  // beside the frustum
    EXPECT_EQ(p.cell.size(), 0u);
    EXPECT_EQ(p.cellsOutsideView, 20u);
  }
}

// Tables that overfill a cell: a tight cluster beside a wide span is searched on a finer grid, and a
// step of 300 equal breakpoints (one cell at any resolution) falls back to the binary search.
TEST(SegmentGrid, OverfullCellsRefineOrFallBack) {
  std::vector<float> cluster;
  for (int i = 0; i < 300; ++i) cluster.push_back(1.0f + float(i) * 1e-4f);
  cluster.push_back(1000.0f);
  std::vector<float> step(300, 2.0f);
  step.insert(step.begin(), 0.0f);
  step.push_back(5.0f);
  for (const std::vector<float>& xs : {cluster, step}) {
    const SegmentGrid g = MakeSegmentGrid(xs);
    const int n = int(xs.size());
    if (&xs == &step) {
      EXPECT_TRUE(g.cells.empty());
    }
    for (int32_t word : g.cells) EXPECT_LE(uint32_t(word) >> 24, 255u);
    device::Breakpoints fast{xs.data(), n, g.cells.data(), int(g.cells.size()), g.lo, g.invH};
    for (float b : xs)
      for (float s : {std::nextafter(b, -INFINITY), b, std::nextafter(b, INFINITY)}) {
        const int64_t up = std::upper_bound(xs.begin(), xs.end(), s) - xs.begin();
        ASSERT_EQ(device::FindSegmentIn(fast, s), int(std::clamp<int64_t>(up - 1, 0, n - 2))) << "s " << s;
      }
  }
  EXPECT_GT(MakeSegmentGrid(cluster).cells.size(), 64u * cluster.size());  // refined
}

TEST(SegmentGrid, GridSearchEqualsBinarySearch) {
  std::mt19937 rng(pbvr::test::TestSeed(3));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    // breakpoints with clusters, steps (repeated x) and a wide span
    std::vector<float> xs;
    float x = float(-10 * u(rng));
    const int n = 2 + int(u(rng) * 300);
    for (int i = 0; i < n; ++i) {
      xs.push_back(x);
      const double r = u(rng);
      x += r < 0.2 ? 0.0f : r < 0.6 ? float(1e-4 * u(rng)) : float(3 * u(rng));
    }
    const SegmentGrid g = MakeSegmentGrid(xs);
    device::Breakpoints fast{xs.data(), n, g.cells.data(), int(g.cells.size()), g.lo, g.invH};
    const device::Breakpoints plain = device::PlainBreakpoints(xs.data(), n);
    std::vector<float> probes = xs;
    for (float b : xs) {  // either side of every breakpoint: where a count could be off by one
      probes.push_back(std::nextafter(b, -INFINITY));
      probes.push_back(std::nextafter(b, INFINITY));
    }
    for (int k = 0; k < 2000; ++k) probes.push_back(float(xs.front() - 1 + (xs.back() - xs.front() + 2) * u(rng)));
    probes.push_back(-INFINITY);
    probes.push_back(INFINITY);
    for (float s : probes) {
      // references: the standard library's bounds on the sorted breakpoints
      const int64_t up = std::upper_bound(xs.begin(), xs.end(), s) - xs.begin();
      const int64_t low = std::lower_bound(xs.begin(), xs.end(), s) - xs.begin();
      const int segment = int(std::clamp<int64_t>(up - 1, 0, n - 2));
      ASSERT_EQ(device::FindSegmentIn(fast, s), segment) << "n " << n << " s " << s;
      ASSERT_EQ(device::FindSegmentIn(plain, s), segment) << "n " << n << " s " << s;
      ASSERT_EQ(device::BreakpointBoundIn(fast, s, 0), low) << "n " << n << " s " << s;
      ASSERT_EQ(device::BreakpointBoundIn(fast, s, 1), up) << "n " << n << " s " << s;
    }
    EXPECT_EQ(device::FindSegmentIn(fast, std::nanf("")), device::FindSegmentIn(plain, std::nanf("")));
  }
}

// White transfer function over [0, 1] with `knots` + 1 opacity points, each zero with probability
// `zero` (zero stretches, steps included), else uniform.
TransferFunction RandomTransferFunction(std::mt19937& rng, int knots, double zero) {
  std::uniform_real_distribution<double> u(0, 1);
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  for (int k = 0; k <= knots; ++k)
    spec.points.insert(spec.points.end(), {double(k) / knots, u(rng) < zero ? 0.0 : u(rng), 0.5, 0});
  return TransferFunction(spec, 0, 1);
}

// The cheap culling test never culls a range the exact supremum calls visible, and culls ranges
// that miss the support.
TEST(TransferSupport, RangeCheckIsConservativeAndTight) {
  std::mt19937 rng(pbvr::test::TestSeed(11));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 40; ++trial) {
    const TransferFunction tf = RandomTransferFunction(rng, 8, 0.5);
    int culledByCheck = 0, culledExactly = 0;
    for (int k = 0; k < 2000; ++k) {
      double a = 1.4 * u(rng) - 0.2, b = a + (u(rng) < 0.5 ? 0.0 : 0.3 * u(rng));
      const bool exact = tf.MaxTau(a, b) > 0, check = tf.MayBeVisible(float(a), float(b));
      if (exact) {
        ASSERT_TRUE(check) << "culled a visible range [" << a << ", " << b << "] in trial " << trial;
      }
      culledByCheck += !check;
      culledExactly += !exact;
    }
    EXPECT_GE(culledByCheck, culledExactly * 9 / 10) << "the range check culls far less than it could";
  }
}

// MinTau (which lets subdivided children share their parent's tau_max) against dense sampling.
TEST(TransferSupport, MinTauIsTheMinimumOverTheRange) {
  std::mt19937 rng(pbvr::test::TestSeed(12));  // $PBVR_TEST_SEED
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const TransferFunction tf = RandomTransferFunction(rng, 6, 0.3);
    for (int k = 0; k < 200; ++k) {
      const double a = 1.2 * u(rng) - 0.1, b = a + 0.4 * u(rng);
      double sampled = INFINITY;
      for (int i = 0; i <= 4000; ++i) sampled = std::min(sampled, tf.Tau(a + (b - a) * i / 4000.0));
      for (int i = 0; i <= 6; ++i)
        if (i / 6.0 >= a && i / 6.0 <= b) sampled = std::min(sampled, tf.Tau(i / 6.0));
      const double m = tf.MinTau(a, b);
      EXPECT_LE(m, sampled + 1e-9) << "[" << a << ", " << b << "]";
      EXPECT_GE(m, sampled - 0.01) << "[" << a << ", " << b << "]";  // sampling misses dips by slope x 1e-4
      if (m > 0) {
        EXPECT_TRUE(tf.MayBeVisible(float(a), float(b)));
      }
    }
  }
}

}  // namespace
}  // namespace pbvr
