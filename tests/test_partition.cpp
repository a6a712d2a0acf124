// `pbvr partition`: round trip (cells, types, point/cell data by GlobalCellIds), cover-once, renders
// equal to the input's, spatial coherence of the pieces, --arrays, and bad inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numeric>
#include <random>
#include <regex>

#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkDoubleArray.h>
#include <vtkIdList.h>
#include <vtkIdTypeArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "node/mesh/MeshReader.h"
#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"
#include "tests/StatTest.h"

namespace pbvr::test {
namespace {

using Grid = vtkSmartPointer<vtkUnstructuredGrid>;

// A long box (8 x 1 x 1) of tets with point field f = x + 0.3 y + 0.5 z, point field g and
// cell field c (the cell's first point's x).
Grid MakeLongBox() {
  Grid grid = MakeBoxMesh(Box{{0, 0, 0}, {8, 1, 1}}, 16, 2, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {1.0, 0.3, 0.5});
  AddLinearPointField(grid, "g", 1.0, {0.0, -2.0, 1.0});
  vtkNew<vtkDoubleArray> c;
  c->SetName("c");
  c->SetNumberOfTuples(grid->GetNumberOfCells());
  vtkNew<vtkIdList> ids;
  for (vtkIdType i = 0; i < grid->GetNumberOfCells(); ++i) {
    grid->GetCellPoints(i, ids);
    c->SetValue(i, grid->GetPoint(ids->GetId(0))[0] + 0.01 * double(i % 7));
  }
  grid->GetCellData()->AddArray(c);
  return grid;
}

// The same cells in a random order (points and point data shared), cell data permuted along.
Grid Shuffled(vtkUnstructuredGrid* in, unsigned seed) {
  std::vector<vtkIdType> order(in->GetNumberOfCells());
  std::iota(order.begin(), order.end(), vtkIdType(0));
  std::shuffle(order.begin(), order.end(), std::mt19937(TestSeed(seed)));  // $PBVR_TEST_SEED
  Grid out = Grid::New();
  out->SetPoints(in->GetPoints());
  out->Allocate(in->GetNumberOfCells());
  out->GetPointData()->ShallowCopy(in->GetPointData());
  out->GetCellData()->CopyAllocate(in->GetCellData(), in->GetNumberOfCells());
  vtkNew<vtkIdList> ids;
  for (vtkIdType k = 0; k < vtkIdType(order.size()); ++k) {
    in->GetCellPoints(order[k], ids);
    out->InsertNextCell(in->GetCellType(order[k]), ids);
    out->GetCellData()->CopyData(in->GetCellData(), order[k], k);
  }
  return out;
}

Grid ReadVtu(const std::string& path) {
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName(path.c_str());
  r->Update();
  Grid g = Grid::New();
  g->ShallowCopy(r->GetOutput());
  return g;
}

// The Source= entries of a .pvtu, as written (they must be relative).
std::vector<std::string> PieceSources(const std::string& pvtu) {
  const std::string xml = ReadBytes(pvtu);
  std::vector<std::string> out;
  const std::regex re("<Piece Source=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1]);
  return out;
}

std::vector<Grid> ReadPieces(const std::string& pvtu) {
  std::vector<Grid> pieces;
  const std::filesystem::path dir = std::filesystem::path(pvtu).parent_path();
  for (const std::string& s : PieceSources(pvtu)) {
    EXPECT_TRUE(std::filesystem::path(s).is_relative()) << s;
    EXPECT_TRUE(FileExists((dir / s).string())) << s;
    pieces.push_back(ReadVtu((dir / s).string()));
  }
  return pieces;
}

RunResult Partition(const std::string& in, int pieces, const std::string& out, const std::string& arrays = "") {
  std::vector<std::string> args{"partition", in, "--pieces", std::to_string(pieces), "-o", out};
  if (!arrays.empty()) args.insert(args.end(), {"--arrays", arrays});
  return RunPbvr(args, {}, "", 120);
}

bool SameTuple(vtkDataArray* a, vtkIdType i, vtkDataArray* b, vtkIdType j) {
  if (a->GetNumberOfComponents() != b->GetNumberOfComponents()) return false;
  for (int c = 0; c < a->GetNumberOfComponents(); ++c)
    if (a->GetComponent(i, c) != b->GetComponent(j, c)) return false;
  return true;
}

// Every input cell appears in exactly one piece, with its type, its points (coordinates and
// every point array) and its cell arrays; pieces are found by their GlobalCellIds.
void ExpectRoundTrip(vtkUnstructuredGrid* input, const std::vector<Grid>& pieces) {
  const vtkIdType n = input->GetNumberOfCells();
  std::vector<int> seen(n, 0);
  int64_t total = 0, mismatches = 0;
  std::string first;
  auto fail = [&](const std::string& what) {
    if (mismatches++ == 0) first = what;
  };
  vtkNew<vtkIdList> a, b;
  for (size_t p = 0; p < pieces.size(); ++p) {
    vtkUnstructuredGrid* piece = pieces[p];
    vtkDataArray* gids = piece->GetCellData()->GetArray("GlobalCellIds");
    ASSERT_NE(gids, nullptr) << "piece " << p << " has no GlobalCellIds";
    ASSERT_EQ(gids->GetNumberOfComponents(), 1);
    total += piece->GetNumberOfCells();
    for (vtkIdType c = 0; c < piece->GetNumberOfCells(); ++c) {
      const auto g = vtkIdType(gids->GetComponent(c, 0));
      const std::string where = "piece " + std::to_string(p) + " cell " + std::to_string(c) + " (global " +
                                std::to_string(g) + "): ";
      if (g < 0 || g >= n) {
        fail(where + "global id out of range");
        continue;
      }
      ++seen[g];
      if (piece->GetCellType(c) != input->GetCellType(g)) fail(where + "cell type differs");
      piece->GetCellPoints(c, a);
      input->GetCellPoints(g, b);
      if (a->GetNumberOfIds() != b->GetNumberOfIds()) {
        fail(where + "point count differs");
        continue;
      }
      for (vtkIdType k = 0; k < a->GetNumberOfIds(); ++k) {
        const vtkIdType pa = a->GetId(k), pb = b->GetId(k);
        for (int d = 0; d < 3; ++d)
          if (piece->GetPoint(pa)[d] != input->GetPoint(pb)[d]) fail(where + "point coordinates differ");
        for (int i = 0; i < input->GetPointData()->GetNumberOfArrays(); ++i) {
          vtkDataArray* in = input->GetPointData()->GetArray(i);
          vtkDataArray* out = piece->GetPointData()->GetArray(in->GetName());
          if (!out || !SameTuple(out, pa, in, pb)) fail(where + "point array '" + in->GetName() + "' differs");
        }
      }
      for (int i = 0; i < input->GetCellData()->GetNumberOfArrays(); ++i) {
        vtkDataArray* in = input->GetCellData()->GetArray(i);
        vtkDataArray* out = piece->GetCellData()->GetArray(in->GetName());
        if (!out || !SameTuple(out, c, in, g)) fail(where + "cell array '" + in->GetName() + "' differs");
      }
    }
  }
  EXPECT_EQ(total, n) << "the pieces hold " << total << " cells, the input " << n;
  EXPECT_EQ(mismatches, 0) << mismatches << " mismatches, first: " << first;
  const auto once = std::count(seen.begin(), seen.end(), 1);
  EXPECT_EQ(once, n) << (n - once) << " input cells are missing or repeated";
}

nlohmann::json SceneFor(const std::string& mesh, const std::string& field) {
  CameraModel cam;
  cam.position = {4.0, -6.0, 9.0};
  cam.focalPoint = {4.0, 0.5, 0.5};
  cam.viewUp = {0, 0, 1};
  cam.viewAngle = 50;
  return {{"mesh", mesh},
          {"field", field},
          {"image", {{"width", 48}, {"height", 48}, {"background", {0.1, 0.1, 0.2}}}},
          {"camera", cam.ToJson()},
          {"transfer_function",  // no "range": the field's range over all pieces is used
           {{"RGBPoints", {0, 0, 0, 1, 0.5, 1, 1, 1, 1, 1, 0, 0}},
            {"Points", {0, 0.2, 0.5, 0, 1, 0.8, 0.5, 0}},
            {"unit_distance", 1.0}}},
          {"render", {{"passes", 4}, {"seed", int(TestSeed(7) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
}

// Renders `mesh` (field `field`) to dir/out (EXR) and returns the file's bytes.
std::string RenderBytes(const std::string& dir, const std::string& mesh, const std::string& field,
                        const std::string& out) {
  const std::string scene = dir + "/" + out + ".json";
  WriteJson(SceneFor(mesh, field), scene);
  RunResult r = RunPbvr({"render", scene, "-o", dir + "/" + out}, {{"POCL_MAX_PTHREAD_COUNT", "1"}}, "", 120);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return r.exitCode == 0 ? ReadBytes(dir + "/" + out) : "";
}

// Bounding-box volume of a grid's points.
double BoxVolume(vtkUnstructuredGrid* g) {
  double b[6];
  g->GetBounds(b);
  return (b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]);
}

// ---------------------------------------------------------------------------------------------
TEST(Partition, RoundTripKeepsEveryCellAndItsData) {
  const std::string dir = MakeTempDir("part-rt");
  Grid input = Shuffled(MakeLongBox(), 3);
  WriteMesh(input, dir + "/mesh.vtu");
  const std::string pvtu = dir + "/new/sub/part.pvtu";  // missing directories are created
  RunResult r = Partition(dir + "/mesh.vtu", 5, pvtu);
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  EXPECT_EQ(PieceSources(pvtu), (std::vector<std::string>{"part_0.vtu", "part_1.vtu", "part_2.vtu", "part_3.vtu",
                                                            "part_4.vtu"}));
  const std::vector<Grid> pieces = ReadPieces(pvtu);
  ASSERT_EQ(pieces.size(), 5u);
  const vtkIdType n = input->GetNumberOfCells();
  for (size_t p = 0; p < pieces.size(); ++p)  // equal counts: n*p/K .. n*(p+1)/K
    EXPECT_EQ(pieces[p]->GetNumberOfCells(), n * vtkIdType(p + 1) / 5 - n * vtkIdType(p) / 5) << "piece " << p;
  ExpectRoundTrip(input, pieces);
  // `pbvr info` reads the .pvtu (its PDataArray headers match the pieces)
  RunResult info = RunPbvr({"info", pvtu});
  ASSERT_EQ(info.exitCode, 0) << info.err;
  EXPECT_NE(info.out.find("cells: " + std::to_string(n)), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("cell 'GlobalCellIds'"), std::string::npos) << info.out;
}

TEST(Partition, RenderOfPiecesEqualsRenderOfInput) {
  const std::string dir = MakeTempDir("part-render");
  WriteMesh(Shuffled(MakeLongBox(), 5), dir + "/mesh.vtu");
  RunResult r = Partition(dir + "/mesh.vtu", 4, dir + "/part.pvtu");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  for (const std::string field : {"f", "c"}) {  // point field, cell field
    const std::string whole = RenderBytes(dir, dir + "/mesh.vtu", field, "whole_" + field + ".exr");
    const std::string split = RenderBytes(dir, dir + "/part.pvtu", field, "split_" + field + ".exr");
    ASSERT_FALSE(whole.empty());
    EXPECT_TRUE(whole == split) << "field " << field << ": " << dir << "/whole_" << field << ".exr != split_"
                                << field << ".exr";
  }
}

TEST(Partition, RepartitionKeepsTheInputsGlobalIds) {
  const std::string dir = MakeTempDir("part-again");
  Grid input = Shuffled(MakeLongBox(), 11);
  WriteMesh(input, dir + "/mesh.vtu");
  RunResult r4 = Partition(dir + "/mesh.vtu", 4, dir + "/four.pvtu");
  ASSERT_EQ(r4.exitCode, 0) << r4.command << "\n" << r4.err;
  RunResult r3 = Partition(dir + "/four.pvtu", 3, dir + "/three.pvtu");
  ASSERT_EQ(r3.exitCode, 0) << r3.command << "\n" << r3.err;
  ExpectRoundTrip(input, ReadPieces(dir + "/three.pvtu"));
  const std::string whole = RenderBytes(dir, dir + "/mesh.vtu", "f", "whole.exr");
  EXPECT_TRUE(!whole.empty() && whole == RenderBytes(dir, dir + "/three.pvtu", "f", "three.exr"));
}

// VTK 9.1 at times left empty polyhedron face arrays on a merged .pvtu grid (about one process in
// five), and vtkExtractCells then crashed repartitioning it: the merged grid has none, and repeated
// repartitions all succeed.
TEST(Partition, MergedPvtuHasNoEmptyFaceArraysAndRepartitionsReliably) {
  const std::string dir = MakeTempDir("part-faces");
  WriteMesh(Shuffled(MakeLongBox(), 5), dir + "/mesh.vtu");
  RunResult r4 = Partition(dir + "/mesh.vtu", 4, dir + "/four.pvtu");
  ASSERT_EQ(r4.exitCode, 0) << r4.command << "\n" << r4.err;
  for (int k = 0; k < 5; ++k) {
    vtkSmartPointer<vtkUnstructuredGrid> grid = ReadWholeGrid(dir + "/four.pvtu", {});
    vtkIdTypeArray* faceLocations = grid->GetFaceLocations();
    EXPECT_TRUE(!faceLocations || faceLocations->GetNumberOfTuples() == grid->GetNumberOfCells());
  }
  for (int k = 0; k < 6; ++k) {
    RunResult r = Partition(dir + "/four.pvtu", 3, dir + "/three_" + std::to_string(k) + ".pvtu");
    EXPECT_EQ(r.exitCode, 0) << "run " << k << ": " << r.command << "\n" << r.err;
  }
}

TEST(Partition, PiecesAreSpatiallyCoherent) {
  // Cells in random order: contiguous runs of the file would each span the whole box.
  const std::string dir = MakeTempDir("part-coherent");
  Grid input = Shuffled(MakeLongBox(), 17);
  WriteMesh(input, dir + "/mesh.vtu");
  RunResult r = Partition(dir + "/mesh.vtu", 4, dir + "/part.pvtu");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const double whole = BoxVolume(input);
  double sum = 0;
  for (const Grid& piece : ReadPieces(dir + "/part.pvtu")) {
    double b[6];
    piece->GetBounds(b);
    EXPECT_LE(b[1] - b[0], 0.4 * 8.0) << "a piece spans too much of the box's length";
    EXPECT_LE(BoxVolume(piece), 0.4 * whole);
    sum += BoxVolume(piece);
  }
  EXPECT_LE(sum, 1.3 * whole) << "the pieces' bounding boxes overlap a lot";
}

TEST(Partition, ArraysOptionKeepsOnlyTheNamedArrays) {
  const std::string dir = MakeTempDir("part-arrays");
  WriteMesh(MakeLongBox(), dir + "/mesh.vtu");
  RunResult r = Partition(dir + "/mesh.vtu", 2, dir + "/part.pvtu", "f");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  for (const Grid& piece : ReadPieces(dir + "/part.pvtu")) {
    ASSERT_EQ(piece->GetPointData()->GetNumberOfArrays(), 1);
    EXPECT_STREQ(piece->GetPointData()->GetArrayName(0), "f");
    ASSERT_EQ(piece->GetCellData()->GetNumberOfArrays(), 1);
    EXPECT_STREQ(piece->GetCellData()->GetArrayName(0), "GlobalCellIds");
  }
  const std::string xml = ReadBytes(dir + "/part.pvtu");
  EXPECT_EQ(xml.find("Name=\"g\""), std::string::npos) << xml;
  RunResult bad = Partition(dir + "/mesh.vtu", 2, dir + "/bad.pvtu", "f,nosuch");
  EXPECT_EQ(bad.exitCode, 3) << bad.err;
  EXPECT_TRUE(IsOneLine(bad.err)) << bad.err;
  EXPECT_NE(bad.err.find("nosuch"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("mesh.vtu"), std::string::npos) << bad.err;
}

TEST(Partition, BadInputsGiveTypedErrors) {
  const std::string dir = MakeTempDir("part-bad");
  WriteMesh(MakeLongBox(), dir + "/mesh.vtu");  // 384 cells
  RunResult missing = Partition(dir + "/nope.vtu", 2, dir + "/a.pvtu");
  EXPECT_EQ(missing.exitCode, 3) << missing.err;
  EXPECT_TRUE(IsOneLine(missing.err)) << missing.err;
  EXPECT_NE(missing.err.find("nope.vtu"), std::string::npos) << missing.err;
  RunResult zero = Partition(dir + "/mesh.vtu", 0, dir + "/b.pvtu");
  EXPECT_EQ(zero.exitCode, 2) << zero.err;
  EXPECT_TRUE(IsOneLine(zero.err)) << zero.err;
  RunResult tooMany = Partition(dir + "/mesh.vtu", 385, dir + "/c.pvtu");
  EXPECT_EQ(tooMany.exitCode, 2) << tooMany.err;
  EXPECT_TRUE(IsOneLine(tooMany.err)) << tooMany.err;
  EXPECT_NE(tooMany.err.find("385"), std::string::npos) << tooMany.err;
  RunResult notPvtu = Partition(dir + "/mesh.vtu", 2, dir + "/d.vtu");
  EXPECT_EQ(notPvtu.exitCode, 2) << notPvtu.err;
  RunResult exact = Partition(dir + "/mesh.vtu", 384, dir + "/e.pvtu");  // one cell per piece is fine
  EXPECT_EQ(exact.exitCode, 0) << exact.err;
  EXPECT_EQ(PieceSources(dir + "/e.pvtu").size(), 384u);
}

}  // namespace
}  // namespace pbvr::test
