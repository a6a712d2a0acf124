// Near-eye refinement (node/device/NearRefinement.h): the children partition their parent exactly
// (volume and the count integral of a linear field, computed by the independent closed form and
// quadrature of node/model/CountIntegral.h), their codes are distinct, and the view's refinement
// keeps only the children in front of the near plane and on screen.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "node/device/NearRefinement.h"
#include "node/model/CellSetup.h"
#include "node/model/CountIntegral.h"
#include "node/scene/Camera.h"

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

}  // namespace
}  // namespace pbvr
