// Duplicate cells (node/mesh/DuplicateCells.h): a piece that lists one cell twice (the same cell
// type and the same point ids) is a data error that names the piece, both cells and the points,
// on every path into the renderer: .vtu, .pvtu pieces, legacy .vtk, Exodus, a time-series step and
// the library's mesh views; and whatever range of the cells a rank keeps. Cells that only share
// points, degenerate cells that differ, ghost copies and skipped cell types are not duplicates.
#include <gtest/gtest.h>

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/MeshReader.h"
#include "pbvr/Error.hpp"
#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

// Five points (a unit tet and a point above it) with point field f, and the given cells.
vtkSmartPointer<vtkUnstructuredGrid> Grid(const std::vector<std::pair<int, std::vector<vtkIdType>>>& cells) {
  vtkNew<vtkPoints> pts;
  for (auto p : {std::array<double, 3>{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}}) pts->InsertNextPoint(p.data());
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->SetPoints(pts);
  for (const auto& [type, ids] : cells) grid->InsertNextCell(type, vtkIdType(ids.size()), ids.data());
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  for (int i = 0; i < 5; ++i) f->InsertNextValue(0.2 * i);
  grid->GetPointData()->AddArray(f);
  return grid;
}

// The DataError message of converting `grid`, or "" when it converts.
std::string ConvertError(vtkUnstructuredGrid* grid) {
  try {
    ConvertGrid(grid, "view", {"f", ""}, 0, false);
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

TEST(DuplicateCells, ACellListedTwiceNamesBothCellsAndThePoints) {
  auto grid = Grid({{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {1, 2, 3, 4}}, {VTK_TETRA, {0, 1, 2, 3}}});
  EXPECT_EQ(ConvertError(grid),
            "view: cell 2 repeats cell 0 (same points 0 1 2 3): a cell listed twice would be rendered twice");
}

TEST(DuplicateCells, TheSamePointsInAnotherOrderAreTheSameCell) {  // e.g. an inverted copy
  auto grid = Grid({{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {1, 0, 2, 3}}});
  EXPECT_NE(ConvertError(grid).find("cell 1 repeats cell 0 (same points 0 1 2 3)"), std::string::npos);
}

TEST(DuplicateCells, CellsSharingAFaceAreNot) {
  auto grid = Grid({{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {1, 2, 3, 4}}, {VTK_PYRAMID, {0, 1, 4, 2, 3}}});
  EXPECT_EQ(ConvertError(grid), "");
}

TEST(DuplicateCells, DegenerateCellsDifferUnlessIdentical) {
  // Both repeat a point and have the same points as a set, in different roles: not one cell twice.
  EXPECT_EQ(ConvertError(Grid({{VTK_TETRA, {0, 1, 2, 1}}, {VTK_TETRA, {0, 1, 1, 2}}, {VTK_TETRA, {0, 1, 2, 2}}})), "");
  EXPECT_NE(ConvertError(Grid({{VTK_TETRA, {0, 1, 2, 1}}, {VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {0, 1, 2, 1}}}))
                .find("cell 2 repeats cell 0 (same points 0 1 2 1)"),
            std::string::npos);
}

TEST(DuplicateCells, GhostCopiesAndSkippedCellTypesAreNot) {
  auto ghost = Grid({{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TETRA, {0, 1, 2, 3}}});
  vtkNew<vtkUnsignedCharArray> flags;
  flags->SetName(vtkDataSetAttributes::GhostArrayName());
  flags->InsertNextValue(0);
  flags->InsertNextValue(vtkDataSetAttributes::DUPLICATECELL);
  ghost->GetCellData()->AddArray(flags);
  EXPECT_EQ(ConvertError(ghost), "");
  // Triangles are skipped (not rendered), so two of them are not rendered twice.
  EXPECT_EQ(ConvertError(Grid({{VTK_TETRA, {0, 1, 2, 3}}, {VTK_TRIANGLE, {0, 1, 2}}, {VTK_TRIANGLE, {0, 1, 2}}})), "");
}

// A box of 2x2x2 cubes as tets whose last cell repeats the first: the two are at opposite ends.
vtkSmartPointer<vtkUnstructuredGrid> BoxWithRepeat() {
  auto grid = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, 2, 2, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.2, {0.5, 0.2, 0.1});
  vtkNew<vtkIdList> first;
  grid->GetCellPoints(0, first);
  grid->InsertNextCell(grid->GetCellType(0), first);
  return grid;
}

TEST(DuplicateCells, EveryFormatAndEveryRankOfTwoRefuseIt) {
  const std::string dir = MakeTempDir("duplicate-cells-formats");
  auto grid = BoxWithRepeat();
  for (const std::string ext : {".vtu", ".vtk", ".exo"}) {
    const std::string path = dir + "/m" + ext;
    WriteMesh(grid, path);
    for (int rank : {0, 1}) {  // rank 0 keeps the first cell, rank 1 the repeat: both see the pair
      try {
        ReadMesh(path, {"f", ""}, rank, 2);
        ADD_FAILURE() << ext << " rank " << rank << ": the repeated cell was accepted";
      } catch (const DataError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("m" + ext), std::string::npos) << m;
        EXPECT_NE(m.find("repeats cell"), std::string::npos) << m;
        EXPECT_NE(m.find("same points"), std::string::npos) << m;
      }
    }
  }
}

TEST(DuplicateCells, APvtuPieceWithARepeatIsNamed) {
  const std::string dir = MakeTempDir("duplicate-cells-pvtu");
  WritePvtu(BoxWithRepeat(), dir + "/m.pvtu", 2);  // the repeat and its original in different pieces:
  EXPECT_NO_THROW(ReadMesh(dir + "/m.pvtu", {"f", ""}));  // the pieces then only overlap, no piece repeats
  auto one = BoxWithRepeat();
  vtkNew<vtkIdList> last;
  one->GetCellPoints(one->GetNumberOfCells() - 1, last);
  one->InsertNextCell(one->GetCellType(0), last);  // the last piece now lists its last cell twice
  WritePvtu(one, dir + "/n.pvtu", 2);
  try {
    ReadMesh(dir + "/n.pvtu", {"f", ""});
    ADD_FAILURE() << "the repeated cell in piece 1 was accepted";
  } catch (const DataError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("n.pvtu: piece 1: cell"), std::string::npos) << m;
    EXPECT_NE(m.find("repeats cell"), std::string::npos) << m;
  }
}

nlohmann::json SceneFor(const std::string& mesh) {
  return {{"mesh", mesh},
          {"field", "f"},
          {"image", {{"width", 16}, {"height", 16}}},
          {"transfer_function", {{"RGBPoints", {0, 0, 0, 1, 1, 1, 0, 0}}, {"Points", {0, 0.2, 0.5, 0, 1, 0.8, 0.5, 0}}}},
          {"render", {{"passes", 2}}}};
}

TEST(DuplicateCells, TheCommandLineExitsWithOneLine) {
  const std::string dir = MakeTempDir("duplicate-cells-cli");
  WriteMesh(BoxWithRepeat(), dir + "/mesh.vtu");
  ExpectError(RenderScene(dir, SceneFor("mesh.vtu"), "out.png"), 3,
              {"mesh.vtu: cell 48 repeats cell 0 (same points", "rendered twice"});
}

TEST(DuplicateCells, ATimeSeriesStepWithARepeatIsNamed) {
  const std::string dir = MakeTempDir("duplicate-cells-series");
  auto good = MakeBoxMesh(Box{{0, 0, 0}, {1, 1, 1}}, 2, 2, 2, CubeSplit::kSixTets);
  AddLinearPointField(good, "f", 0.2, {0.5, 0.2, 0.1});
  WriteMesh(good, dir + "/step_0.vtu");
  WriteMesh(BoxWithRepeat(), dir + "/step_1.vtu");
  WriteText(dir + "/series.pvd",
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n"
            "  <DataSet timestep=\"0\" part=\"0\" file=\"step_0.vtu\"/>\n"
            "  <DataSet timestep=\"1\" part=\"0\" file=\"step_1.vtu\"/>\n</Collection>\n</VTKFile>\n");
  WriteJson(SceneFor("series.pvd"), dir + "/series.json");
  const RunResult r = RunPbvr({"render", dir + "/series.json", "--time", "all", "-o", dir + "/frame_%02d.png"}, {}, dir);
  EXPECT_EQ(r.exitCode, 3) << r.err;  // step 0 is rendered (its line first), step 1 refused
  EXPECT_NE(r.err.find("pbvr: error: " + dir + "/series.pvd (step 1): cell 48 repeats cell 0 (same points"),
            std::string::npos)
      << r.err;
}

// The library's mesh views (include/pbvr/pbvr.hpp, pbvr.h, through tests/api/api_driver.cpp): a
// DataError (the C API's PBVR_ERROR_DATA) with the same message.
TEST(DuplicateCells, TheLibraryReportsItAsADataError) {
  const std::string dir = MakeTempDir("duplicate-cells-library");
  WriteMesh(BoxWithRepeat(), dir + "/mesh.vtu");
  nlohmann::json frame = SceneFor("");
  frame.erase("mesh");
  frame.erase("field");
  WriteJson(frame, dir + "/frame.json");
  for (const std::string mode : {"cpp", "c"}) {
    const RunResult r = RunMpiBinary(PBVR_API_DRIVER, dir, 1, {mode, dir + "/mesh.vtu", "f", dir + "/frame.json",
                                                               dir + "/out.png"});
    EXPECT_EQ(r.exitCode, 3) << mode << ": " << r.err;
    EXPECT_NE(r.err.find("cell 48 repeats cell 0 (same points"), std::string::npos) << mode << ": " << r.err;
  }
}

}  // namespace
}  // namespace pbvr::test
