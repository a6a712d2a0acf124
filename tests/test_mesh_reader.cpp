// ReadMesh / DescribeMesh: formats, cell-type mapping, field selection and every kind of bad input.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include <vtkCellData.h>
#include <vtkCellValidator.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkShortArray.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGridWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "pbvr/Error.hpp"
#include "node/mesh/MeshReader.h"
#include "tests/TestMeshes.h"

namespace pbvr {
namespace {

using test::Box;
using test::CubeSplit;
using Vec3 = std::array<double, 3>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string TempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string tag = std::string(info->test_suite_name()) + "-" + info->name();
  for (char& c : tag)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return test::MakeTempDir(tag);
}

Vec3 World(const MeshPartition& m, int64_t p) {
  return {m.origin[0] + m.points[3 * p], m.origin[1] + m.points[3 * p + 1], m.origin[2] + m.points[3 * p + 2]};
}

double Det(const Vec3& a, const Vec3& b, const Vec3& c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// Signed volume by the divergence theorem over VTK's outward-oriented faces (planar faces).
double CellVolume(const MeshPartition& m, int64_t c) {
  static const std::vector<std::vector<int>> kTetFaces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  static const std::vector<std::vector<int>> kHexFaces = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                                          {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}};
  static const std::vector<std::vector<int>> kWedgeFaces = {{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}};
  const auto& faces = m.kinds[c] == kTetra ? kTetFaces : m.kinds[c] == kWedge ? kWedgeFaces : kHexFaces;
  const int32_t* ids = &m.connectivity[m.offsets[c]];
  auto P = [&](int n) {  // relative coordinates: volume is translation invariant
    const float* x = &m.points[3 * static_cast<int64_t>(ids[n])];
    return Vec3{x[0], x[1], x[2]};
  };
  double v = 0;
  for (const auto& f : faces)
    for (size_t i = 1; i + 1 < f.size(); ++i) v += Det(P(f[0]), P(f[i]), P(f[i + 1]));
  return v / 6;
}

double TotalVolume(const MeshPartition& m) {
  double v = 0;
  for (int64_t c = 0; c < m.CellCount(); ++c) v += CellVolume(m, c);
  return v;
}

int64_t CountKind(const MeshPartition& m, CellKind k) { return std::count(m.kinds.begin(), m.kinds.end(), k); }

// Checks the structural invariants every partition must satisfy.
void ExpectConsistent(const MeshPartition& m) {
  ASSERT_EQ(m.offsets.size(), m.kinds.size() + 1);
  ASSERT_EQ(m.globalCellIds.size(), m.kinds.size());
  ASSERT_EQ(m.offsets.back(), static_cast<int64_t>(m.connectivity.size()));
  for (int64_t c = 0; c < m.CellCount(); ++c) {
    ASSERT_EQ(m.offsets[c + 1] - m.offsets[c], NodesOf(m.kinds[c])) << "cell " << c;
  }
  // Global ids are unique (file-order index; children of subdivided cells in the top byte).
  std::vector<uint64_t> ids = m.globalCellIds;
  std::sort(ids.begin(), ids.end());
  ASSERT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end()) << "duplicate global cell id";
  for (int32_t id : m.connectivity) ASSERT_TRUE(id >= 0 && id < m.PointCount());
  ASSERT_EQ(static_cast<int64_t>(m.scalars.size()), m.cellScalars ? m.CellCount() : m.PointCount());
}

// Every point's scalar equals a + grad . x (the linear test field).
void ExpectLinearField(const MeshPartition& m, double a, const Vec3& g, double tol = 1e-4) {
  ASSERT_FALSE(m.cellScalars);
  for (int64_t p = 0; p < m.PointCount(); ++p) {
    const Vec3 x = World(m, p);
    ASSERT_NEAR(m.scalars[p], a + g[0] * x[0] + g[1] * x[1] + g[2] * x[2], tol) << "point " << p;
  }
}

// Expects `f` to throw E whose message contains every string in `parts`.
template <typename E>
void ExpectThrows(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no exception";
  } catch (const E& e) {
    for (const std::string& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << "\n  lacks: " << p;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

// A grid of explicit points and cells.
vtkSmartPointer<vtkUnstructuredGrid> MakeGrid(const std::vector<Vec3>& pts,
                                              const std::vector<std::pair<int, std::vector<vtkIdType>>>& cells) {
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> points;
  for (const Vec3& p : pts) points->InsertNextPoint(p.data());
  grid->SetPoints(points);
  for (const auto& [type, ids] : cells) grid->InsertNextCell(type, static_cast<vtkIdType>(ids.size()), ids.data());
  return grid;
}

void AddPointField(vtkUnstructuredGrid* grid, const std::string& name, const std::function<double(const Vec3&)>& f) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name.c_str());
  a->SetNumberOfTuples(grid->GetNumberOfPoints());
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
    Vec3 x;
    grid->GetPoint(p, x.data());
    a->SetValue(p, f(x));
  }
  grid->GetPointData()->AddArray(a);
}

void AddCellField(vtkUnstructuredGrid* grid, const std::string& name, const std::vector<double>& v) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name.c_str());
  for (double x : v) a->InsertNextValue(x);
  grid->GetCellData()->AddArray(a);
}

std::string WriteTo(vtkUnstructuredGrid* grid, const std::string& dir, const std::string& file) {
  const std::string path = dir + "/" + file;
  test::WriteMesh(grid, path);
  return path;
}

MeshPartition ReadQuiet(const std::string& path, const FieldRequest& f) {
  testing::internal::CaptureStderr();
  try {
    MeshPartition m = ReadMesh(path, f);
    testing::internal::GetCapturedStderr();
    return m;
  } catch (...) {
    testing::internal::GetCapturedStderr();
    throw;
  }
}

// ---------------------------------------------------------------------------------------------
// Generated meshes are valid VTK cells (guards the test generator itself).

TEST(MeshReaderTestMeshes, BoxMeshesAreValidVtkCells) {
  for (CubeSplit split : {CubeSplit::kHex, CubeSplit::kFiveTets, CubeSplit::kSixTets, CubeSplit::kTwoWedges,
                          CubeSplit::kSixPyramids}) {
    auto grid = test::MakeBoxMesh(Box{{0, 0, 0}, {2, 1, 1}}, 2, 2, 2, split);
    vtkNew<vtkCellValidator> validator;
    validator->SetInputData(grid);
    validator->Update();
    vtkDataArray* state = validator->GetOutput()->GetCellData()->GetArray("ValidityState");
    ASSERT_NE(state, nullptr);
    for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c)
      EXPECT_EQ(state->GetTuple1(c), 0) << "split " << static_cast<int>(split) << " cell " << c;
  }
}

// ---------------------------------------------------------------------------------------------
// Round trips through every format and every cube split.

struct SplitCase {
  CubeSplit split;
  CellKind kind;
  int cellsPerCube;
};

const std::vector<SplitCase> kSplits = {{CubeSplit::kHex, kHexahedron, 1},
                                        {CubeSplit::kFiveTets, kTetra, 5},
                                        {CubeSplit::kSixTets, kTetra, 6},
                                        {CubeSplit::kTwoWedges, kWedge, 2},
                                        {CubeSplit::kSixPyramids, kHexahedron, 6}};

class MeshReaderRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(MeshReaderRoundTrip, EverySplitKeepsCellsVolumeAndField) {
  const std::string ext = GetParam();
  const std::string dir = TempDir();
  const Box box{{-1, 2, 10}, {2, 3, 12}};
  const Vec3 grad{0.5, -2, 3};
  for (const SplitCase& sc : kSplits) {
    SCOPED_TRACE("split " + std::to_string(static_cast<int>(sc.split)) + " " + ext);
    auto grid = test::MakeBoxMesh(box, 3, 2, 2, sc.split);
    test::AddLinearPointField(grid, "T", 1.5, grad);
    const std::string path = dir + "/box" + std::to_string(static_cast<int>(sc.split)) + ext;
    if (ext == ".pvtu") test::WritePvtu(grid, path, 3);
    else test::WriteMesh(grid, path);
    const MeshPartition m = ReadQuiet(path, {"T", ""});
    ExpectConsistent(m);
    EXPECT_EQ(m.CellCount(), 12 * sc.cellsPerCube);
    EXPECT_EQ(CountKind(m, sc.kind), m.CellCount());
    if (ext == ".vtu" || ext == ".vtk") {
      EXPECT_EQ(m.PointCount(), grid->GetNumberOfPoints());
    }
    EXPECT_TRUE(m.skippedCellTypes.empty());
    ExpectLinearField(m, 1.5, grad);
    for (int64_t c = 0; c < m.CellCount(); ++c) ASSERT_GT(CellVolume(m, c), 0) << "cell " << c;
    EXPECT_NEAR(TotalVolume(m), 3 * 1 * 2, 1e-4);
    for (int d = 0; d < 3; ++d) {
      EXPECT_DOUBLE_EQ(m.bounds[2 * d], box.lo[d]);
      EXPECT_DOUBLE_EQ(m.bounds[2 * d + 1], box.hi[d]);
      EXPECT_DOUBLE_EQ(m.origin[d], 0.5 * (box.lo[d] + box.hi[d]));
    }
    const double lo = 1.5 + 0.5 * -1 - 2 * 3 + 3 * 10, hi = 1.5 + 0.5 * 2 - 2 * 2 + 3 * 12;
    EXPECT_NEAR(m.scalarRange[0], lo, 1e-9);
    EXPECT_NEAR(m.scalarRange[1], hi, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(MeshFormats, MeshReaderRoundTrip, ::testing::Values(".vtu", ".vtk", ".exo", ".pvtu"),
                         [](const auto& info) { return info.param.substr(1); });

TEST(MeshReader, CellDataRoundTripsInEveryFormat) {
  const std::string dir = TempDir();
  auto grid = test::MakeBoxMesh(Box{}, 2, 2, 1, CubeSplit::kHex);
  std::vector<double> p = {10, 20, 30, 40};
  AddCellField(grid, "P", p);
  for (const std::string ext : {".vtu", ".vtk", ".exo", ".pvtu"}) {
    SCOPED_TRACE(ext);
    const std::string path = dir + "/cells" + ext;
    if (ext == ".pvtu") test::WritePvtu(grid, path, 2);
    else test::WriteMesh(grid, path);
    const MeshPartition m = ReadQuiet(path, {"P", ""});
    ExpectConsistent(m);
    ASSERT_TRUE(m.cellScalars);
    ASSERT_EQ(m.scalars.size(), 4u);
    std::vector<double> got(m.scalars.begin(), m.scalars.end());
    std::sort(got.begin(), got.end());  // Exodus may reorder cells
    EXPECT_EQ(got, p);
    EXPECT_EQ(m.scalarRange[0], 10);
    EXPECT_EQ(m.scalarRange[1], 40);
  }
}

TEST(MeshReader, PointDataIsPreferredOverCellDataOfTheSameName) {
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kSixTets);
  test::AddLinearPointField(grid, "X", 0, {1, 0, 0});
  AddCellField(grid, "X", {7, 7, 7, 7, 7, 7});
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "m.vtu"), {"X", ""});
  EXPECT_FALSE(m.cellScalars);
  ExpectLinearField(m, 0, {1, 0, 0});
}

TEST(MeshReader, OnlyTheRequestedArrayIsNeeded) {
  // Other arrays may be broken (wrong type, NaN); only the requested one is validated.
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
  test::AddLinearPointField(grid, "good", 1, {0, 0, 1});
  AddPointField(grid, "bad", [](const Vec3&) { return kNaN; });
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "m.vtu"), {"good", ""});
  ExpectLinearField(m, 1, {0, 0, 1});
}

// ---------------------------------------------------------------------------------------------
// Cell-type mapping.

const std::vector<Vec3> kUnitHex = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

TEST(MeshReaderCells, VoxelBecomesHexInVtkHexOrder) {
  // Voxel order: x fastest, then y, then z.
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  auto grid = MakeGrid(pts, {{VTK_VOXEL, {0, 1, 2, 3, 4, 5, 6, 7}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "voxel.vtu"), {"f", ""});
  ASSERT_EQ(m.CellCount(), 1);
  EXPECT_EQ(m.kinds[0], kHexahedron);
  for (int n = 0; n < 8; ++n) {
    const Vec3 x = World(m, m.connectivity[n]);
    EXPECT_EQ(x, kUnitHex[n]) << "node " << n;
  }
  EXPECT_NEAR(CellVolume(m, 0), 1, 1e-6);
}

TEST(MeshReaderCells, PyramidBecomesHexWithCollapsedTop) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0}, {1, 1, 3}};
  auto grid = MakeGrid(pts, {{VTK_PYRAMID, {0, 1, 2, 3, 4}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[2]; });
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "pyr.vtu"), {"f", ""});
  ASSERT_EQ(m.CellCount(), 1);
  EXPECT_EQ(m.kinds[0], kHexahedron);
  EXPECT_EQ(m.connectivity, (std::vector<int32_t>{0, 1, 2, 3, 4, 4, 4, 4}));
  EXPECT_NEAR(CellVolume(m, 0), 4.0 * 3 / 3, 1e-5);
}

TEST(MeshReaderCells, WedgeKeepsVtkOrder) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {0, 1, 1}, {1, 0, 1}};
  auto grid = MakeGrid(pts, {{VTK_WEDGE, {0, 1, 2, 3, 4, 5}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[1]; });
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "wedge.vtu"), {"f", ""});
  ASSERT_EQ(m.CellCount(), 1);
  EXPECT_EQ(m.kinds[0], kWedge);
  EXPECT_EQ(m.connectivity, (std::vector<int32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_NEAR(CellVolume(m, 0), 0.5, 1e-6);
}

// A straight-edged quadratic tet: VTK order corners 0-3, then mid-edges (01)(12)(02)(03)(13)(23).
vtkSmartPointer<vtkUnstructuredGrid> QuadraticTet() {
  std::vector<Vec3> p = {{0.1, 0, 0}, {2, 0.2, 0}, {0.3, 1.5, 0.1}, {0.2, 0.4, 1.7}};
  const int edges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};
  for (const auto& e : edges)
    p.push_back({0.5 * (p[e[0]][0] + p[e[1]][0]), 0.5 * (p[e[0]][1] + p[e[1]][1]), 0.5 * (p[e[0]][2] + p[e[1]][2])});
  return MakeGrid(p, {{VTK_QUADRATIC_TETRA, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}}});
}

TEST(MeshReaderCells, QuadraticTetBecomesEightTetsPreservingVolume) {
  auto grid = QuadraticTet();
  AddPointField(grid, "f", [](const Vec3& x) { return 2 * x[0] - x[2]; });
  AddCellField(grid, "c", {42});
  const std::string path = WriteTo(grid, TempDir(), "tet10.vtu");
  const MeshPartition m = ReadMesh(path, {"f", ""});
  ExpectConsistent(m);
  ASSERT_EQ(m.CellCount(), 8);
  EXPECT_EQ(CountKind(m, kTetra), 8);
  EXPECT_EQ(m.PointCount(), 10);
  const Vec3 a{1.9, 0.2, 0}, b{0.2, 1.5, 0.1}, c{0.1, 0.4, 1.7};
  const double parent = Det(a, b, c) / 6;
  ASSERT_GT(parent, 0);
  for (int64_t i = 0; i < 8; ++i) EXPECT_NEAR(CellVolume(m, i), parent / 8, 1e-6) << "child " << i;
  EXPECT_NEAR(TotalVolume(m), parent, 1e-6);
  std::set<int32_t> used(m.connectivity.begin(), m.connectivity.end());
  EXPECT_EQ(used.size(), 10u);  // every node is used, none invented
  ExpectLinearField(m, 0, {2, 0, -1});
  const MeshPartition cells = ReadMesh(path, {"c", ""});
  ASSERT_TRUE(cells.cellScalars);
  EXPECT_EQ(cells.scalars, std::vector<float>(8, 42.0f));
}

// A sheared 20-node hexahedron (affine image of the unit cube), VTK node order.
vtkSmartPointer<vtkUnstructuredGrid> QuadraticHex(int type) {
  auto map = [](double r, double s, double t) { return Vec3{1 + 2 * r + 0.5 * s, 3 * s + 0.25 * t, 1.5 * t + 0.2 * r}; };
  const double pc[27][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1},
                            {0, 1, 1}, {.5, 0, 0}, {1, .5, 0}, {.5, 1, 0}, {0, .5, 0}, {.5, 0, 1}, {1, .5, 1},
                            {.5, 1, 1}, {0, .5, 1}, {0, 0, .5}, {1, 0, .5}, {1, 1, .5}, {0, 1, .5},
                            // triquadratic: faces x=0, x=1, y=0, y=1, z=0, z=1, then centre
                            {0, .5, .5}, {1, .5, .5}, {.5, 0, .5}, {.5, 1, .5}, {.5, .5, 0}, {.5, .5, 1}, {.5, .5, .5}};
  const int n = type == VTK_QUADRATIC_HEXAHEDRON ? 20 : 27;
  std::vector<Vec3> pts;
  std::vector<vtkIdType> ids;
  for (int i = 0; i < n; ++i) {
    pts.push_back(map(pc[i][0], pc[i][1], pc[i][2]));
    ids.push_back(i);
  }
  return MakeGrid(pts, {{type, ids}});
}

double Quadratic(const Vec3& x) { return x[0] * x[0] - 2 * x[1] * x[2] + x[2]; }

TEST(MeshReaderCells, QuadraticHexBecomesEightHexesWithSerendipityPoints) {
  auto grid = QuadraticHex(VTK_QUADRATIC_HEXAHEDRON);
  AddPointField(grid, "q", Quadratic);
  AddCellField(grid, "c", {-3});
  const std::string path = WriteTo(grid, TempDir(), "hex20.vtu");
  const MeshPartition m = ReadMesh(path, {"q", ""});
  ExpectConsistent(m);
  ASSERT_EQ(m.CellCount(), 8);
  EXPECT_EQ(CountKind(m, kHexahedron), 8);
  EXPECT_EQ(m.PointCount(), 27);  // 20 nodes + 6 face centres + body centre
  const double det = 2 * (3 * 1.5) - 0.5 * (-0.25 * 0.2);  // of the affine map [[2,.5,0],[0,3,.25],[.2,0,1.5]]
  for (int64_t i = 0; i < 8; ++i) EXPECT_NEAR(CellVolume(m, i), det / 8, 1e-5) << "child " << i;
  EXPECT_NEAR(TotalVolume(m), det, 1e-5);
  // Serendipity shape functions reproduce quadratics: new points carry the exact field.
  for (int64_t p = 0; p < m.PointCount(); ++p) EXPECT_NEAR(m.scalars[p], Quadratic(World(m, p)), 1e-4) << "point " << p;
  const Vec3 centre = World(m, m.connectivity[6]);  // child 0's far corner is the body centre
  EXPECT_NEAR(centre[0], 1 + 1 + 0.25, 1e-6);
  EXPECT_NEAR(centre[1], 1.5 + 0.125, 1e-6);
  EXPECT_NEAR(centre[2], 0.75 + 0.1, 1e-6);
  const MeshPartition cells = ReadMesh(path, {"c", ""});
  EXPECT_EQ(cells.scalars, std::vector<float>(8, -3.0f));
}

TEST(MeshReaderCells, TriQuadraticHexBecomesEightHexesOfItsOwnNodes) {
  auto grid = QuadraticHex(VTK_TRIQUADRATIC_HEXAHEDRON);
  AddPointField(grid, "q", Quadratic);
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "hex27.vtu"), {"q", ""});
  ExpectConsistent(m);
  ASSERT_EQ(m.CellCount(), 8);
  EXPECT_EQ(m.PointCount(), 27);
  std::set<int32_t> used(m.connectivity.begin(), m.connectivity.end());
  EXPECT_EQ(used.size(), 27u);
  const double det = 2 * (3 * 1.5) - 0.5 * (-0.25 * 0.2);
  for (int64_t i = 0; i < 8; ++i) EXPECT_NEAR(CellVolume(m, i), det / 8, 1e-5) << "child " << i;
  EXPECT_EQ(m.connectivity[0], 0);   // child 0 starts at corner 0 ...
  EXPECT_EQ(m.connectivity[6], 26);  // ... and ends at the body centre
}

TEST(MeshReaderCells, DegenerateAndInvertedCellsAreKept) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};
  // inverted tet, a flat (zero-volume) tet, a tet with a repeated node
  auto grid = MakeGrid(pts, {{VTK_TETRA, {0, 2, 1, 3}}, {VTK_TETRA, {0, 1, 2, 4}}, {VTK_TETRA, {0, 0, 1, 3}}});
  AddPointField(grid, "f", [](const Vec3&) { return 1.0; });
  const MeshPartition m = ReadMesh(WriteTo(grid, TempDir(), "degenerate.vtu"), {"f", ""});
  ASSERT_EQ(m.CellCount(), 3);
  EXPECT_LT(CellVolume(m, 0), 0);
  EXPECT_NEAR(CellVolume(m, 1), 0, 1e-9);
  EXPECT_EQ(m.connectivity[8], m.connectivity[9]);
}

TEST(MeshReaderCells, UnsupportedTypesAreSkippedCountedAndWarnedOnce) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  auto grid = MakeGrid(pts, {{VTK_TRIANGLE, {0, 1, 2}},
                             {VTK_TETRA, {0, 1, 2, 3}},
                             {VTK_LINE, {0, 1}},
                             {VTK_TRIANGLE, {0, 1, 3}},
                             {VTK_VERTEX, {99}},  // skipped cells are not validated
                             {VTK_TRIANGLE, {1, 2, 3}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
  AddCellField(grid, "c", {1, 2, 3, 4, 5, 6});
  const std::string path = WriteTo(grid, TempDir(), "mixed.vtu");
  testing::internal::CaptureStderr();
  const MeshPartition m = ReadMesh(path, {"f", ""});
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "warning: " + path + ": skipped 5 cells of unsupported types (vtkTriangle 3, vtkLine 1, vtkVertex 1)\n");
  EXPECT_EQ(m.CellCount(), 1);
  EXPECT_EQ(m.skippedCellTypes, (std::map<std::string, int64_t>{{"vtkTriangle", 3}, {"vtkLine", 1}, {"vtkVertex", 1}}));
  const MeshPartition c = ReadQuiet(path, {"c", ""});
  EXPECT_EQ(c.scalars, std::vector<float>{2});  // the kept cell's own value
  EXPECT_EQ(c.scalarRange[0], 2);
  EXPECT_EQ(c.scalarRange[1], 2);
}

TEST(MeshReaderCells, SupportedFilesPrintNothing) {
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
  test::AddLinearPointField(grid, "f", 0, {1, 1, 1});
  const std::string path = WriteTo(grid, TempDir(), "m.vtu");
  testing::internal::CaptureStderr();
  ReadMesh(path, {"f", ""});
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(MeshReaderCells, DuplicateGhostCellsAreSkipped) {
  auto grid = test::MakeBoxMesh(Box{}, 3, 1, 1, CubeSplit::kHex);
  test::AddLinearPointField(grid, "f", 0, {1, 0, 0});
  vtkNew<vtkUnsignedCharArray> ghosts;
  ghosts->SetName(vtkDataSetAttributes::GhostArrayName());
  for (unsigned char g : {0, int(vtkDataSetAttributes::DUPLICATECELL), 0}) ghosts->InsertNextValue(g);
  grid->GetCellData()->AddArray(ghosts);
  const std::string path = WriteTo(grid, TempDir(), "ghost.vtu");
  const MeshPartition m = ReadQuiet(path, {"f", ""});
  EXPECT_EQ(m.CellCount(), 2);
  EXPECT_TRUE(m.skippedCellTypes.empty());
  EXPECT_NEAR(TotalVolume(m), 2.0 / 3, 1e-6);
  EXPECT_EQ(m.globalCellIds, (std::vector<uint64_t>{0, 2}));  // file order: the ghost keeps its id
}

TEST(MeshReaderCells, UnusedPointsDoNotWidenBoundsOrRange) {
  const std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {50, 50, 50}};
  auto grid = MakeGrid(pts, {{VTK_TETRA, {0, 1, 2, 3}}, {VTK_VERTEX, {4}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0] + x[1]; });
  const MeshPartition m = ReadQuiet(WriteTo(grid, TempDir(), "m.vtu"), {"f", ""});
  EXPECT_EQ(m.bounds, (std::array<double, 6>{0, 1, 0, 1, 0, 1}));
  EXPECT_EQ(m.origin, (std::array<double, 3>{0.5, 0.5, 0.5}));
  EXPECT_EQ(m.scalarRange, (std::array<double, 2>{0, 1}));
}

// ---------------------------------------------------------------------------------------------
// Components.

class MeshReaderVector : public ::testing::Test {
 protected:
  void SetUp() override {
    auto grid = test::MakeBoxMesh(Box{}, 2, 1, 1, CubeSplit::kFiveTets);
    vtkNew<vtkFloatArray> v;
    v->SetName("V");
    v->SetNumberOfComponents(3);
    for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
      double x[3];
      grid->GetPoint(p, x);
      v->InsertNextTuple3(3 * x[0], 4 * x[1], -1);
    }
    grid->GetPointData()->AddArray(v);
    path_ = WriteTo(grid, TempDir(), "vec.vtu");
  }
  std::string path_;
};

TEST_F(MeshReaderVector, MagnitudeIsTheEuclideanNorm) {
  const MeshPartition m = ReadMesh(path_, {"V", "magnitude"});
  for (int64_t p = 0; p < m.PointCount(); ++p) {
    const Vec3 x = World(m, p);
    EXPECT_NEAR(m.scalars[p], std::sqrt(9 * x[0] * x[0] + 16 * x[1] * x[1] + 1), 1e-5);
  }
  EXPECT_NEAR(m.scalarRange[0], 1, 1e-6);
  EXPECT_NEAR(m.scalarRange[1], std::sqrt(9 + 16 + 1), 1e-5);
}

TEST_F(MeshReaderVector, IndexSelectsOneComponent) {
  const MeshPartition m = ReadMesh(path_, {"V", "1"});
  ExpectLinearField(m, 0, {0, 4, 0});
  const MeshPartition z = ReadMesh(path_, {"V", "2"});
  EXPECT_EQ(z.scalarRange, (std::array<double, 2>{-1, -1}));
}

TEST_F(MeshReaderVector, VectorWithoutComponentIsAUsageError) {
  ExpectThrows<UsageError>([&] { ReadMesh(path_, {"V", ""}); },
                           {"component: field 'V' has 3 components; use \"magnitude\" or 0..2"});
}

TEST_F(MeshReaderVector, BadComponentIsAUsageError) {
  for (const std::string c : {"3", "-1", "x", "1.5", "99999999999"})
    ExpectThrows<UsageError>([&] { ReadMesh(path_, {"V", c}); }, {"component", "'" + c + "'", "field 'V'"});
}

TEST(MeshReaderComponents, ScalarAcceptsIndexZeroOnly) {
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
  test::AddLinearPointField(grid, "s", -2, {1, 0, 0});
  const std::string path = WriteTo(grid, TempDir(), "s.vtu");
  ExpectLinearField(ReadMesh(path, {"s", "0"}), -2, {1, 0, 0});
  ExpectThrows<UsageError>([&] { ReadMesh(path, {"s", "1"}); }, {"component", "field 's' has 1 components"});
}

// ---------------------------------------------------------------------------------------------
// Bad input: the right exception type, a message naming file/array/cell, and no VTK chatter.

// Runs `f`, expecting DataError with the given parts and nothing printed on stderr.
void ExpectQuietDataError(const std::function<void()>& f, const std::vector<std::string>& parts) {
  testing::internal::CaptureStderr();
  ExpectThrows<DataError>(f, parts);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

std::string WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(MeshReaderBadInput, MissingFile) {
  const std::string path = TempDir() + "/nope.vtu";
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": cannot open: No such file or directory"});
  ExpectQuietDataError([&] { DescribeMesh(path); }, {path + ": cannot open: No such file or directory"});
}

TEST(MeshReaderBadInput, MissingFileInEveryFormat) {
  const std::string dir = TempDir();
  for (const std::string ext : {".pvtu", ".vtk", ".exo", ".e", ".ex2"}) {
    const std::string path = dir + "/nope" + ext;
    ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": cannot open: No such file or directory"});
  }
}

TEST(MeshReaderBadInput, UnknownExtension) {
  const std::string path = WriteBytes(TempDir() + "/mesh.stl", "solid x\n");
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path, "unknown mesh format", ".stl"});
}

TEST(MeshReaderBadInput, DirectoryInsteadOfFile) {
  const std::string dir = TempDir() + "/d.vtu";
  std::filesystem::create_directory(dir);
  ExpectQuietDataError([&] { ReadMesh(dir, {"f", ""}); }, {dir + ": cannot open: Is a directory"});
}

TEST(MeshReaderBadInput, GarbageInEveryFormat) {
  const std::string dir = TempDir();
  std::mt19937 rng(7);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  for (const std::string ext : {".vtu", ".pvtu", ".vtk", ".exo"}) {
    const std::string path = WriteBytes(dir + "/garbage" + ext, garbage);
    ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": "});
    ExpectQuietDataError([&] { DescribeMesh(path); }, {path + ": "});
    const std::string empty = WriteBytes(dir + "/empty" + ext, "");
    ExpectQuietDataError([&] { ReadMesh(empty, {"f", ""}); }, {empty + ": "});
  }
}

// Writes `grid` as `variant`: ".vtu", ".vtk", ".exo" (as WriteMesh), or an ASCII / base64 encoding.
std::string WriteVariant(vtkUnstructuredGrid* grid, const std::string& dir, const std::string& variant) {
  const std::string path = dir + "/whole" + variant;
  if (variant == "-ascii.vtk") {
    vtkNew<vtkUnstructuredGridWriter> w;
    w->SetInputData(grid);
    w->SetFileName(path.c_str());
    w->SetFileTypeToASCII();
    EXPECT_TRUE(w->Write());
  } else if (variant == "-ascii.vtu" || variant == "-base64.vtu") {
    vtkNew<vtkXMLUnstructuredGridWriter> w;
    w->SetInputData(grid);
    w->SetFileName(path.c_str());
    if (variant == "-ascii.vtu") w->SetDataModeToAscii();
    else w->SetDataModeToBinary();
    EXPECT_TRUE(w->Write());
  } else {
    test::WriteMesh(grid, path);
  }
  return path;
}

// Cutting a valid file anywhere must give a DataError, never a crash or a partial mesh.
class MeshReaderTruncated : public ::testing::TestWithParam<std::string> {};

TEST_P(MeshReaderTruncated, AnyCutIsADataError) {
  const std::string dir = TempDir();
  auto grid = test::MakeBoxMesh(Box{}, 4, 4, 4, CubeSplit::kSixTets);
  test::AddLinearPointField(grid, "f", 0, {1, 2, 3});
  AddCellField(grid, "c", std::vector<double>(grid->GetNumberOfCells(), 1.0));
  const std::string whole = WriteVariant(grid, dir, GetParam());
  const std::string bytes = ReadBytes(whole);
  ASSERT_EQ(ReadMesh(whole, {"f", ""}).CellCount(), 64 * 6);
  std::vector<size_t> cuts = {bytes.size() / 2, bytes.size() - 9, 0, 1};
  for (int k = 1; k < 40; ++k) cuts.push_back(bytes.size() * k / 40);
  for (size_t cut : cuts) {
    const std::string path = WriteBytes(dir + "/cut" + std::to_string(cut) + GetParam(), bytes.substr(0, cut));
    SCOPED_TRACE(path);
    ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": "});
    ExpectQuietDataError([&] { ReadMesh(path, {"c", ""}); }, {path + ": "});
    ExpectQuietDataError([&] { DescribeMesh(path); }, {path + ": "});
  }
}

INSTANTIATE_TEST_SUITE_P(MeshFormats, MeshReaderTruncated,
                         ::testing::Values(".vtu", ".vtk", ".exo", "-ascii.vtk", "-ascii.vtu", "-base64.vtu"),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(MeshReaderBadInput, TruncatedPieceOfPvtu) {
  const std::string dir = TempDir();
  auto grid = test::MakeBoxMesh(Box{}, 2, 2, 2, CubeSplit::kHex);
  test::AddLinearPointField(grid, "f", 0, {1, 0, 0});
  test::WritePvtu(grid, dir + "/p.pvtu", 2);
  const std::string piece = ReadBytes(dir + "/p_1.vtu");
  WriteBytes(dir + "/p_1.vtu", piece.substr(0, piece.size() - 40));
  ExpectQuietDataError([&] { ReadMesh(dir + "/p.pvtu", {"f", ""}); }, {dir + "/p_1.vtu: truncated"});
}

TEST(MeshReaderBadInput, MissingPieceOfPvtu) {
  const std::string dir = TempDir();
  auto grid = test::MakeBoxMesh(Box{}, 2, 2, 2, CubeSplit::kHex);
  test::AddLinearPointField(grid, "f", 0, {1, 0, 0});
  test::WritePvtu(grid, dir + "/p.pvtu", 2);
  std::filesystem::remove(dir + "/p_1.vtu");
  ExpectQuietDataError([&] { ReadMesh(dir + "/p.pvtu", {"f", ""}); }, {dir + "/p_1.vtu: cannot open: No such file or directory"});
}

TEST(MeshReaderBadInput, MissingArrayListsTheArrays) {
  const std::string dir = TempDir();
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
  test::AddLinearPointField(grid, "T", 0, {1, 0, 0});
  AddCellField(grid, "P", {1});
  for (const std::string ext : {".vtu", ".vtk", ".exo"}) {
    const std::string path = WriteTo(grid, dir, "m" + ext);
    ExpectQuietDataError([&] { ReadMesh(path, {"Nope", ""}); }, {path + ": no point or cell array 'Nope' (arrays: ", "T", "P"});
  }
  const std::string vtu = dir + "/m.vtu";
  ExpectThrows<DataError>([&] { ReadMesh(vtu, {"Nope", ""}); }, {vtu + ": no point or cell array 'Nope' (arrays: T, P)"});
}

TEST(MeshReaderBadInput, OutOfRangeConnectivity) {
  const std::string dir = TempDir();
  std::vector<Vec3> pts(kUnitHex.begin(), kUnitHex.end());
  for (const std::string ext : {".vtu", ".vtk"}) {
    for (vtkIdType bad : {vtkIdType(99), vtkIdType(8), vtkIdType(-1)}) {
      auto grid = MakeGrid(pts, {{VTK_TETRA, {0, 1, 3, 4}}, {VTK_TETRA, {1, 2, 3, bad}}});
      AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
      const std::string path = WriteTo(grid, dir, "bad" + std::to_string(bad + 1) + ext);
      ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); },
                           {path + ": cell 1: point id " + std::to_string(bad) + " out of range [0, 8)"});
      ExpectQuietDataError([&] { DescribeMesh(path); }, {path + ": cell 1: point id " + std::to_string(bad)});
    }
  }
}

TEST(MeshReaderBadInput, OutOfRangeConnectivityInHandEditedAsciiXml) {
  const std::string dir = TempDir();
  auto grid = MakeGrid({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{VTK_TETRA, {0, 1, 2, 3}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->SetInputData(grid);
  w->SetDataModeToAscii();
  const std::string path = dir + "/ascii.vtu";
  w->SetFileName(path.c_str());
  ASSERT_TRUE(w->Write());
  std::string xml = ReadBytes(path);
  const size_t at = xml.find("0 1 2 3");
  ASSERT_NE(at, std::string::npos) << xml;
  xml.replace(at, 7, "0 1 2 12");
  WriteBytes(path, xml);
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": cell 0: point id 12 out of range [0, 4)"});
}

TEST(MeshReaderBadInput, WrongNodeCountForType) {
  auto grid = MakeGrid({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}}, {{VTK_TETRA, {0, 1, 2, 3, 4}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
  const std::string path = WriteTo(grid, TempDir(), "m.vtu");
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": cell 0: vtkTetra with 5 points, expected 4"});
}

TEST(MeshReaderBadInput, NonFiniteFieldNamesThePoint) {
  const std::string dir = TempDir();
  for (double bad : {kNaN, std::numeric_limits<double>::infinity()}) {
    auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
    test::AddLinearPointField(grid, "T", 0, {1, 0, 0});
    vtkDoubleArray::SafeDownCast(grid->GetPointData()->GetArray("T"))->SetValue(5, bad);
    for (const std::string ext : {".vtu", ".vtk"}) {
      const std::string path = WriteTo(grid, dir, "nan" + std::to_string(std::isnan(bad)) + ext);
      ExpectQuietDataError([&] { ReadMesh(path, {"T", ""}); }, {path + ": point 5: non-finite value", "'T'"});
    }
  }
}

TEST(MeshReaderBadInput, NonFiniteCellFieldNamesTheCell) {
  auto grid = test::MakeBoxMesh(Box{}, 3, 1, 1, CubeSplit::kHex);
  AddCellField(grid, "P", {1, 2, kNaN});
  const std::string path = WriteTo(grid, TempDir(), "m.vtu");
  ExpectQuietDataError([&] { ReadMesh(path, {"P", ""}); }, {path + ": cell 2: non-finite value nan in cell array 'P'"});
}

TEST(MeshReaderBadInput, NonFiniteMagnitudeIsAnError) {
  auto grid = test::MakeBoxMesh(Box{}, 1, 1, 1, CubeSplit::kHex);
  vtkNew<vtkDoubleArray> v;
  v->SetName("V");
  v->SetNumberOfComponents(2);
  for (int p = 0; p < 8; ++p) v->InsertNextTuple2(1, p == 3 ? kNaN : 0);
  grid->GetPointData()->AddArray(v);
  const std::string path = WriteTo(grid, TempDir(), "m.vtu");
  ExpectQuietDataError([&] { ReadMesh(path, {"V", "magnitude"}); }, {path + ": point 3: non-finite value", "'V'"});
  EXPECT_EQ(ReadMesh(path, {"V", "0"}).scalarRange[0], 1);  // component 0 is finite everywhere
}

TEST(MeshReaderBadInput, NonFiniteCoordinateOfAUsedPoint) {
  std::vector<Vec3> pts = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {kNaN, 0, 0}};
  auto used = MakeGrid(pts, {{VTK_TETRA, {0, 1, 2, 4}}});
  AddPointField(used, "f", [](const Vec3&) { return 1.0; });
  const std::string dir = TempDir();
  const std::string path = WriteTo(used, dir, "used.vtu");
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": point 4: non-finite coordinate"});
  auto unused = MakeGrid(pts, {{VTK_TETRA, {0, 1, 2, 3}}});
  AddPointField(unused, "f", [](const Vec3&) { return 1.0; });
  const MeshPartition m = ReadMesh(WriteTo(unused, dir, "unused.vtu"), {"f", ""});
  EXPECT_EQ(m.bounds, (std::array<double, 6>{0, 1, 0, 1, 0, 1}));
  for (float x : m.points) EXPECT_TRUE(std::isfinite(x));
}

TEST(MeshReaderBadInput, NoSupportedCells) {
  auto grid = MakeGrid({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{VTK_TRIANGLE, {0, 1, 2}}});
  AddPointField(grid, "f", [](const Vec3&) { return 1.0; });
  const std::string path = WriteTo(grid, TempDir(), "tri.vtu");
  ExpectQuietDataError([&] { ReadMesh(path, {"f", ""}); }, {path + ": no cells of a supported type", "vtkTriangle 1"});
}

// ---------------------------------------------------------------------------------------------
// DescribeMesh.

TEST(MeshReaderDescribe, SummarisesCellsPointsBoundsAndArrays) {
  auto grid = test::MakeBoxMesh(Box{{0, 0, 0}, {2, 1, 1}}, 2, 1, 1, CubeSplit::kTwoWedges);
  test::AddLinearPointField(grid, "T", 1, {1, 0, 0});
  vtkNew<vtkFloatArray> v;
  v->SetName("V");
  v->SetNumberOfComponents(3);
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) v->InsertNextTuple3(3, p == 0 ? 4 : 0, 0);
  grid->GetPointData()->AddArray(v);
  vtkNew<vtkShortArray> id;
  id->SetName("Id");
  for (short c = 0; c < 4; ++c) id->InsertNextValue(c);
  grid->GetCellData()->AddArray(id);
  const std::string path = WriteTo(grid, TempDir(), "d.vtu");
  const std::string s = DescribeMesh(path);
  for (const std::string& line : {"file: " + path + "\n", std::string("points: 12\n"), std::string("cells: 4 (vtkWedge 4)\n"),
                                 std::string("bounds: x [0, 2], y [0, 1], z [0, 1]\n"),
                                 std::string("  point 'T' double, 1 component, 12 tuples: [1, 3]\n"),
                                 std::string("  point 'V' float, 3 components, 12 tuples: [3, 3] [0, 4] [0, 0]; magnitude [3, 5]\n"),
                                 std::string("  cell 'Id' short, 1 component, 4 tuples: [0, 3]\n")})
    EXPECT_NE(s.find(line), std::string::npos) << s << "\nlacks: " << line;
}

TEST(MeshReaderDescribe, ExodusBlocksAreSummed) {
  // Two cell types -> two Exodus blocks.
  auto grid = MakeGrid({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {2, 0, 0}, {2, 1, 0}},
                       {{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {1, 2, 3, 4}}, {VTK_PYRAMID, {1, 5, 6, 2, 4}}});
  AddPointField(grid, "f", [](const Vec3& x) { return x[0]; });
  const std::string path = WriteTo(grid, TempDir(), "two.exo");
  const std::string s = DescribeMesh(path);
  EXPECT_NE(s.find("blocks: 2\n"), std::string::npos) << s;
  EXPECT_NE(s.find("cells: 3 (vtkPyramid 1, vtkTetra 2)\n"), std::string::npos) << s;
  const MeshPartition m = ReadMesh(path, {"f", ""});
  EXPECT_EQ(CountKind(m, kTetra), 2);
  EXPECT_EQ(CountKind(m, kHexahedron), 1);
  ExpectLinearField(m, 0, {1, 0, 0});
}

// ---------------------------------------------------------------------------------------------
// The staged real data sets (skipped where /work/shared/data is absent).

std::string SharedFile(const std::string& rel) {
#ifdef PBVR_SHARED_DIR
  const std::string path = std::string(PBVR_SHARED_DIR) + "/data/" + rel;
  if (std::filesystem::exists(path)) return path;
#endif
  return "";
}

TEST(MeshReaderSharedData, LoxPostTet) {
  const std::string path = SharedFile("lox_post/lox_post_tet.vtu");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const auto t0 = std::chrono::steady_clock::now();
  const MeshPartition m = ReadMesh(path, {"Momentum", "magnitude"});
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "ReadMesh(lox_post_tet.vtu, Momentum magnitude): " << ms << " ms\n";
  ExpectConsistent(m);
  EXPECT_EQ(m.CellCount(), 616050);
  EXPECT_EQ(CountKind(m, kTetra), 616050);
  EXPECT_EQ(m.PointCount(), 108300);
  EXPECT_NEAR(m.scalarRange[0], 0, 1e-6);
  EXPECT_NEAR(m.scalarRange[1], 1.39144, 1e-5);
  const std::array<double, 6> b = {-14.9868, 15, -14.9967, 14.9967, 0, 4.82053};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m.bounds[i], b[i], 1e-4) << i;
  EXPECT_NEAR(TotalVolume(m), 3399.6622, 0.05);
  EXPECT_FALSE(m.cellScalars);
}

TEST(MeshReaderSharedData, BluntfinHex) {
  const std::string path = SharedFile("bluntfin/bluntfin_hex.vtu");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const MeshPartition m = ReadMesh(path, {"Density", ""});
  ExpectConsistent(m);
  EXPECT_EQ(m.CellCount(), 37479);
  EXPECT_EQ(CountKind(m, kHexahedron), 37479);
  EXPECT_EQ(m.PointCount(), 40960);
  EXPECT_NEAR(m.scalarRange[0], 0.1926, 1e-4);
  EXPECT_NEAR(m.scalarRange[1], 4.9775, 1e-4);
  const std::array<double, 6> b = {-7.81575, 14.3622, 0, 8.32756, 0, 5.72425};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m.bounds[i], b[i], 1e-4) << i;
  const MeshPartition mom = ReadMesh(path, {"Momentum", "2"});
  EXPECT_NEAR(mom.scalarRange[0], -3.7339, 1e-4);
  EXPECT_NEAR(mom.scalarRange[1], 1.5029, 1e-4);
}

TEST(MeshReaderSharedData, FeaBracketQuadraticTetsWithCellData) {
  const std::string path = SharedFile("fea_bracket/fea_bracket_tet10.vtu");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const MeshPartition m = ReadMesh(path, {"Equivalent (von-Mises) Stress (psi)", ""});
  ExpectConsistent(m);
  EXPECT_EQ(m.CellCount(), 56786 * 8);
  EXPECT_TRUE(m.cellScalars);
  EXPECT_NEAR(m.scalarRange[0], 0.014035, 1e-5);
  EXPECT_NEAR(m.scalarRange[1], 23.269, 1e-3);
  EXPECT_NEAR(TotalVolume(m), 7.4137, 0.05);  // linear tet4 volume; curved edges change it slightly
}

TEST(MeshReaderSharedData, DiskOutRefExodus) {
  const std::string path = SharedFile("disk_out_ref/original/disk_out_ref.ex2");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const MeshPartition m = ReadMesh(path, {"V", "magnitude"});
  ExpectConsistent(m);
  EXPECT_EQ(CountKind(m, kHexahedron), 7472);
  EXPECT_NEAR(m.scalarRange[0], 0, 1e-6);
  EXPECT_NEAR(m.scalarRange[1], 22.4188, 1e-4);
  const std::array<double, 6> b = {-5.75, 5.75, -5.75, 5.75, -10, 10.16};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m.bounds[i], b[i], 1e-4) << i;
  // A copy cut short must be refused (netCDF would return fill values for the missing part).
  const std::string bytes = ReadBytes(path);
  const std::string cut = WriteBytes(TempDir() + "/cut.ex2", bytes.substr(0, bytes.size() * 3 / 4));
  ExpectQuietDataError([&] { ReadMesh(cut, {"V", "magnitude"}); }, {cut + ": truncated"});
}

TEST(MeshReaderSharedData, DescribeLoxPost) {
  const std::string path = SharedFile("lox_post/lox_post_tet.vtu");
  if (path.empty()) GTEST_SKIP() << "shared data absent";
  const std::string s = DescribeMesh(path);
  EXPECT_NE(s.find("cells: 616050 (vtkTetra 616050)\n"), std::string::npos) << s;
  EXPECT_NE(s.find("points: 108300\n"), std::string::npos) << s;
  EXPECT_NE(s.find("  point 'Momentum' float, 3 components, 108300 tuples: [-0.215009, 1.36175] [-0.675631, 0.685404] "
                   "[-0.424276, 0.305381]; magnitude [0, 1.39144]\n"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("  field 'Properties' float, 1 component, 5 tuples: [1, 1000]\n"), std::string::npos) << s;
}

}  // namespace
}  // namespace pbvr
