// Near-eye refinement (node/device/NearRefinement.h): the children partition their parent exactly
// (volume and the count integral of a linear field, computed by the independent closed form and
// quadrature of node/model/CountIntegral.h), their codes are distinct, and the view's refinement
// keeps only the children in front of the near plane and on screen.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "node/device/NearRefinement.h"
#include "node/model/CellSetup.h"
#include "node/model/CountIntegral.h"
#include "node/scene/Camera.h"
#include "tests/StatTest.h"

namespace pbvr {
namespace {

TransferFunction RampTf() {
  TransferFunctionSpec spec;
  spec.rgbPoints = {0, 1, 1, 1, 1, 1, 1, 1};
  spec.points = {0, 0.1, 0.5, 0, 1, 0.9, 0.5, 0};
  spec.unitDistance = 1.0;
  return TransferFunction(spec, 0.0, 1.0);
}

struct Cell {
  uint8_t kind;
  std::vector<float> v, s;
};

// A distorted cell of each kind with a field in (0, 1).
std::vector<Cell> Cells() {
  const float tet[12] = {0, 0, 0, 1.2f, 0.1f, 0, 0.2f, 0.9f, 0.1f, 0.1f, 0.2f, 1.1f};
  const float hex[24] = {0, 0, 0, 1, 0, 0.1f, 1.1f, 1, 0, 0, 0.9f, 0.05f,
                         0.1f, 0, 1, 1, 0.1f, 1.2f, 1, 1, 1, 0, 1.1f, 0.9f};
  const float wedge[18] = {0, 0, 0, 1, 0, 0.1f, 0, 1, 0, 0, 0.1f, 1, 1.1f, 0, 1, 0.1f, 0.9f, 1.2f};
  std::vector<Cell> out;
  out.push_back({uint8_t(kTetra), std::vector<float>(tet, tet + 12), {0.1f, 0.8f, 0.3f, 0.6f}});
  out.push_back({uint8_t(kHexahedron), std::vector<float>(hex, hex + 24), {0.1f, 0.9f, 0.4f, 0.2f, 0.7f, 0.3f, 0.95f, 0.5f}});
  out.push_back({uint8_t(kWedge), std::vector<float>(wedge, wedge + 18), {0.2f, 0.8f, 0.5f, 0.1f, 0.9f, 0.6f}});
  return out;
}

TEST(NearRefinement, ChildrenPartitionTheCellExactly) {
  const TransferFunction tf = RampTf();
  for (const Cell& c : Cells()) {
    const int n = NodesOf(c.kind);
    const double parent = IntegrateTauOverCell(tf, c.kind, c.v.data(), c.s.data(), 0.0);
    const double parentVolume = IntegrateTauOverCell(tf, c.kind, c.v.data(), nullptr, 0.5);  // cell data: tau const
    double sum = 0, volume = 0;
    for (int d = 0; d < 8; ++d) {
      float cv[24], cs[8];
      NearChild(c.kind, c.v.data(), c.s.data(), d, cv, cs);
      sum += IntegrateTauOverCell(tf, c.kind, cv, cs, 0.0);
      volume += IntegrateTauOverCell(tf, c.kind, cv, nullptr, 0.5);
      (void)n;
    }
    EXPECT_NEAR(sum / parent, 1.0, 1e-4) << "kind " << int(c.kind);
    EXPECT_NEAR(volume / parentVolume, 1.0, 1e-5) << "kind " << int(c.kind);
  }
}

TEST(NearRefinement, ChildCodesAreDistinctAndFit16Bits) {
  std::set<uint32_t> codes;
  uint64_t count = 0;
  for (int level = 1; level <= kMaxNearLevels; ++level)
    for (uint32_t i = 0; i < (1u << (3 * level)); ++i) {
      const uint32_t code = NearChildCode(level, i);
      EXPECT_GT(code, 0u);
      EXPECT_LT(code, 1u << 16);
      codes.insert(code);
      ++count;
    }
  EXPECT_EQ(codes.size(), count);
}

// One big tet around the eye: it is refined, only children in front of the near plane and on
// screen are kept, each keyed by the parent's id and its own code.
TEST(NearRefinement, EyeInsideACellKeepsWhatIsInFront) {
  MeshPartition mesh;
  mesh.points = {-10, -10, -10, 10, -10, -10, 0, 10, -10, 0, 0, 10};
  mesh.connectivity = {0, 1, 2, 3};
  mesh.offsets = {0, 4};
  mesh.kinds = {uint8_t(kTetra)};
  mesh.globalCellIds = {7};
  mesh.scalars = {0.5f, 0.5f, 0.5f, 0.5f};
  mesh.bounds = {-10, 10, -10, 10, -10, 10};
  mesh.scalarRange = {0.5, 0.5};
  const TransferFunction tf = RampTf();
  const CellSetup cells = PrepareCells(mesh, tf, false);
  ASSERT_EQ(cells.visible.size(), 1u);
  CameraSpec cam;
  cam.position = {0, -1, -5};
  cam.focalPoint = {0, -1, -9};
  const device::ViewParams view = MakeViewParams(cam, 64, 64, {0, 0, 0}, mesh.bounds);
  const NearRefinement r = RefineNearCells(mesh, cells, view);
  ASSERT_FALSE(r.overflow);
  ASSERT_EQ(r.parents, 1u);
  EXPECT_EQ(r.refined[0], 1);
  ASSERT_GT(r.mesh.CellCount(), 0);
  std::set<uint64_t> ids;
  double inFront = 0;
  for (int64_t c = 0; c < r.mesh.CellCount(); ++c) {
    const uint64_t id = r.mesh.globalCellIds[size_t(c)];
    EXPECT_EQ(id & ((uint64_t(1) << 40) - 1), 7u);
    EXPECT_NE(id >> 40, 0u);
    ids.insert(id);
    float v[24], wMax, zMax;
    r.mesh.CellPoints(c, v);
    EXPECT_EQ(ClippedCellViewBound(view, v, 4, &wMax, &zMax), 1) << "child " << c << " should have been dropped";
    inFront += std::fabs(device::TetraAbsDetJ(v)) / 6.0;
  }
  EXPECT_EQ(ids.size(), size_t(r.mesh.CellCount()));
  // The kept children lie in the parent and miss at least the half behind the eye.
  const double parentVolume = device::TetraAbsDetJ(mesh.points.data()) / 6.0;
  EXPECT_LT(inFront, 0.75 * parentVolume);
}

// The near plane crossing: a cell entirely behind it is dropped, one crossing it is kept with its
// bound taken at the near plane.
TEST(NearRefinement, ClippedBoundAtTheNearPlane) {
  CameraSpec cam;
  cam.position = {0, 0, 0};
  cam.focalPoint = {0, 0, -1};
  const device::ViewParams view = MakeViewParams(cam, 32, 32, {0, 0, 0}, {-1, 1, -1, 1, -1, 1});
  const float behind[12] = {0, 0, 1, 1, 0, 1, 0, 1, 1, 0, 0, 2};
  float wMax, zMax;
  EXPECT_EQ(ClippedCellViewBound(view, behind, 4, &wMax, &zMax), 0);
  const float crossing[12] = {0, 0, 0.5f, 0.1f, 0, -0.5f, 0, 0.1f, -0.5f, -0.1f, -0.1f, -0.5f};
  ASSERT_EQ(ClippedCellViewBound(view, crossing, 4, &wMax, &zMax), 1);
  EXPECT_FLOAT_EQ(zMax, 0.5f);
  EXPECT_GT(wMax, 0.5f / (view.nearZ * view.nearZ * view.nearZ) * 0.99f);
  // Off to the side, in front: off screen.
  const float aside[12] = {50, 0, -1, 51, 0, -1, 50, 1, -1, 50, 0, -2};
  EXPECT_EQ(ClippedCellViewBound(view, aside, 4, &wMax, &zMax), 0);
}

// Whether RefineNearCells should replace cell c: on screen in front of the near plane with a
// wasteful bound and enough candidates, or dropped (nothing in front on screen, a vertex behind).
bool ShouldRefine(const MeshPartition& mesh, const CellSetup& cells, const device::ViewParams& v, uint32_t c) {
  float p[24], wMax, zMax;
  const int n = mesh.CellPoints(c, p);
  if (ClippedCellViewBound(v, p, n, &wMax, &zMax))
    return double(v.pixelScale) * v.pixelScale * wMax * cells.majorant[c] >= kNearMinCandidates &&
           double(wMax) * zMax * zMax > kNearWaste;
  bool behind = false;
  for (int k = 0; k < n; ++k) behind = behind || !device::ProjectPoint(&v, &p[3 * k]).valid;
  return behind;
}

// The box early out (NoCellNearTheEye) never hides a cell the per-cell test would refine:
// wherever it says none for the whole box, every visible cell on screen passes the waste test
// (wMax zMax^2 <= 8), for random tet clouds and eyes from inside the box to far away; it does say
// none for most views from outside, while views close to the box have cells it must leave to the
// per-cell test. RefineNearCells, which also skips runs of kVisibleChunk cells by their boxes,
// refines exactly the cells a direct test of every cell picks (and drops those behind the eye).
TEST(NearRefinement, BoxTestNeverHidesAWastefulCell) {
  std::mt19937 rng(test::TestSeed(20261221));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const TransferFunction tf = RampTf();
  int skipped = 0, farViews = 0, wastefulSeen = 0, refinedViews = 0, mixedViews = 0;
  for (int trial = 0; trial < 60; ++trial) {
    MeshPartition mesh;
    float size[3] = {0.5f + 2 * u(rng), 0.5f + 2 * u(rng), 0.5f + 2 * u(rng)};
    if (trial % 2) size[trial % 3] *= 6;  // a slab: an eye near one end leaves runs at the other far
    for (int c = 0; c < 700; ++c) {  // 3 runs of kVisibleChunk
      const float base[3] = {size[0] * u(rng), size[1] * u(rng), size[2] * u(rng)};
      const float h = 0.02f + 1.5f * std::pow(u(rng), 3.0f);  // a few cells as large as the box
      for (int k = 0; k < 4; ++k) {
        for (int d = 0; d < 3; ++d) mesh.points.push_back(base[d] + (k == d + 1 ? h : 0.3f * h * u(rng)));
        mesh.scalars.push_back(0.2f + 0.6f * u(rng));
        mesh.connectivity.push_back(4 * c + k);
      }
      mesh.offsets.push_back(4 * (c + 1));
      mesh.kinds.push_back(uint8_t(kTetra));
      mesh.globalCellIds.push_back(uint64_t(c));
    }
    mesh.bounds = {0, size[0], 0, size[1], 0, size[2]};
    mesh.scalarRange = {0, 1};
    const CellSetup cells = PrepareCells(mesh, tf, false);
    ASSERT_FALSE(cells.visible.empty());
    const double centre[3] = {0.5 * size[0], 0.5 * size[1], 0.5 * size[2]};
    for (int view = 0; view < 8; ++view) {
      // Eye 0.25 .. 50 units from the centre (inside the box to far away), in a random direction,
      // looking at the centre.
      const double dist = 0.25 * std::pow(200.0, view / 7.0);
      double dir[3], len = 0;
      for (double& d : dir) d = 2 * u(rng) - 1, len += d * d;
      CameraSpec cam;
      for (int d = 0; d < 3; ++d) {
        cam.position[d] = centre[d] + dist * dir[d] / std::sqrt(len);
        cam.focalPoint[d] = centre[d];
      }
      const device::ViewParams v = MakeViewParams(cam, 128, 128, {0, 0, 0}, mesh.bounds);
      const bool none = NoCellNearTheEye(v, cells.visibleBounds);
      bool anyWasteful = false;
      for (const uint32_t c : cells.visible) {
        float p[24], wMax, zMax;
        mesh.CellPoints(c, p);
        if (!ClippedCellViewBound(v, p, 4, &wMax, &zMax)) continue;
        const double waste = double(wMax) * zMax * zMax;
        anyWasteful = anyWasteful || waste > kNearWaste;
        if (none) ASSERT_LE(waste, kNearWaste) << "trial " << trial << " view " << view << " cell " << c;
      }
      int far = 0;
      for (const auto& box : cells.visibleChunkBounds) far += NoCellNearTheEye(v, box);
      mixedViews += far > 0 && far < int(cells.visibleChunkBounds.size());
      // Every cell tested directly against RefineNearCells' choice.
      const NearRefinement r = RefineNearCells(mesh, cells, v);
      if (!r.overflow) {
        for (const uint32_t c : cells.visible)
          ASSERT_EQ(r.refined[c] != 0, ShouldRefine(mesh, cells, v, c)) << "trial " << trial << " view " << view
                                                                        << " cell " << c;
        refinedViews += r.parents > 0;
      }
      skipped += none;
      farViews += dist > 10.0;
      wastefulSeen += anyWasteful;
    }
  }
  std::printf("[ box test ] %d of 480 views skipped the per-cell test (%d from farther than 10 units); %d had "
              "wasteful cells, %d refined some, %d skipped some runs only\n", skipped, farViews, wastefulSeen,
              refinedViews, mixedViews);
  EXPECT_GE(skipped, farViews / 2) << "the box test should take most views from far outside";
  EXPECT_GT(wastefulSeen, 0) << "no view was close enough to test the other side";
  EXPECT_GT(refinedViews, 0) << "no view refined a cell";
  EXPECT_GT(mixedViews, 0) << "no view skipped some runs of cells and tested others";
}

// Two clusters of kVisibleChunk cells each, 50 units apart on each axis (so that they are
// consecutive in Morton order), the eye just outside the first: the
// far cluster's run is skipped by its box, the near one's is tested cell by cell and refined where
// a direct test of each cell says so (a run tested against another run's box would miss them).
TEST(NearRefinement, RunFarFromTheEyeIsSkippedNearOneRefined) {
  MeshPartition mesh;
  std::mt19937 rng(test::TestSeed(7));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int c = 0; c < 2 * int(kVisibleChunk); ++c) {
    const bool near = c < int(kVisibleChunk);
    const float h = near ? 2.0f + 2.0f * u(rng) : 0.1f;  // near cells span several of their distances
    const float far = near ? 0.0f : 50.0f;
    const float base[3] = {far + 2 * u(rng), far + 2 * u(rng), far + 2 * u(rng)};
    for (int k = 0; k < 4; ++k) {
      for (int d = 0; d < 3; ++d) mesh.points.push_back(base[d] + (k == d + 1 ? h : 0.2f * h * u(rng)));
      mesh.scalars.push_back(0.5f);
      mesh.connectivity.push_back(4 * c + k);
    }
    mesh.offsets.push_back(4 * (c + 1));
    mesh.kinds.push_back(uint8_t(kTetra));
    mesh.globalCellIds.push_back(uint64_t(c));
  }
  mesh.bounds = {0, 54, 0, 54, 0, 54};
  mesh.scalarRange = {0.5, 0.5};
  const CellSetup cells = PrepareCells(mesh, RampTf(), false);
  ASSERT_EQ(cells.visible.size(), 2 * kVisibleChunk);
  ASSERT_EQ(cells.visibleChunkBounds.size(), 2u);
  CameraSpec cam;
  cam.position = {-0.1, -0.1, -0.1};
  cam.focalPoint = {10, 10, 10};
  cam.viewAngle = 120;
  const device::ViewParams v = MakeViewParams(cam, 256, 256, {0, 0, 0}, mesh.bounds);
  int nearRun = -1;
  for (int k = 0; k < 2; ++k)
    if (cells.visibleChunkBounds[size_t(k)][1] < 10 && cells.visibleChunkBounds[size_t(1 - k)][0] > 40) nearRun = k;
  ASSERT_GE(nearRun, 0);
  EXPECT_FALSE(NoCellNearTheEye(v, cells.visibleChunkBounds[size_t(nearRun)]));
  EXPECT_TRUE(NoCellNearTheEye(v, cells.visibleChunkBounds[size_t(1 - nearRun)]));
  const NearRefinement r = RefineNearCells(mesh, cells, v);
  ASSERT_FALSE(r.overflow);
  int expected = 0;
  for (const uint32_t c : cells.visible) {
    const bool should = ShouldRefine(mesh, cells, v, c);
    expected += should;
    EXPECT_EQ(r.refined[c] != 0, should) << "cell " << c;
  }
  EXPECT_GT(expected, 0) << "the near cluster should have cells to refine";
}

}  // namespace
}  // namespace pbvr
