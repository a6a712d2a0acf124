// The transfer function's "nan" key end to end (pbvr render): "transparent" renders a mesh with NaN
// field values exactly as the same mesh without the cells those values touch (same global cell ids,
// so the same bytes); "color" paints NaN colour-field values NanColor; the default stays an
// input-data error (exit 3).
#include <gtest/gtest.h>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkPointData.h>
#include <vtkUnsignedLongLongArray.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"
#include "tests/StatTest.h"

namespace pbvr::test {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Vec3 kLo{-2, -2, -1}, kHi{2, 2, 1};

nlohmann::json Scene(const std::string& mesh) {
  CameraModel cam;
  cam.position = {3, 4, 8};
  cam.viewAngle = 40;
  return {{"mesh", mesh},
          {"field", "f"},
          {"image", {{"width", 40}, {"height", 40}, {"background", {0.2, 0.2, 0.2}}}},
          {"camera", cam.ToJson()},
          {"transfer_function",
           {{"RGBPoints", {0, 0, 0, 1, 1, 1, 0, 0}},
            {"Points", {0, 0.2, 0.5, 0, 1, 0.9, 0.5, 0}},
            {"range", {0, 1}},
            {"nan", "transparent"}}},
          {"render", {{"passes", 6}, {"seed", int(TestSeed(5) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
}

// The grid's cells except `drop`, with their GlobalCellIds kept.
vtkSmartPointer<vtkUnstructuredGrid> WithoutCells(vtkUnstructuredGrid* grid, const std::set<vtkIdType>& drop) {
  auto out = vtkSmartPointer<vtkUnstructuredGrid>::New();
  out->SetPoints(grid->GetPoints());
  out->GetPointData()->ShallowCopy(grid->GetPointData());
  out->GetCellData()->CopyAllocate(grid->GetCellData());
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    if (drop.count(c)) continue;
    grid->GetCellPoints(c, ids);
    const vtkIdType n = out->InsertNextCell(grid->GetCellType(c), ids);
    out->GetCellData()->CopyData(grid->GetCellData(), c, n);
  }
  return out;
}

void AddGlobalIds(vtkUnstructuredGrid* grid) {
  vtkNew<vtkUnsignedLongLongArray> ids;
  ids->SetName("GlobalCellIds");
  ids->SetNumberOfTuples(grid->GetNumberOfCells());
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) ids->SetValue(c, static_cast<unsigned long long>(c));
  grid->GetCellData()->AddArray(ids);
}

vtkSmartPointer<vtkUnstructuredGrid> BaseGrid(CubeSplit split) {
  auto grid = MakeBoxMesh(Box{kLo, kHi}, 4, 4, 4, split);
  AddGlobalIds(grid);
  return grid;
}

TEST(NanModes, TransparentCellDataRendersAsWithoutThoseCells) {
  const std::string dir = MakeTempDir("nan_cells");
  auto grid = BaseGrid(CubeSplit::kSixTets);
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfTuples(grid->GetNumberOfCells());
  std::set<vtkIdType> nanCells;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    const bool nan = c % 7 == 3;
    f->SetValue(c, nan ? kNaN : 0.2 + 0.6 * double(c % 11) / 10.0);
    if (nan) nanCells.insert(c);
  }
  grid->GetCellData()->AddArray(f);
  WriteMesh(grid, dir + "/nan.vtu");
  WriteMesh(WithoutCells(grid, nanCells), dir + "/without.vtu");
  ASSERT_EQ(RenderScene(dir, Scene("nan.vtu"), "nan.png").exitCode, 0);
  ASSERT_EQ(RenderScene(dir, Scene("without.vtu"), "without.png").exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/nan.png"), ReadBytes(dir + "/without.png"));

  nlohmann::json strict = Scene("nan.vtu");
  strict["transfer_function"].erase("nan");  // default: an input-data error
  ExpectError(RenderScene(dir, strict, "strict.png"), 3, {"non-finite", "'f'"});
}

TEST(NanModes, TransparentPointDataDropsEveryCellTouchingTheNode) {
  const std::string dir = MakeTempDir("nan_points");
  auto grid = BaseGrid(CubeSplit::kHex);
  AddLinearPointField(grid, "f", 0.5, {0.1, 0.05, 0.1});
  vtkDataArray* f = grid->GetPointData()->GetArray("f");
  const vtkIdType nanPoint = 31;  // an interior node
  f->SetComponent(nanPoint, 0, kNaN);
  std::set<vtkIdType> touching;
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    grid->GetCellPoints(c, ids);
    if (ids->IsId(nanPoint) >= 0) touching.insert(c);
  }
  ASSERT_FALSE(touching.empty());
  WriteMesh(grid, dir + "/nan.vtu");
  WriteMesh(WithoutCells(grid, touching), dir + "/without.vtu");
  ASSERT_EQ(RenderScene(dir, Scene("nan.vtu"), "nan.png").exitCode, 0);
  ASSERT_EQ(RenderScene(dir, Scene("without.vtu"), "without.png").exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/nan.png"), ReadBytes(dir + "/without.png"));
}

// "color": a NaN colour value gets NanColor; here NanColor is the colour map's lowest colour, so the
// mesh renders as the one whose NaN values are replaced by a value below the colour range.
TEST(NanModes, ColorPaintsNanColourValuesNanColor) {
  const std::string dir = MakeTempDir("nan_colour");
  auto grid = BaseGrid(CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.6, {0, 0, 0});
  vtkNew<vtkDoubleArray> g, low;
  g->SetName("g");
  low->SetName("g");
  g->SetNumberOfTuples(grid->GetNumberOfCells());
  low->SetNumberOfTuples(grid->GetNumberOfCells());
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
    const bool nan = c % 5 == 1;
    g->SetValue(c, nan ? kNaN : double(c % 9) / 8.0);
    low->SetValue(c, nan ? -5.0 : double(c % 9) / 8.0);
  }
  grid->GetCellData()->AddArray(g);
  WriteMesh(grid, dir + "/nan.vtu");
  grid->GetCellData()->AddArray(low);  // replaces g
  WriteMesh(grid, dir + "/low.vtu");
  nlohmann::json scene = Scene("nan.vtu");
  scene["color_field"] = "g";
  scene["transfer_function"]["nan"] = "color";
  scene["transfer_function"]["NanColor"] = {0, 0, 1};
  scene["transfer_function"]["color_range"] = {0, 1};
  ASSERT_EQ(RenderScene(dir, scene, "nan.png").exitCode, 0);
  scene["mesh"] = "low.vtu";
  ASSERT_EQ(RenderScene(dir, scene, "low.png").exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/nan.png"), ReadBytes(dir + "/low.png"));
  // "transparent" instead: the NaN-coloured cells vanish, so the image differs.
  scene["mesh"] = "nan.vtu";
  scene["transfer_function"]["nan"] = "transparent";
  ASSERT_EQ(RenderScene(dir, scene, "gone.png").exitCode, 0);
  EXPECT_NE(ReadBytes(dir + "/gone.png"), ReadBytes(dir + "/nan.png"));
}

}  // namespace
}  // namespace pbvr::test
