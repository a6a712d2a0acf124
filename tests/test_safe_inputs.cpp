// Hostile inputs and outputs: no output ever replaces an input (scene, mesh, .pvtu pieces, preset,
// images compared), a failed write leaves the old file whole, the command line's values obey the
// scene file's rules and caps, bad input never exits 1, compare refuses NaN images, and serve
// limits its request line. Each refusal is one line on stderr with exit code 2 (3 for data).
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include <OpenImageIO/imagebuf.h>

#include "cli/ServeJob.h"
#include "common/SafeOutput.h"
#include "node/mesh/MeshFiles.h"
#include "pbvr/Error.hpp"
#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

namespace fs = std::filesystem;

// The names in `dir` (no temporary left behind by a failed write).
std::vector<std::string> Names(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// ---------------------------------------------------------------------------------------------
// common/SafeOutput.h in the process.

TEST(SafeOutput, SameFileFollowsLinksAndKnowsHardLinks) {
  const std::string d = MakeTempDir("same");
  WriteText(d + "/a", "a");
  WriteText(d + "/b", "a");
  fs::create_symlink("a", d + "/link");
  fs::create_hard_link(d + "/a", d + "/hard");
  EXPECT_TRUE(SameFile(d + "/a", d + "/link"));
  EXPECT_TRUE(SameFile(d + "/hard", d + "/a"));
  EXPECT_TRUE(SameFile(d + "/./a", d + "/a"));
  EXPECT_FALSE(SameFile(d + "/a", d + "/b"));           // equal bytes, another file
  EXPECT_FALSE(SameFile(d + "/missing", d + "/missing"));  // a file to be made is no input
  EXPECT_TRUE(SamePath(d + "/missing", d + "/../" + fs::path(d).filename().string() + "/missing"));
  EXPECT_THROW(RefuseInput(d + "/link", {d + "/b", d + "/a"}, "output"), UsageError);
  EXPECT_NO_THROW(RefuseInput(d + "/new", {d + "/a"}, "output"));
}

TEST(SafeOutput, FailedWriteLeavesTheOldFileWholeAndNoTemporary) {
  const std::string d = MakeTempDir("replace");
  const std::string target = d + "/out.png";
  WriteText(target, "old bytes");
  const std::vector<std::string> before = Names(d);
  std::string tempSeen;
  const std::string why = WriteReplacing(target, [&](const std::string& temp) {
    tempSeen = temp;
    WriteText(temp, "half");
    return std::string("disk full");
  });
  EXPECT_EQ(why, "disk full");
  EXPECT_EQ(ReadBytes(target), "old bytes");
  EXPECT_EQ(Names(d), before) << "temporary left behind";
  EXPECT_EQ(fs::path(tempSeen).extension(), ".png") << "the temporary keeps the extension: " << tempSeen;
  EXPECT_EQ(fs::path(tempSeen).parent_path(), fs::path(d)) << "the temporary lies next to the target";
  EXPECT_THROW(WriteReplacing(target, [](const std::string& temp) -> std::string {
                 WriteText(temp, "half");
                 throw std::runtime_error("writer failed");
               }),
               std::runtime_error);
  EXPECT_EQ(ReadBytes(target), "old bytes");
  EXPECT_EQ(Names(d), before);
  EXPECT_EQ(WriteTextReplacing(target, "new bytes"), "");
  EXPECT_EQ(ReadBytes(target), "new bytes");
  EXPECT_EQ(Names(d), before);
  fs::create_directory(d + "/adir");
  EXPECT_NE(WriteTextReplacing(d + "/adir", "x").find("directory"), std::string::npos);
  EXPECT_NE(OutputPathProblem(d + "/adir").find("directory"), std::string::npos);
  EXPECT_NE(OutputPathProblem(d + "/nodir/x.png").find("no such directory"), std::string::npos);
  EXPECT_EQ(OutputPathProblem(d + "/x.png"), "");
}

TEST(SafeOutput, WritesThroughALinkAndKeepsThePermissions) {
  const std::string d = MakeTempDir("through");
  WriteText(d + "/target.json", "old");
  ::chmod((d + "/target.json").c_str(), 0640);
  fs::create_symlink("target.json", d + "/link.json");
  ASSERT_EQ(WriteTextReplacing(d + "/link.json", "new"), "");
  EXPECT_TRUE(fs::is_symlink(d + "/link.json"));
  EXPECT_EQ(ReadBytes(d + "/target.json"), "new");
  struct stat st;
  ASSERT_EQ(::stat((d + "/target.json").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
}

TEST(SafeOutput, MeshFilesListThePiecesOfAPvtu) {
  const std::string d = MakeTempDir("meshfiles");
  WriteText(d + "/m.pvtu", "<VTKFile><PUnstructuredGrid>\n<Piece Source=\"m_0.vtu\"/>\n"
                           "<Piece\n  Source=\"sub/a&amp;b.vtu\"/>\n<Piece Source=\"/abs/p.vtu\"/></PUnstructuredGrid></VTKFile>\n");
  EXPECT_EQ(MeshFiles(d + "/m.pvtu"),
            (std::vector<std::string>{d + "/m.pvtu", d + "/m_0.vtu", d + "/sub/a&b.vtu", "/abs/p.vtu"}));
  EXPECT_EQ(MeshFiles(d + "/m.vtu"), std::vector<std::string>{d + "/m.vtu"});
  EXPECT_EQ(MeshFiles(d + "/missing.pvtu"), std::vector<std::string>{d + "/missing.pvtu"});
}

// ---------------------------------------------------------------------------------------------
// The command line.

// A small scene: mesh.vtu (a box of tets, field f), scene.json (24x24 pixels, 2 passes), a
// ParaView preset cmap.json that the scene uses, and part.pvtu with two pieces of the same mesh.
struct SceneDir {
  std::string dir, scene, mesh;
  nlohmann::json doc;
};

SceneDir MakeSceneDir(const std::string& tag) {
  SceneDir d;
  d.dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.5}, {0.8, 0.8, 0.5}}, 3, 3, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  d.mesh = d.dir + "/mesh.vtu";
  WriteMesh(grid, d.mesh);
  WritePvtu(grid, d.dir + "/part.pvtu", 2);
  WriteText(d.dir + "/cmap.json", R"([{"Name": "two", "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0]}])");
  CameraModel cam;
  cam.position = {0.3, 0.2, 5};
  d.doc = StandardScene("mesh.vtu", 24, 24, cam);
  d.doc["render"]["passes"] = 2;
  d.doc["transfer_function"].erase("RGBPoints");
  d.doc["transfer_function"]["preset"] = "cmap.json";
  d.scene = d.dir + "/scene.json";
  WriteJson(d.doc, d.scene);
  return d;
}

// The bytes of `paths`, to show they are untouched.
std::vector<std::string> Snapshot(const std::vector<std::string>& paths) {
  std::vector<std::string> bytes;
  for (const std::string& p : paths) bytes.push_back(ReadBytes(p));
  return bytes;
}

TEST(CliSafeInputs, RenderOutputsNeverReplaceTheSceneMeshOrPreset) {
  const SceneDir d = MakeSceneDir("in-render");
  const std::vector<std::string> inputs{d.scene, d.mesh, d.dir + "/cmap.json"};
  const auto before = Snapshot(inputs);
  const std::string ok = d.dir + "/ok.png";
  // --timings onto the scene, the mesh or the preset
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", d.scene}), 2, {"--timings", "scene.json", "input"});
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", d.mesh}), 2, {"--timings", "mesh.vtu", "input"});
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", d.dir + "/cmap.json"}), 2, {"--timings", "cmap.json"});
  // an image path that is a symbolic or a hard link to the mesh
  fs::create_symlink("mesh.vtu", d.dir + "/link.png");
  fs::create_hard_link(d.mesh, d.dir + "/hard.exr");
  ExpectError(RunPbvr({"render", d.scene, "-o", d.dir + "/link.png"}), 2, {"output", "link.png", "mesh.vtu"});
  ExpectError(RunPbvr({"render", d.scene, "-o", d.dir + "/hard.exr"}), 2, {"output", "hard.exr", "mesh.vtu"});
  ExpectError(RunPbvr({"raycast", d.scene, "-o", d.dir + "/link.png"}), 2, {"output", "link.png", "mesh.vtu"});
  // a scene file named like the image it renders by default (stem + .png in the current directory)
  fs::copy_file(d.scene, d.dir + "/self.png");
  const std::string self = ReadBytes(d.dir + "/self.png");
  ExpectError(RunPbvr({"render", "self.png"}, {}, d.dir), 2, {"self.png", "input"});
  EXPECT_EQ(ReadBytes(d.dir + "/self.png"), self);
  EXPECT_EQ(Snapshot(inputs), before);
  EXPECT_FALSE(FileExists(ok)) << "a refused render wrote its image";
}

TEST(CliSafeInputs, RenderOutputsNeverReplaceAPiece) {
  const SceneDir d = MakeSceneDir("in-pieces");
  nlohmann::json doc = d.doc;
  doc["mesh"] = "part.pvtu";
  WriteJson(doc, d.dir + "/pscene.json");
  const std::vector<std::string> pieces{d.dir + "/part.pvtu", d.dir + "/part_0.vtu", d.dir + "/part_1.vtu"};
  const auto before = Snapshot(pieces);
  fs::create_symlink("part_1.vtu", d.dir + "/piece.exr");
  ExpectError(RunPbvr({"render", d.dir + "/pscene.json", "-o", d.dir + "/piece.exr"}), 2, {"output", "part_1.vtu"});
  ExpectError(RunPbvr({"render", d.dir + "/pscene.json", "-o", d.dir + "/ok.exr", "--timings", d.dir + "/part_0.vtu"}),
              2, {"--timings", "part_0.vtu"});
  EXPECT_EQ(Snapshot(pieces), before);
  RunResult good = RunPbvr({"render", d.dir + "/pscene.json", "-o", d.dir + "/ok.exr"});  // control
  EXPECT_EQ(good.exitCode, 0) << good.err;
}

TEST(CliSafeInputs, TimingsPathIsCheckedBeforeRendering) {
  const SceneDir d = MakeSceneDir("in-timings");
  const std::string ok = d.dir + "/ok.png";
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", d.dir + "/no/such/t.json"}), 2,
              {"--timings", "no such directory"});
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", ok}), 2, {"--timings", "output image"});
  fs::create_directory(d.dir + "/t.json");
  ExpectError(RunPbvr({"render", d.scene, "-o", ok, "--timings", d.dir + "/t.json"}), 2, {"--timings", "directory"});
  ExpectError(RunPbvr({"demo", "-o", ok, "--timings", d.dir + "/no/t.json"}), 2, {"--timings"});
  EXPECT_FALSE(FileExists(ok));
}

TEST(CliSafeInputs, CompareDiffNeverReplacesAnImageCompared) {
  const SceneDir d = MakeSceneDir("in-compare");
  const std::string a = d.dir + "/a.png", b = d.dir + "/b.png";
  ASSERT_EQ(RunPbvr({"render", d.scene, "-o", a}).exitCode, 0);
  ASSERT_EQ(RunPbvr({"render", d.scene, "-o", b, "--seed", "7"}).exitCode, 0);
  const auto before = Snapshot({a, b});
  ExpectError(RunPbvr({"compare", a, b, "--diff", a}), 2, {"--diff", "a.png", "input"});
  fs::create_symlink("b.png", d.dir + "/d.png");
  ExpectError(RunPbvr({"compare", a, b, "--diff", d.dir + "/d.png"}), 2, {"--diff", "b.png"});
  ExpectError(RunPbvr({"compare", a, b, "--diff", d.dir + "/no/d.png"}), 2, {"--diff", "no such directory"});
  EXPECT_EQ(Snapshot({a, b}), before);
  RunResult r = RunPbvr({"compare", a, b, "--diff", d.dir + "/diff.png"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(FileExists(d.dir + "/diff.png"));
}

TEST(PartitionSafeInputs, PiecesNeverReplaceTheInput) {
  const SceneDir d = MakeSceneDir("in-partition");
  const std::vector<std::string> files{d.dir + "/part.pvtu", d.dir + "/part_0.vtu", d.dir + "/part_1.vtu", d.mesh};
  const auto before = Snapshot(files);
  // a piece onto its own .pvtu: part_0.vtu would be written over itself
  ExpectError(RunPbvr({"partition", d.dir + "/part_0.vtu", "--pieces", "2", "-o", d.dir + "/part.pvtu"}), 2,
              {"part_0.vtu", "input"});
  // a .pvtu onto itself, and onto a name whose pieces are its own
  ExpectError(RunPbvr({"partition", d.dir + "/part.pvtu", "--pieces", "3", "-o", d.dir + "/part.pvtu"}), 2,
              {"part.pvtu", "input"});
  fs::create_symlink("mesh.vtu", d.dir + "/m_1.vtu");
  ExpectError(RunPbvr({"partition", d.mesh, "--pieces", "2", "-o", d.dir + "/m.pvtu"}), 2, {"m_1.vtu", "mesh.vtu"});
  EXPECT_EQ(Snapshot(files), before);
  RunResult r = RunPbvr({"partition", d.dir + "/part.pvtu", "--pieces", "3", "-o", d.dir + "/re.pvtu"});  // control
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

TEST(ServeSafeInputs, RequestOutputsNeverReplaceAnInput) {
  const SceneDir d = MakeSceneDir("in-serve");
  const auto before = Snapshot({d.scene, d.mesh});
  fs::create_symlink("mesh.vtu", d.dir + "/link.exr");
  fs::copy_file(d.scene, d.dir + "/scene.exr");
  // (scene, the second request's output): a link to the mesh; the scene file itself
  const std::vector<std::pair<std::string, std::string>> cases = {{d.scene, d.dir + "/link.exr"},
                                                                  {d.dir + "/scene.exr", d.dir + "/scene.exr"}};
  for (const auto& [scene, bad] : cases) {
    const std::string first = d.dir + "/first.png";
    WriteText(d.dir + "/req.jsonl", nlohmann::json{{"output", first}}.dump() + "\n" +
                                        nlohmann::json{{"output", bad}}.dump() + "\n");
    RunResult r = RunPbvr({"serve", scene}, {}, "", 240, d.dir + "/req.jsonl");
    ExpectError(r, 2, {"request 2", "output", "input"});
    EXPECT_TRUE(FileExists(first)) << "the request before the bad one was not rendered";
  }
  EXPECT_EQ(Snapshot({d.scene, d.mesh}), before);
}

// ---------------------------------------------------------------------------------------------
// Failed writes leave the old file whole. The cases need permissions that bind: as root they run
// as nobody (setpriv), in a directory nobody may read.

// `pbvr args...` as an unprivileged user in `dir` (the current directory), with HOME there.
RunResult RunUnprivileged(const std::string& dir, const std::vector<std::string>& args) {
  std::ostringstream cmd;  // (not "literal" + std::string: GCC 12 warns falsely, -Wrestrict)
  cmd << "cd " << Quote(dir) << " && env HOME=" << Quote(dir + "/home")
      << " OMPI_MCA_ess_singleton_isolated=1 POCL_MAX_PTHREAD_COUNT=1 ";
  if (::geteuid() == 0) cmd << "setpriv --reuid=65534 --regid=65534 --clear-groups ";
  cmd << "timeout -k 10 200 " << Quote(PBVR_BINARY);
  for (const std::string& a : args) cmd << " " << Quote(a);
  RunResult r;
  r.command = cmd.str();
  cmd << " >" << Quote(dir + "/run.out") << " 2>" << Quote(dir + "/run.err");
  const int status = std::system(cmd.str().c_str());
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadBytes(dir + "/run.out");
  r.err = ReadBytes(dir + "/run.err");
  return r;
}

class CliFailedWrite : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() == 0 && std::system("command -v setpriv >/dev/null 2>&1") != 0)
      GTEST_SKIP() << "root without setpriv: permissions do not bind";
    // A build inside a folder only root may enter (a mktemp -d clone is 0700) cannot be run as nobody.
    if (::geteuid() == 0 &&
        std::system(("setpriv --reuid=65534 --regid=65534 --clear-groups test -x " + Quote(PBVR_BINARY)).c_str()) != 0)
      GTEST_SKIP() << "the pbvr binary is not reachable by an unprivileged user (a parent folder is private)";
    d_ = MakeSceneDir("failed-write");
    fs::permissions(d_.dir, fs::perms::all);  // nobody may read and write here
    fs::create_directory(d_.dir + "/home");
    fs::permissions(d_.dir + "/home", fs::perms::all);
    fs::create_directory(d_.dir + "/ro");
    for (const auto& f : fs::directory_iterator(d_.dir))
      if (f.is_regular_file()) fs::permissions(f.path(), fs::perms::all);
  }
  // Writes `text` to ro/`name` (writable by all), then makes ro/ read-only.
  void OldFileInReadOnlyDir(const std::string& name, const std::string& text) {
    fs::permissions(d_.dir + "/ro", fs::perms::all);
    WriteText(d_.dir + "/ro/" + name, text);
    fs::permissions(d_.dir + "/ro/" + name, fs::perms::all);
    fs::permissions(d_.dir + "/ro", fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                        fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  }
  // An existing file that nobody may write.
  void UnwritableOldFile(const std::string& name, const std::string& text) {
    WriteText(d_.dir + "/" + name, text);
    fs::permissions(d_.dir + "/" + name, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  }
  SceneDir d_;
};

TEST_F(CliFailedWrite, ImageIntoAReadOnlyDirectoryKeepsTheOldImage) {
  OldFileInReadOnlyDir("old.exr", "old image bytes");
  ExpectError(RunUnprivileged(d_.dir, {"render", "scene.json", "-o", "ro/old.exr"}), 2, {"ro/old.exr", "ro"});
  ExpectError(RunUnprivileged(d_.dir, {"raycast", "scene.json", "-o", "ro/old.exr"}), 2, {"ro/old.exr"});
  EXPECT_EQ(ReadBytes(d_.dir + "/ro/old.exr"), "old image bytes");
  EXPECT_EQ(Names(d_.dir + "/ro"), std::vector<std::string>{"old.exr"});
}

TEST_F(CliFailedWrite, UnwritableOldImageTimingsAndDiffAreKept) {
  UnwritableOldFile("old.png", "old png");
  UnwritableOldFile("t.json", "{\"old\": true}");
  ExpectError(RunUnprivileged(d_.dir, {"render", "scene.json", "-o", "old.png"}), 2, {"old.png"});
  ExpectError(RunUnprivileged(d_.dir, {"render", "scene.json", "-o", "home/x.png", "--timings", "t.json"}), 2,
              {"--timings", "t.json"});
  ASSERT_EQ(RunPbvr({"render", d_.scene, "-o", d_.dir + "/a.png"}).exitCode, 0);
  fs::permissions(d_.dir + "/a.png", fs::perms::all);
  ExpectError(RunUnprivileged(d_.dir, {"compare", "a.png", "a.png", "--diff", "old.png"}), 2, {"old.png"});
  EXPECT_EQ(ReadBytes(d_.dir + "/old.png"), "old png");
  EXPECT_EQ(ReadBytes(d_.dir + "/t.json"), "{\"old\": true}");
  EXPECT_FALSE(FileExists(d_.dir + "/home/x.png")) << "the timings were checked only after rendering";
}

TEST_F(CliFailedWrite, PartitionIntoAReadOnlyDirectoryKeepsTheOldPieces) {
  OldFileInReadOnlyDir("p_0.vtu", "old piece");
  ExpectError(RunUnprivileged(d_.dir, {"partition", "mesh.vtu", "--pieces", "2", "-o", "ro/p.pvtu"}), 3, {"ro/p_0.vtu"});
  EXPECT_EQ(ReadBytes(d_.dir + "/ro/p_0.vtu"), "old piece");
  EXPECT_EQ(Names(d_.dir + "/ro"), std::vector<std::string>{"p_0.vtu"});
}

// ---------------------------------------------------------------------------------------------
// One rule for the values: the flags that override scene keys are checked by the scene file's own
// rules and caps; each bad value exits 2 with one line naming the flag.

class CliOptionRules : public ::testing::Test {
 protected:
  void SetUp() override { d_ = MakeSceneDir("options"); }
  RunResult Render(const std::vector<std::string>& extra, const std::string& out = "") {
    std::vector<std::string> args{"render", d_.scene, "-o", out.empty() ? d_.dir + "/o.exr" : out};
    args.insert(args.end(), extra.begin(), extra.end());
    return RunPbvr(args);
  }
  // The message after "pbvr: error: <origin>: ".
  static std::string Rule(const std::string& err, const std::string& origin) {
    const size_t at = err.find(origin + ": ");
    return at == std::string::npos ? "<" + err + ">" : err.substr(at + origin.size() + 2);
  }
  SceneDir d_;
};

TEST_F(CliOptionRules, BadValuesAreErrorsNamingTheFlag) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--passes", "-1"}, {"--passes", "0"}, {"--passes", "1048577"}, {"--passes", "1e400"}, {"--passes", "two"},
      {"--target-error", "-1"}, {"--target-error", "0"}, {"--target-error", "nan"}, {"--target-error", "1e400"},
      {"--size", "0x10"}, {"--size", "10x0"}, {"--size", "1048577x1"}, {"--size", "32768x8193"},
      {"--size", "99999999999999999999x1"}, {"--size", "12"}, {"--size", "-4x4"},
      {"--seed", "-1"}, {"--seed", "4294967296"}, {"--subpixel-level", "0"}, {"--subpixel-level", "17"},
      {"--pass-sampling", "sobol"}, {"--first-pass", "-1"}};
  for (const auto& [flag, value] : cases) {
    SCOPED_TRACE(flag + " " + value);
    ExpectError(Render({flag, value}), 2, {flag});
  }
  ExpectError(RunPbvr({"demo", "-o", d_.dir + "/d.png", "--passes", "-1"}), 2, {"--passes"});
  ExpectError(RunPbvr({"raycast", d_.scene, "-o", d_.dir + "/r.exr", "--size", "0x1"}), 2, {"--size"});
  ExpectError(RunPbvr({"raycast", d_.scene, "-o", d_.dir + "/r.exr", "--threads", "-2"}), 2, {"--threads"});
  for (const std::string scale : {"nan", "inf", "-1", "0"})
    ExpectError(RunPbvr({"compare", d_.mesh, d_.mesh, "--diff-scale", scale}), 2, {"--diff-scale"});
  EXPECT_FALSE(FileExists(d_.dir + "/o.exr"));
}

// The caps of --passes and --size are the scene file's: at each bound both accept (the render
// then stops at the unsupported output name, before any work) and past it both refuse with the
// same rule.
TEST_F(CliOptionRules, CapsOfPassesAndSizeAreTheSceneFilesCaps) {
  const std::string stop = d_.dir + "/stop.jpg";
  struct Case {
    std::string flag, value;
    nlohmann::json image, render;  // the same values in the scene file
    bool accepted;
  };
  const std::vector<Case> cases = {
      {"--passes", "1048576", nullptr, {{"passes", 1048576}}, true},
      {"--passes", "1048577", nullptr, {{"passes", 1048577}}, false},
      {"--size", "1048576x256", {{"width", 1048576}, {"height", 256}}, nullptr, true},
      {"--size", "1048576x257", {{"width", 1048576}, {"height", 257}}, nullptr, false},
      {"--size", "1x1048577", {{"width", 1}, {"height", 1048577}}, nullptr, false},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.flag + " " + c.value);
    nlohmann::json doc = d_.doc;
    if (!c.image.is_null()) doc["image"].update(c.image);
    if (!c.render.is_null()) doc["render"].update(c.render);
    WriteJson(doc, d_.dir + "/capped.json");
    RunResult byFlag = Render({c.flag, c.value}, stop);
    RunResult byScene = RunPbvr({"render", d_.dir + "/capped.json", "-o", stop});
    ExpectError(byFlag, 2, {c.accepted ? "stop.jpg" : c.flag});
    ExpectError(byScene, 2, {c.accepted ? "stop.jpg" : "capped.json"});
    if (!c.accepted) {
      EXPECT_EQ(Rule(byFlag.err, c.flag), Rule(byScene.err, d_.dir + "/capped.json"));
      EXPECT_TRUE(byFlag.err.find("1048576") != std::string::npos || byFlag.err.find("268435456") != std::string::npos)
          << "the message does not say the cap: " << byFlag.err;
    }
  }
}

// Bad input that used to exit 1 ("internal"): a number beyond double in the scene or a request,
// and a preset that is a directory.
TEST_F(CliOptionRules, BadInputNeverExitsInternal) {
  std::string text = d_.doc.dump();
  const std::string key = "\"unit_distance\":0.5";
  ASSERT_NE(text.find(key), std::string::npos) << text;
  text.replace(text.find(key), key.size(), "\"unit_distance\":1e400");
  WriteText(d_.dir + "/huge.json", text);
  ExpectError(RunPbvr({"render", d_.dir + "/huge.json", "-o", d_.dir + "/o.exr"}), 2, {"huge.json", "1e400"});
  nlohmann::json doc = d_.doc;
  doc["transfer_function"]["preset"] = "presets";
  fs::create_directory(d_.dir + "/presets");
  WriteJson(doc, d_.dir + "/folder.json");
  ExpectError(RunPbvr({"render", d_.dir + "/folder.json", "-o", d_.dir + "/o.exr"}), 2, {"preset", "directory"});
  WriteText(d_.dir + "/req.jsonl", nlohmann::json{{"output", d_.dir + "/s.exr"}}.dump() + "\n" +
                                       R"({"output": "x.exr", "render": {"target_error": 1e400}})" + "\n");
  ExpectError(RunPbvr({"serve", d_.scene}, {}, "", 240, d_.dir + "/req.jsonl"), 2, {"request 2", "1e400"});
}

// ---------------------------------------------------------------------------------------------
// compare: a NaN or infinite value is an input-data error, never a perfect match.

void WriteExr(const std::string& path, int w, int h, float value, int badX, int badY, int badC, float bad) {
  std::vector<float> px(size_t(w) * h * 4, value);
  px[(size_t(badY) * w + badX) * 4 + badC] = bad;
  OIIO::ImageBuf buf(OIIO::ImageSpec(w, h, 4, OIIO::TypeDesc::FLOAT), px.data());
  ASSERT_TRUE(buf.write(path)) << buf.geterror();
}

TEST(CompareSafeInputs, NaNOrInfiniteImagesAreErrorsNotPerfectMatches) {
  const std::string d = MakeTempDir("cmp-nan");
  WriteExr(d + "/good.exr", 8, 6, 0.5f, 0, 0, 0, 0.5f);
  WriteExr(d + "/nan.exr", 8, 6, 0.5f, 3, 2, 1, std::numeric_limits<float>::quiet_NaN());
  WriteExr(d + "/inf.exr", 8, 6, 0.5f, 7, 5, 2, std::numeric_limits<float>::infinity());
  ExpectError(RunPbvr({"compare", d + "/nan.exr", d + "/nan.exr"}), 3, {"nan.exr", "(3, 2)", "NaN"});
  ExpectError(RunPbvr({"compare", d + "/good.exr", d + "/nan.exr"}), 3, {"nan.exr", "NaN"});
  ExpectError(RunPbvr({"compare", d + "/inf.exr", d + "/good.exr"}), 3, {"inf.exr", "(7, 5)", "infinite"});
  WriteExr(d + "/alpha.exr", 8, 6, 0.5f, 1, 1, 3, std::numeric_limits<float>::quiet_NaN());  // alpha is ignored
  RunResult r = RunPbvr({"compare", d + "/good.exr", d + "/alpha.exr"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("E 0.000000"), std::string::npos) << r.out;
}

// ---------------------------------------------------------------------------------------------
// serve: a request line longer than the limit ends the server, naming the request and the limit.

TEST(ServeSafeInputs, RequestLineOverTheLimitIsAnError) {
  const SceneDir d = MakeSceneDir("serve-limit");
  const std::string first = d.dir + "/first.exr";
  const std::string atLimit = R"({"output": ")" + d.dir + R"(/second.exr"})";
  std::string padded = atLimit + std::string(kMaxRequestBytes - atLimit.size(), ' ');  // exactly the limit
  WriteText(d.dir + "/ok.jsonl", nlohmann::json{{"output", first}}.dump() + "\n" + padded + "\n");
  RunResult ok = RunPbvr({"serve", d.scene}, {}, "", 240, d.dir + "/ok.jsonl");
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_TRUE(FileExists(d.dir + "/second.exr")) << "a request of exactly the limit was refused";
  WriteText(d.dir + "/long.jsonl", nlohmann::json{{"output", first}}.dump() + "\n" + padded + " \n");
  RunResult r = RunPbvr({"serve", d.scene}, {}, "", 240, d.dir + "/long.jsonl");
  ExpectError(r, 2, {"request 2", std::to_string(kMaxRequestBytes), "limit"});
  EXPECT_TRUE(FileExists(first));
}

}  // namespace
}  // namespace pbvr::test
