// Global cell ids and .pvtu pieces that would collide or disagree: each is an input-data error
// (exit 3, one line) that names the file or piece and the id or array, through the pbvr binary.
// Ids key the random numbers as 64 bits whose top byte numbers the children of subdivided quadratic
// cells (node/mesh/CellConversion.cpp), so an id must be an integer in [0, 2^56), and one stored as
// floating point below 2^53; two cells with one id would draw the same particles.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkTypeInt64Array.h>
#include <vtkTypeUInt64Array.h>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

// A 2x2x1 hex box (4 cells) with point field f, optionally displaced along x.
vtkSmartPointer<vtkUnstructuredGrid> SmallBox(double x0 = 0) {
  auto grid = MakeBoxMesh(Box{{x0, 0, 0}, {x0 + 1, 1, 1}}, 2, 2, 1, CubeSplit::kHex);
  AddLinearPointField(grid, "f", 0.2, {0.5, 0.2, 0.1});
  return grid;
}

template <typename Array, typename T>
void SetIds(vtkUnstructuredGrid* grid, const std::vector<T>& ids) {
  vtkNew<Array> a;
  a->SetName("GlobalCellIds");
  a->SetNumberOfTuples(grid->GetNumberOfCells());
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) a->SetValue(c, ids[size_t(c)]);
  grid->GetCellData()->AddArray(a);
}

nlohmann::json SceneFor(const std::string& mesh) {
  return {{"mesh", mesh},
          {"field", "f"},
          {"image", {{"width", 16}, {"height", 16}}},
          {"transfer_function", {{"RGBPoints", {0, 0, 0, 1, 1, 1, 0, 0}}, {"Points", {0, 0.2, 0.5, 0, 1, 0.8, 0.5, 0}}}},
          {"render", {{"passes", 2}}}};
}

// The .pvtu index naming `sources`, declaring point array f (Float64) and, where given, more
// <PDataArray> lines in <PCellData>.
void WriteIndex(const std::string& path, const std::vector<std::string>& sources, const std::string& cellArrays = "") {
  std::ofstream out(path);
  out << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
         "  <PUnstructuredGrid GhostLevel=\"0\">\n"
         "    <PPointData>\n      <PDataArray type=\"Float64\" Name=\"f\"/>\n    </PPointData>\n"
         "    <PCellData>\n" << cellArrays << "    </PCellData>\n"
         "    <PPoints>\n      <PDataArray type=\"Float32\" NumberOfComponents=\"3\"/>\n    </PPoints>\n";
  for (const std::string& s : sources) out << "    <Piece Source=\"" << s << "\"/>\n";
  out << "  </PUnstructuredGrid>\n</VTKFile>\n";
}

RunResult RenderMesh(const std::string& dir, const std::string& mesh) {
  return RenderScene(dir, SceneFor(mesh), "out.png");
}

TEST(MeshIds, RepeatedIdInOneFileNamesTheFileAndTheId) {
  const std::string dir = MakeTempDir("ids-repeat");
  auto grid = SmallBox();
  SetIds<vtkTypeInt64Array, int64_t>(grid, {10, 11, 12, 11});
  WriteMesh(grid, dir + "/m.vtu");
  ExpectError(RenderMesh(dir, "m.vtu"), 3, {"m.vtu", "cell 3", "GlobalCellIds value 11", "cell 1"});
}

TEST(MeshIds, UniqueIdsRender) {  // the control: the same file with distinct ids is fine
  const std::string dir = MakeTempDir("ids-unique");
  auto grid = SmallBox();
  SetIds<vtkTypeInt64Array, int64_t>(grid, {10, 11, 12, (int64_t(1) << 56) - 1});
  WriteMesh(grid, dir + "/m.vtu");
  const RunResult r = RenderMesh(dir, "m.vtu");
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

TEST(MeshIds, IdAtOrAbove2To56IsAnError) {
  const std::string dir = MakeTempDir("ids-big");
  auto grid = SmallBox();
  SetIds<vtkTypeUInt64Array, uint64_t>(grid, {0, 1, uint64_t(1) << 56, 3});
  WriteMesh(grid, dir + "/m.vtu");
  ExpectError(RenderMesh(dir, "m.vtu"), 3, {"m.vtu", "cell 2", "72057594037927936", "2^56"});
}

TEST(MeshIds, NegativeIdIsAnError) {
  const std::string dir = MakeTempDir("ids-negative");
  auto grid = SmallBox();
  SetIds<vtkTypeInt64Array, int64_t>(grid, {0, -5, 2, 3});
  WriteMesh(grid, dir + "/m.vtu");
  ExpectError(RenderMesh(dir, "m.vtu"), 3, {"m.vtu", "cell 1", "-5"});
}

TEST(MeshIds, FloatingPointIdsMustBeExactIntegersBelow2To53) {
  const std::string dir = MakeTempDir("ids-double");
  {
    auto grid = SmallBox();
    SetIds<vtkDoubleArray, double>(grid, {0, 1, 9007199254740992.0, 3});  // 2^53: 2^53 + 1 reads the same
    WriteMesh(grid, dir + "/big.vtu");
    ExpectError(RenderMesh(dir, "big.vtu"), 3, {"big.vtu", "cell 2", "2^53"});
  }
  {
    auto grid = SmallBox();
    SetIds<vtkFloatArray, float>(grid, {0, 1.5f, 2, 3});
    WriteMesh(grid, dir + "/fraction.vtu");
    ExpectError(RenderMesh(dir, "fraction.vtu"), 3, {"fraction.vtu", "cell 1", "1.5"});
  }
  {
    auto grid = SmallBox();
    SetIds<vtkDoubleArray, double>(grid, {0, 1, 9007199254740991.0, 3});  // 2^53 - 1: exact
    WriteMesh(grid, dir + "/ok.vtu");
    const RunResult r = RenderMesh(dir, "ok.vtu");
    EXPECT_EQ(r.exitCode, 0) << r.err;
  }
}

TEST(MeshIds, IdRepeatedAcrossPiecesNamesBothPieces) {
  const std::string dir = MakeTempDir("ids-pieces");
  auto a = SmallBox(0), b = SmallBox(1);
  SetIds<vtkTypeInt64Array, int64_t>(a, {0, 1, 2, 3});
  SetIds<vtkTypeInt64Array, int64_t>(b, {4, 5, 2, 7});
  WriteMesh(a, dir + "/a.vtu");
  WriteMesh(b, dir + "/b.vtu");
  WriteIndex(dir + "/m.pvtu", {"a.vtu", "b.vtu"}, "      <PDataArray type=\"Int64\" Name=\"GlobalCellIds\"/>\n");
  ExpectError(RenderMesh(dir, "m.pvtu"), 3, {"m.pvtu", "piece 1", "cell 2", "GlobalCellIds value 2", "piece 0"});
}

// Two ranks, each reading one piece: the repeat is found across ranks and named on every rank.
TEST(MeshIds, IdRepeatedAcrossRanksIsAnErrorOnEveryRank) {
  const std::string dir = MakeTempDir("ids-ranks");
  auto a = SmallBox(0), b = SmallBox(1);
  SetIds<vtkTypeInt64Array, int64_t>(a, {0, 1, 2, 3});
  SetIds<vtkTypeInt64Array, int64_t>(b, {4, 5, 3, 7});
  WriteMesh(a, dir + "/a.vtu");
  WriteMesh(b, dir + "/b.vtu");
  WriteIndex(dir + "/m.pvtu", {"a.vtu", "b.vtu"}, "      <PDataArray type=\"Int64\" Name=\"GlobalCellIds\"/>\n");
  WriteJson(SceneFor("m.pvtu"), dir + "/scene.json");
  const RunResult r = RunMpiBinary(PBVR_BINARY, dir, 2, {"render", dir + "/scene.json", "-o", dir + "/out.png"});
  EXPECT_EQ(r.exitCode, 3) << r.command << "\n" << r.err;
  // mpiexec adds its own lines; pbvr's error is one line, printed once.
  std::vector<std::string> lines;
  std::istringstream in(r.err);
  for (std::string line; std::getline(in, line);)
    if (line.find("pbvr: error:") != std::string::npos) lines.push_back(line);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  for (const char* part : {"m.pvtu: piece 0", "GlobalCellIds value 3", "piece 1"})
    EXPECT_NE(lines[0].find(part), std::string::npos) << part << " in: " << lines[0];
  // Distinct ids over the two ranks render.
  SetIds<vtkTypeInt64Array, int64_t>(b, {4, 5, 6, 7});
  WriteMesh(b, dir + "/b.vtu");
  const RunResult ok = RunMpiBinary(PBVR_BINARY, dir, 2, {"render", dir + "/scene.json", "-o", dir + "/out.png"});
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
}

TEST(MeshIds, PieceListedTwiceIsAnError) {
  const std::string dir = MakeTempDir("pieces-twice");
  WriteMesh(SmallBox(0), dir + "/a.vtu");
  WriteMesh(SmallBox(1), dir + "/b.vtu");
  WriteIndex(dir + "/same.pvtu", {"a.vtu", "b.vtu", "a.vtu"});
  ExpectError(RenderMesh(dir, "same.pvtu"), 3, {"same.pvtu", "piece 2", "piece 0", "a.vtu"});
  // The same file under another name (a link): still the same piece.
  std::filesystem::create_symlink(dir + "/a.vtu", dir + "/alias.vtu");
  WriteIndex(dir + "/link.pvtu", {"a.vtu", "alias.vtu"});
  ExpectError(RenderMesh(dir, "link.pvtu"), 3, {"link.pvtu", "piece 1", "alias.vtu", "piece 0"});
  // `pbvr info` reads the whole .pvtu through VTK: the same check.
  ExpectError(RunPbvr({"info", dir + "/same.pvtu"}), 3, {"same.pvtu", "piece 2"});
  // Control: distinct pieces render.
  WriteIndex(dir + "/ok.pvtu", {"a.vtu", "b.vtu"});
  const RunResult r = RenderMesh(dir, "ok.pvtu");
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

TEST(MeshIds, PiecesDisagreeingOnComponentsOrAssociationNameThePiece) {
  const std::string dir = MakeTempDir("pieces-disagree");
  auto withCellArray = [](vtkUnstructuredGrid* g, int components) {
    vtkNew<vtkDoubleArray> v;
    v->SetName("v");
    v->SetNumberOfComponents(components);
    v->SetNumberOfTuples(g->GetNumberOfCells());
    v->Fill(1.0);
    g->GetCellData()->AddArray(v);
  };
  auto a = SmallBox(0), b = SmallBox(1);
  withCellArray(a, 3);
  withCellArray(b, 2);
  WriteMesh(a, dir + "/a.vtu");
  WriteMesh(b, dir + "/b.vtu");
  WriteIndex(dir + "/components.pvtu", {"a.vtu", "b.vtu"});
  ExpectError(RenderMesh(dir, "components.pvtu"), 3, {"components.pvtu", "piece 1", "b.vtu", "'v'", "2 components", "3 components"});

  // Field f as cell data in the second piece, point data in the index and the first.
  auto c = SmallBox(1);
  c->GetPointData()->RemoveArray("f");
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  f->SetNumberOfTuples(c->GetNumberOfCells());
  f->Fill(0.5);
  c->GetCellData()->AddArray(f);
  WriteMesh(SmallBox(0), dir + "/p.vtu");
  WriteMesh(c, dir + "/q.vtu");
  WriteIndex(dir + "/association.pvtu", {"p.vtu", "q.vtu"});
  ExpectError(RenderMesh(dir, "association.pvtu"), 3, {"association.pvtu", "piece 1", "q.vtu", "'f'", "cell data", "point data"});
}

}  // namespace
}  // namespace pbvr::test
