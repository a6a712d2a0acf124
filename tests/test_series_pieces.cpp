// A .pvd series whose step .pvtu lists a piece twice, or whose index and pieces disagree on an
// array's components, is an input-data error naming the step file and the piece, as the same
// .pvtu read alone is (the .pvd path runs the same piece-consistency check, PieceConsistency.h).
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

// A 3-step .pvd of 2-piece .pvtu steps (one mesh, a field per step) and its scene.
std::string MakeSeries(const std::string& tag) {
  const std::string dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.6, -0.5, -0.4}, {0.6, 0.5, 0.4}}, 3, 3, 2, CubeSplit::kSixTets);
  std::string pvd = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
  for (int k = 0; k < 3; ++k) {
    AddLinearPointField(grid, "f", 0.1 * k, {0.5 + 0.4 * k, 0.3 - 0.2 * k, 1.0});
    WritePvtu(grid, dir + "/step_" + std::to_string(k) + ".pvtu", 2);
    pvd += "  <DataSet timestep=\"" + std::to_string(k) + "\" part=\"0\" file=\"step_" + std::to_string(k) + ".pvtu\"/>\n";
  }
  WriteText(dir + "/series.pvd", pvd + "</Collection>\n</VTKFile>\n");
  CameraModel cam;
  cam.position = {0.4, 0.3, 4};
  nlohmann::json s = StandardScene("series.pvd", 24, 20, cam);
  s["render"]["passes"] = 2;
  WriteJson(s, dir + "/series.json");
  return dir;
}

// `text` with its first `from` replaced by `to` (which must be there).
std::string Replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

RunResult RenderStep(const std::string& dir, const std::string& step) {
  return RunPbvr({"render", dir + "/series.json", "--time", step, "-o", dir + "/f_%d.png"});
}

// The whole series: the frames before the bad step are written (one line each), then the error.
void ExpectSeriesFails(const std::string& dir, const std::string& message) {
  const RunResult r = RunPbvr({"render", dir + "/series.json", "--time", "all", "-o", dir + "/f_%d.png"});
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("pbvr: error: " + dir + message), std::string::npos) << r.err;
}

TEST(SeriesPieces, StepListingAPieceTwiceNamesTheStepAndThePiece) {
  const std::string dir = MakeSeries("series-twice");
  const RunResult good = RunPbvr({"render", dir + "/series.json", "--time", "all", "-o", dir + "/f_%d.png"});
  ASSERT_EQ(good.exitCode, 0) << "control: the good series renders: " << good.err;
  const std::string step = dir + "/step_1.pvtu";
  WriteText(step, Replaced(ReadBytes(step), "step_1_1.vtu", "step_1_0.vtu"));
  ExpectError(RenderStep(dir, "1"), 3, {"step_1.pvtu", "piece 1", "piece 0", "step_1_0.vtu", "listed once"});
  ExpectSeriesFails(dir, "/step_1.pvtu: piece 1");
  // On two ranks too (each reads only its pieces, but every rank checks the step's list).
  // mpiexec adds lines of its own: pbvr's error is one line, printed once.
  const RunResult two = RunMpiBinary(PBVR_BINARY, dir, 2, {"render", dir + "/series.json", "--time", "1", "-o", dir + "/g.png"});
  EXPECT_EQ(two.exitCode, 3) << two.err;
  std::vector<std::string> lines;
  std::istringstream in(two.err);
  for (std::string line; std::getline(in, line);)
    if (line.find("pbvr: error:") != std::string::npos) lines.push_back(line);
  ASSERT_EQ(lines.size(), 1u) << two.err;
  EXPECT_NE(lines[0].find("step_1.pvtu: piece 1"), std::string::npos) << lines[0];
}

TEST(SeriesPieces, StepWhoseIndexAndPiecesDisagreeOnComponentsNamesThePiece) {
  const std::string dir = MakeSeries("series-components");
  const std::string step = dir + "/step_2.pvtu";
  // The index declares f with 2 components; its pieces hold 1.
  WriteText(step, Replaced(ReadBytes(step), "Name=\"f\" NumberOfComponents=\"1\"", "Name=\"f\" NumberOfComponents=\"2\""));
  ExpectError(RenderStep(dir, "2"), 3, {"step_2.pvtu", "piece 0", "step_2_0.vtu", "'f'", "1 component", "2 components"});
  ExpectSeriesFails(dir, "/step_2.pvtu: piece 0");
}

}  // namespace
}  // namespace pbvr::test
