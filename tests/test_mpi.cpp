// The real binary under mpirun: images independent of the rank count and of the split, empty ranks,
// an error on one rank ending all of them, --timings over ranks, and the reduce compositor.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kTimeoutS = 120;

RunResult RunMpi(const std::string& dir, int ranks, const std::vector<std::string>& args,
                 const std::string& stdinPath = "/dev/null", const std::string& extraEnv = "") {
  return RunMpiBinary(PBVR_BINARY, dir, ranks, args, stdinPath, extraEnv, kTimeoutS);
}

// A 4x4x2-cube box of tets (192 cells) with a linear point field f, in dir/mesh.vtu.
std::string WriteStandardMesh(const std::string& dir) {
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.4}, {0.8, 0.8, 0.4}}, 4, 4, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  WriteMesh(grid, dir + "/mesh.vtu");
  return dir + "/mesh.vtu";
}

// dir/scene.json for `mesh`: 48x48, 4 passes, fixed seed, field range from the data.
std::string WriteScene(const std::string& dir, const std::string& mesh, const std::string& name = "scene.json") {
  CameraModel cam;
  cam.position = {0.4, -2.0, 4.5};
  cam.focalPoint = {0, 0, 0};
  cam.viewAngle = 35;
  const nlohmann::json scene = StandardScene(mesh, 48, 48, cam);
  WriteJson(scene, dir + "/" + name);
  return dir + "/" + name;
}

void PartitionInto(const std::string& mesh, int pieces, const std::string& pvtu) {
  RunResult r = RunPbvr({"partition", mesh, "--pieces", std::to_string(pieces), "-o", pvtu}, {}, "", kTimeoutS);
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
}

// Renders `scene` on `ranks` ranks into dir/out; returns the image bytes ("" on failure).
std::string Render(const std::string& dir, int ranks, const std::string& scene, const std::string& out,
                   const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{"render", scene, "-o", dir + "/" + out};
  args.insert(args.end(), extra.begin(), extra.end());
  RunResult r = RunMpi(dir, ranks, args);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return r.exitCode == 0 ? ReadBytes(dir + "/" + out) : "";
}

// Lines of `err` containing `needle`.
std::vector<std::string> LinesWith(const std::string& err, const std::string& needle) {
  std::vector<std::string> lines;
  std::istringstream in(err);
  for (std::string line; std::getline(in, line);)
    if (line.find(needle) != std::string::npos) lines.push_back(line);
  return lines;
}

// Rewrites a .vtu piece without point array `name` (other arrays kept).
void DropPointArray(const std::string& path, const std::string& name) {
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName(path.c_str());
  r->Update();
  vtkUnstructuredGrid* g = r->GetOutput();
  g->GetPointData()->RemoveArray(name.c_str());
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->SetInputData(g);
  w->SetFileName(path.c_str());
  ASSERT_EQ(w->Write(), 1) << path;
}

// Expects exit code 3 within the timeout and exactly one error line, naming `culprit`.
void ExpectOneDataError(const RunResult& r, const std::string& culprit) {
  EXPECT_EQ(r.exitCode, 3) << r.command << "\n" << r.err;
  const std::vector<std::string> lines = LinesWith(r.err, "pbvr: error:");
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_NE(lines[0].find(culprit), std::string::npos) << lines[0];
}

// ---------------------------------------------------------------------------------------------
TEST(Mpi, ImageIndependentOfRankCountAndSplit) {
  const std::string dir = MakeTempDir("mpi-ranks");
  const std::string mesh = WriteStandardMesh(dir);
  PartitionInto(mesh, 4, dir + "/four.pvtu");
  const std::string vtuScene = WriteScene(dir, mesh, "vtu.json");
  const std::string pvtuScene = WriteScene(dir, dir + "/four.pvtu", "pvtu.json");
  const std::string reference = Render(dir, 1, vtuScene, "vtu_1.exr");
  ASSERT_FALSE(reference.empty());
  for (int p = 1; p <= 4; ++p) {
    if (p > 1) {
      EXPECT_TRUE(Render(dir, p, vtuScene, "vtu_" + std::to_string(p) + ".exr") == reference)
          << ".vtu on " << p << " ranks differs from 1 rank (" << dir << ")";
    }
    EXPECT_TRUE(Render(dir, p, pvtuScene, "pvtu_" + std::to_string(p) + ".exr") == reference)
        << "4-piece .pvtu on " << p << " ranks differs from the .vtu on 1 rank (" << dir << ")";
  }
}

// render.opacity "rays": each rank sums its own cells' optical depth in fixed point, rank 0 adds
// the ranks' sums, so the image is the same bytes for any rank count and split.
TEST(Mpi, ProjectedOpacityIndependentOfRankCountAndSplit) {
  const std::string dir = MakeTempDir("mpi-opacity");
  const std::string mesh = WriteStandardMesh(dir);
  PartitionInto(mesh, 4, dir + "/four.pvtu");
  const std::string vtuScene = WriteScene(dir, mesh, "vtu.json");
  const std::string pvtuScene = WriteScene(dir, dir + "/four.pvtu", "pvtu.json");
  const std::vector<std::string> rays{"--opacity", "rays"};
  const std::string reference = Render(dir, 1, vtuScene, "vtu_1.exr", rays);
  ASSERT_FALSE(reference.empty());
  EXPECT_FALSE(reference == Render(dir, 1, vtuScene, "passes_1.exr", {"--opacity", "passes"}))
      << "the opacity made no difference";
  EXPECT_TRUE(reference == Render(dir, 1, vtuScene, "auto_1.exr")) << "the default \"auto\" is not \"rays\" here";
  for (int p : {2, 3}) {
    EXPECT_TRUE(Render(dir, p, vtuScene, "vtu_" + std::to_string(p) + ".exr", rays) == reference)
        << ".vtu on " << p << " ranks differs from 1 rank (" << dir << ")";
    EXPECT_TRUE(Render(dir, p, pvtuScene, "pvtu_" + std::to_string(p) + ".exr", rays) == reference)
        << "4-piece .pvtu on " << p << " ranks differs from the .vtu on 1 rank (" << dir << ")";
  }
  // Error-target mode: each rank estimates its own tile's error with the summed optical depth, so
  // the ranks stop after the same passes, with tiles too.
  const std::vector<std::string> target{"--opacity", "rays", "--target-error", "1", "--passes", "4096"};
  for (int tiles : {0, 8}) {
    nlohmann::json doc = nlohmann::json::parse(ReadBytes(pvtuScene));
    doc["render"]["converged_tiles"] = tiles;
    WriteJson(doc, dir + "/tiles.json");
    const std::string one = Render(dir, 1, dir + "/tiles.json", "target_1.exr", target);
    ASSERT_FALSE(one.empty());
    EXPECT_FALSE(one == reference) << "the target made no difference";
    for (int p : {2, 3})
      EXPECT_TRUE(Render(dir, p, dir + "/tiles.json", "target_" + std::to_string(p) + ".exr", target) == one)
          << "tiles " << tiles << ": "
          << "error-target mode on " << p << " ranks differs from 1 rank (" << dir << ")";
  }
}

TEST(Mpi, FourAndEightPieceSplitsGiveTheSameImage) {
  const std::string dir = MakeTempDir("mpi-split");
  const std::string mesh = WriteStandardMesh(dir);
  PartitionInto(mesh, 4, dir + "/four.pvtu");
  PartitionInto(mesh, 8, dir + "/eight.pvtu");
  const std::string four = Render(dir, 2, WriteScene(dir, dir + "/four.pvtu", "four.json"), "four.exr");
  const std::string eight = Render(dir, 3, WriteScene(dir, dir + "/eight.pvtu", "eight.json"), "eight.exr");
  ASSERT_FALSE(four.empty());
  EXPECT_TRUE(four == eight) << dir;
}

TEST(Mpi, MoreRanksThanCellsLeavesSomeRanksEmpty) {
  const std::string dir = MakeTempDir("mpi-empty");
  auto grid = MakeBoxMesh(Box{{-0.8, -0.2, -0.2}, {0.8, 0.2, 0.2}}, 4, 1, 1, CubeSplit::kHex);  // 4 cells
  AddLinearPointField(grid, "f", 0.0, {0.6, 0.3, 1.0});
  WriteMesh(grid, dir + "/mesh.vtu");
  PartitionInto(dir + "/mesh.vtu", 4, dir + "/four.pvtu");
  const std::string vtuScene = WriteScene(dir, dir + "/mesh.vtu", "vtu.json");
  const std::string one = Render(dir, 1, vtuScene, "one.exr");
  ASSERT_FALSE(one.empty());
  EXPECT_TRUE(Render(dir, 5, vtuScene, "five.exr") == one) << dir;
  EXPECT_TRUE(Render(dir, 5, WriteScene(dir, dir + "/four.pvtu", "pvtu.json"), "five_pvtu.exr") == one) << dir;
}

TEST(Mpi, PieceWithoutTheFieldFailsOnItsRankAndEndsAllRanks) {
  const std::string dir = MakeTempDir("mpi-nofield");
  PartitionInto(WriteStandardMesh(dir), 4, dir + "/four.pvtu");
  DropPointArray(dir + "/four_2.vtu", "f");  // only rank 2 of 4 reads piece 2
  RunResult r = RunMpi(dir, 4, {"render", WriteScene(dir, dir + "/four.pvtu"), "-o", dir + "/x.exr"});
  ExpectOneDataError(r, "four_2.vtu");
  EXPECT_NE(r.err.find("'f'"), std::string::npos) << r.err;
  EXPECT_FALSE(FileExists(dir + "/x.exr"));
}

TEST(Mpi, TruncatedOrMissingPieceEndsAllRanks) {
  const std::string dir = MakeTempDir("mpi-trunc");
  PartitionInto(WriteStandardMesh(dir), 4, dir + "/four.pvtu");
  const std::string scene = WriteScene(dir, dir + "/four.pvtu");
  const std::string piece = dir + "/four_2.vtu";
  const std::string bytes = ReadBytes(piece);
  WriteText(piece, bytes.substr(0, bytes.size() / 2));
  ExpectOneDataError(RunMpi(dir, 4, {"render", scene, "-o", dir + "/t.exr"}), "four_2.vtu");
  std::filesystem::remove(piece);
  ExpectOneDataError(RunMpi(dir, 3, {"render", scene, "-o", dir + "/m.exr"}), "four_2.vtu");
}

// The OpenCL runtime is loaded before MPI_Init; a machine with no ICD still gets one typed error.
TEST(Mpi, NoOpenClPlatformIsOneDeviceErrorOnAllRanks) {
  const std::string dir = MakeTempDir("mpi-noicd");
  std::filesystem::create_directories(dir + "/no-vendors");
  for (const char* command : {"demo", "serve"}) {
    std::vector<std::string> args{command};
    if (std::string(command) == "serve") args.push_back(WriteScene(dir, WriteStandardMesh(dir)));
    else args.insert(args.end(), {"-o", dir + "/d.png"});
    RunResult r = RunMpi(dir, 2, args, "/dev/null", "OCL_ICD_VENDORS=" + Quote(dir + "/no-vendors"));
    EXPECT_EQ(r.exitCode, 4) << r.command << "\n" << r.err;
    const std::vector<std::string> lines = LinesWith(r.err, "pbvr: error:");
    ASSERT_EQ(lines.size(), 1u) << r.err;
    EXPECT_NE(lines[0].find("no OpenCL platform found"), std::string::npos) << lines[0];
    EXPECT_EQ(r.err.find("internal"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(FileExists(dir + "/d.png"));
}

TEST(Mpi, TimingsCoverAllRanksAndReduceCompositorMatches) {
  const std::string dir = MakeTempDir("mpi-timings");
  PartitionInto(WriteStandardMesh(dir), 4, dir + "/four.pvtu");
  const std::string scene = WriteScene(dir, dir + "/four.pvtu");
  const int ranks = 3;
  const std::string a = Render(dir, ranks, scene, "rs.exr", {"--timings", dir + "/t.json"});
  ASSERT_FALSE(a.empty());
  const nlohmann::json t = nlohmann::json::parse(ReadBytes(dir + "/t.json"));
  EXPECT_EQ(t.at("ranks").get<int>(), ranks);
  EXPECT_EQ(t.at("compositor").get<std::string>(), "reduce-scatter");
  for (const char* stage : {"read", "setup", "generate+project", "composite+average", "composite", "average",
                            "gather", "write"}) {
    ASSERT_TRUE(t.at("stages_seconds").contains(stage)) << stage << "\n" << t.dump(2);
    const nlohmann::json& s = t["stages_seconds"][stage];
    const double mn = s.at("min"), mean = s.at("mean"), mx = s.at("max");
    EXPECT_GE(mn, 0.0) << stage;
    EXPECT_LE(mn, mean) << stage;
    EXPECT_LE(mean, mx) << stage;
  }
  // frame_seconds: the slowest rank's wall time after its read, made of the frame's stages.
  double stagesAfterRead = 0;
  for (const char* stage : {"setup", "generate+project", "composite+average", "gather", "write"})
    stagesAfterRead += t["stages_seconds"][stage]["max"].get<double>();
  const double frame = t.at("frame_seconds");
  EXPECT_GE(frame, t["stages_seconds"]["generate+project"]["max"].get<double>());
  EXPECT_LE(frame, stagesAfterRead + 0.1);
  const std::string b = Render(dir, ranks, scene, "r.exr", {"--compositor", "reduce", "--timings", dir + "/r.json"});
  EXPECT_TRUE(a == b) << "--compositor reduce differs from reduce-scatter (" << dir << ")";
  EXPECT_EQ(nlohmann::json::parse(ReadBytes(dir + "/r.json")).at("compositor").get<std::string>(), "reduce");
}

TEST(Mpi, ServeOnThreeRanksMatchesRenderAndABadRequestEndsAllRanks) {
  const std::string dir = MakeTempDir("mpi-serve");
  const std::string scene = WriteScene(dir, WriteStandardMesh(dir));
  nlohmann::json doc = nlohmann::json::parse(ReadBytes(scene));
  CameraModel side;
  side.position = {4.0, 1.5, 1.0};
  doc["camera"] = side.ToJson();
  const std::string sideScene = dir + "/side.json";
  WriteJson(doc, sideScene);
  const nlohmann::json a = {{"output", dir + "/a.exr"}}, b = {{"output", dir + "/b.exr"}, {"camera", side.ToJson()}};
  WriteText(dir + "/good.jsonl", a.dump() + "\n" + b.dump() + "\n" + a.dump() + "\n");
  RunResult r = RunMpi(dir, 3, {"serve", scene}, dir + "/good.jsonl");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 4) << "one ready line and one answer per request:\n" << r.out;
  EXPECT_TRUE(ReadBytes(dir + "/a.exr") == Render(dir, 1, scene, "one.exr")) << dir;
  EXPECT_TRUE(ReadBytes(dir + "/b.exr") == Render(dir, 1, sideScene, "side.exr")) << dir;

  WriteText(dir + "/bad.jsonl", b.dump() + "\n{\"output\": \"" + dir + "/c.exr\", \"render\": {\"seed\": -1}}\n");
  RunResult bad = RunMpi(dir, 3, {"serve", scene}, dir + "/bad.jsonl");
  EXPECT_EQ(bad.exitCode, 2) << bad.command << "\n" << bad.err;
  const std::vector<std::string> lines = LinesWith(bad.err, "pbvr: error:");
  ASSERT_EQ(lines.size(), 1u) << bad.err;
  EXPECT_NE(lines[0].find("request 2: render.seed"), std::string::npos) << lines[0];
  EXPECT_FALSE(FileExists(dir + "/c.exr"));
}

TEST(Mpi, EmptyImageRowsAreNotExchanged) {
  const std::string dir = MakeTempDir("mpi-empty-rows");
  CameraModel cam;
  cam.position = {0.0, -1.6, 4.5};
  cam.focalPoint = {0.0, -1.6, 0.0};  // the mesh sits in the upper rows of the image
  cam.viewAngle = 45;
  nlohmann::json doc = StandardScene(WriteStandardMesh(dir), 64, 64, cam);
  const std::string scene = dir + "/scene.json";
  WriteJson(doc, scene);
  const std::string one = Render(dir, 1, scene, "one.exr");
  const std::string two = Render(dir, 2, scene, "two.exr", {"--timings", dir + "/t.json"});
  ASSERT_FALSE(one.empty());
  EXPECT_TRUE(one == two) << dir;
  const Image img = ReadImage(dir + "/two.exr");
  int first = img.height, last = -1;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (img.At(x, y, 3) > 0) first = std::min(first, y), last = std::max(last, y);
  ASSERT_LE(first, last) << "nothing rendered";
  ASSERT_LT(last - first + 1, img.height * 6 / 10) << "the test needs a mesh covering few rows";
  const nlohmann::json t = nlohmann::json::parse(ReadBytes(dir + "/t.json"));
  const uint64_t passes = t.at("passes"), sent = t.at("bytes_sent");
  // Two ranks: each sends the other its half of the image unless empty, then rank 1 its averaged tile.
  const uint64_t gather = 64 * 32 * 4 * sizeof(float), full = 64 * 64 * passes * 8 + gather;
  const uint64_t bound = uint64_t(last - first + 1) * 64 * passes * 8 + gather;  // the non-empty rows only
  EXPECT_LE(sent, bound) << "sent " << sent << " bytes; a full exchange is " << full;
  EXPECT_LT(sent, full * 6 / 10);
}

// Averaging and the gather cover only the pixels some batch reached; rank 0 fills the rest with
// the background. The mesh in the upper rows, a coloured background: the image is the same bytes
// on 1, 2 and 3 ranks and with the reduce compositor (which averages every pixel), the empty
// pixels are the background, and 2 ranks send no more than the covered rows' fragments and
// averaged pixels.
TEST(Mpi, OnlyCoveredPixelsAreAveragedAndGathered) {
  const std::string dir = MakeTempDir("mpi-covered");
  CameraModel cam;
  cam.position = {0.0, -1.6, 4.5};
  cam.focalPoint = {0.0, -1.6, 0.0};
  cam.viewAngle = 45;
  nlohmann::json doc = StandardScene(WriteStandardMesh(dir), 64, 64, cam);
  doc["image"]["background"] = {0.2, 0.5, 1.0};
  const std::string scene = dir + "/scene.json";
  WriteJson(doc, scene);
  const std::string one = Render(dir, 1, scene, "one.exr");
  ASSERT_FALSE(one.empty());
  EXPECT_TRUE(Render(dir, 2, scene, "two.exr", {"--timings", dir + "/t.json"}) == one) << dir;
  EXPECT_TRUE(Render(dir, 3, scene, "three.exr") == one) << dir;
  EXPECT_TRUE(Render(dir, 3, scene, "reduce.exr", {"--compositor", "reduce"}) == one) << dir;
  const Image img = ReadImage(dir + "/two.exr");
  int first = img.height, last = -1;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (img.At(x, y, 3) > 0) {
        first = std::min(first, y), last = std::max(last, y);
      } else {
        EXPECT_NEAR(img.At(x, y, 0), 0.2, 1e-7) << x << "," << y;
        EXPECT_NEAR(img.At(x, y, 1), 0.5, 1e-7) << x << "," << y;
        EXPECT_NEAR(img.At(x, y, 2), 1.0, 1e-7) << x << "," << y;
      }
  ASSERT_LE(first, last) << "nothing rendered";
  ASSERT_LT(last, img.height / 2) << "the test needs a mesh in the upper half (rank 0's tile on 2 ranks)";
  const nlohmann::json t = nlohmann::json::parse(ReadBytes(dir + "/t.json"));
  const uint64_t passes = t.at("passes"), sent = t.at("bytes_sent");
  // Rank 1 owns the empty lower half: it sends rank 0 its fragments of the covered rows only, and
  // gathers nothing (before, its whole averaged tile: 64 x 32 x 4 floats).
  EXPECT_LE(sent, uint64_t(last - first + 1) * 64 * passes * 8) << dir;
}

}  // namespace
}  // namespace pbvr::test
