// Time series, sequences and camera paths (issue 22): a .pvd of 2-piece .pvtu files and a 3-step
// Exodus file rendered in one launch on 2 ranks give the frames of each step rendered alone; the
// step selection ("time", --time), file patterns, camera paths (key frames, orbits) against their
// closed forms; the sequence outputs' checks before rendering.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "node/mesh/TimeSeries.h"
#include "node/scene/CameraPath.h"
#include "node/scene/Scene.h"
#include "node/scene/TimeSpec.h"
#include "pbvr/Error.hpp"
#include "pbvr/pbvr.h"
#include "pbvr/pbvr.hpp"
#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json SeriesScene(const std::string& mesh) {
  CameraModel cam;
  cam.position = {0.4, 0.3, 4};
  nlohmann::json s = StandardScene(mesh, 40, 32, cam);
  s["render"]["passes"] = 3;
  return s;
}

// A 3-step .pvd whose steps are 2-piece .pvtu files of one mesh with different fields.
std::string MakePvdSeries(const std::string& tag) {
  const std::string dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.6, -0.5, -0.4}, {0.6, 0.5, 0.4}}, 3, 3, 2, CubeSplit::kSixTets);
  std::string pvd = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
  const double times[3] = {0.0, 0.25, 1.0};
  for (int k = 0; k < 3; ++k) {
    AddLinearPointField(grid, "f", 0.1 * k, {0.5 + 0.4 * k, 0.3 - 0.2 * k, 1.0});
    WritePvtu(grid, dir + "/step_" + std::to_string(k) + ".pvtu", 2);
    pvd += "  <DataSet timestep=\"" + std::to_string(times[k]) + "\" part=\"0\" file=\"step_" + std::to_string(k) +
           ".pvtu\"/>\n";
  }
  WriteText(dir + "/series.pvd", pvd + "</Collection>\n</VTKFile>\n");
  return dir;
}

RunResult Render2(const std::string& dir, const std::vector<std::string>& args) {
  return RunMpiBinary(PBVR_BINARY, dir, 2, args);
}

// ---------------------------------------------------------------------------------------------
TEST(TimeSeries, PvdOfTwoPiecePvtusOnTwoRanksGivesEachStepAlone) {
  const std::string dir = MakePvdSeries("ts_pvd");
  WriteJson(SeriesScene("series.pvd"), dir + "/series.json");
  RunResult all = Render2(dir, {"render", dir + "/series.json", "--time", "all", "-o", dir + "/frame_%02d.png",
                                "--timings", dir + "/t.json"});
  ASSERT_EQ(all.exitCode, 0) << all.command << "\n" << all.err;
  const json timings = json::parse(ReadBytes(dir + "/t.json"));
  ASSERT_EQ(timings.size(), 3u);
  std::string previous;
  for (int k = 0; k < 3; ++k) {
    WriteJson(SeriesScene("step_" + std::to_string(k) + ".pvtu"), dir + "/alone.json");
    const std::string alone = dir + "/alone_" + std::to_string(k) + ".png";
    RunResult one = Render2(dir, {"render", dir + "/alone.json", "-o", alone});
    ASSERT_EQ(one.exitCode, 0) << one.command << "\n" << one.err;
    char frame[64];
    std::snprintf(frame, sizeof frame, "/frame_%02d.png", k);
    const std::string bytes = ReadBytes(dir + frame);
    EXPECT_EQ(bytes, ReadBytes(alone)) << "frame " << k << " differs from step " << k << " rendered alone";
    EXPECT_NE(bytes, previous) << "frame " << k << " equals the frame before: the field did not change";
    previous = bytes;
    EXPECT_EQ(timings[k]["step"], k);
    // The topology is the same in every step: after the first, only the field is read.
    EXPECT_EQ(timings[k]["field_only"].get<bool>(), k > 0) << timings[k].dump();
  }
}

TEST(TimeSeries, ExodusThreeStepsOnTwoRanksGiveEachStepAlone) {
  const std::string dir = MakeTempDir("ts_exodus");
  const std::string gen = std::string(PBVR_SOURCE_DIR) + "/tests/make-exodus-series.py";
  ASSERT_EQ(std::system(("/usr/bin/python3 " + Quote(gen) + " " + Quote(dir)).c_str()), 0) << gen;
  WriteJson(SeriesScene("series.e"), dir + "/series.json");
  RunResult all = Render2(dir, {"render", dir + "/series.json", "--time", "0:2", "-o", dir + "/frame_%d.png",
                                "--timings", dir + "/t.json"});
  ASSERT_EQ(all.exitCode, 0) << all.command << "\n" << all.err;
  const json timings = json::parse(ReadBytes(dir + "/t.json"));
  ASSERT_EQ(timings.size(), 3u);
  const double times[3] = {0.0, 0.5, 1.25};
  for (int k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(timings[k]["time"].get<double>(), times[k]);  // the file's time values
    EXPECT_EQ(timings[k]["field_only"].get<bool>(), k > 0) << timings[k].dump();
    // Step k alone: its own launch with --time k, and the .vtu that VTK's Exodus reader gives for it.
    const std::string alone = dir + "/alone_" + std::to_string(k) + ".png";
    RunResult one = Render2(dir, {"render", dir + "/series.json", "--time", std::to_string(k), "-o", alone});
    ASSERT_EQ(one.exitCode, 0) << one.command << "\n" << one.err;
    WriteJson(SeriesScene("step_" + std::to_string(k) + ".vtu"), dir + "/vtu.json");
    const std::string vtu = dir + "/vtu_" + std::to_string(k) + ".png";
    RunResult ref = Render2(dir, {"render", dir + "/vtu.json", "-o", vtu});
    ASSERT_EQ(ref.exitCode, 0) << ref.command << "\n" << ref.err;
    const std::string bytes = ReadBytes(dir + "/frame_" + std::to_string(k) + ".png");
    EXPECT_EQ(bytes, ReadBytes(alone)) << "frame " << k << " differs from --time " << k << " alone";
    EXPECT_EQ(bytes, ReadBytes(vtu)) << "frame " << k << " differs from step " << k << " as a .vtu";
  }
  EXPECT_NE(ReadBytes(dir + "/frame_0.png"), ReadBytes(dir + "/frame_2.png"));
  // No "time": step 0, with one warning that the file holds 3 steps.
  RunResult plain = Render2(dir, {"render", dir + "/series.json", "-o", dir + "/plain.png"});
  ASSERT_EQ(plain.exitCode, 0) << plain.err;
  EXPECT_EQ(ReadBytes(dir + "/plain.png"), ReadBytes(dir + "/frame_0.png"));
  const std::string warning = "holds 3 time steps; rendering step 0";
  const size_t at = plain.err.find(warning);
  EXPECT_NE(at, std::string::npos) << plain.err;
  EXPECT_EQ(plain.err.find(warning, at + 1), std::string::npos) << "warned more than once:\n" << plain.err;
}

TEST(TimeSeries, FilePatternMeshAndTimeValuesPickTheNearestStep) {
  const std::string dir = MakeTempDir("ts_pattern");
  auto grid = MakeBoxMesh(Box{{-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}}, 2, 2, 2, CubeSplit::kFiveTets);
  for (int n : {3, 10, 20}) {
    AddLinearPointField(grid, "f", 0.0, {0.1 * n, 0.2, 0.3});
    char name[64];
    std::snprintf(name, sizeof name, "/out_%04d.vtu", n);
    WriteMesh(grid, dir + name);
  }
  WriteText(dir + "/out_12.vtu", "not a step: 2 digits, not 4");
  EXPECT_EQ(OpenTimeSeries(dir + "/out_%04d.vtu").steps.size(), 3u);
  json scene = SeriesScene("out_%04d.vtu");
  scene["time"] = {12.0, 3};  // the time value 12 is nearest to file 10 (step 1); index 3 is past the end
  WriteJson(scene, dir + "/s.json");
  RunResult bad = RunPbvr({"render", dir + "/s.json", "-o", dir + "/f_%d.png"});
  ExpectError(bad, 2, {"time[1]", "step 3 does not exist", "3 steps"});
  scene["time"] = {12.0, 0};
  WriteJson(scene, dir + "/s.json");
  RunResult ok = RunPbvr({"render", dir + "/s.json", "-o", dir + "/f_%d.png", "--timings", dir + "/t.json"});
  ASSERT_EQ(ok.exitCode, 0) << ok.err;
  const json t = json::parse(ReadBytes(dir + "/t.json"));
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0]["step"], 1);
  EXPECT_DOUBLE_EQ(t[0]["time"].get<double>(), 10.0);
  EXPECT_EQ(t[1]["step"], 0);
  json alone = SeriesScene("out_0010.vtu");
  WriteJson(alone, dir + "/alone.json");
  ASSERT_EQ(RunPbvr({"render", dir + "/alone.json", "-o", dir + "/alone.png"}).exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/f_0.png"), ReadBytes(dir + "/alone.png"));
}

TEST(TimeSeries, RangeOverTimeUsesTheWholeSeriesRange) {
  const std::string dir = MakePvdSeries("ts_range");
  WriteJson(SeriesScene("series.pvd"), dir + "/series.json");
  RunResult r = RunPbvr({"render", dir + "/series.json", "--time", "all", "--range-over-time", "-o",
                         dir + "/g_%d.png", "--timings", dir + "/t.json"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json t = json::parse(ReadBytes(dir + "/t.json"));
  double lo = INFINITY, hi = -INFINITY;
  for (const json& rec : t)
    if (rec.contains("field_range")) lo = std::min(lo, rec["field_range"][0].get<double>()), hi = std::max(hi, rec["field_range"][1].get<double>());
  ASSERT_LT(lo, hi);
  // Step 1 alone with the fixed range [lo, hi] is frame 1 of the series.
  json alone = SeriesScene("step_1.pvtu");
  alone["transfer_function"]["range"] = {lo, hi};
  WriteJson(alone, dir + "/alone.json");
  ASSERT_EQ(RunPbvr({"render", dir + "/alone.json", "-o", dir + "/alone.png"}).exitCode, 0);
  EXPECT_EQ(ReadBytes(dir + "/g_1.png"), ReadBytes(dir + "/alone.png"));
  // Without the flag each step uses its own range, which differs here.
  json own = SeriesScene("step_1.pvtu");
  WriteJson(own, dir + "/own.json");
  ASSERT_EQ(RunPbvr({"render", dir + "/own.json", "-o", dir + "/own.png"}).exitCode, 0);
  EXPECT_NE(ReadBytes(dir + "/own.png"), ReadBytes(dir + "/alone.png"));
}

TEST(TimeSeries, SequenceOutputsAreCheckedBeforeRendering) {
  const std::string dir = MakePvdSeries("ts_outputs");
  WriteJson(SeriesScene("series.pvd"), dir + "/series.json");
  const std::string scene = dir + "/series.json";
  ExpectError(RunPbvr({"render", scene, "--time", "all", "-o", dir + "/one.png"}), 2,
              {"3 frames need an image pattern"});
  ExpectError(RunPbvr({"render", scene, "--time", "all", "-o", dir + "/f_%d_%d.png"}), 2, {"more than one"});
  ExpectError(RunPbvr({"render", scene, "--time", "all", "-o", dir + "/f_%s.png"}), 2, {"integer conversion"});
  ExpectError(RunPbvr({"render", scene, "--time", "bogus", "-o", dir + "/f_%d.png"}), 2, {"--time"});
  // A frame path that is an input: frame 1's name links to a piece of step 0; nothing is rendered.
  fs::create_symlink(dir + "/step_0_0.vtu", dir + "/frame_1.png");
  ExpectError(RunPbvr({"render", scene, "--time", "all", "-o", dir + "/frame_%d.png"}), 2,
              {"frame_1.png", "never replaces an input"});
  EXPECT_FALSE(FileExists(dir + "/frame_0.png"));
  // ffmpeg missing: exit 2 before any frame is rendered.
  RunResult noFfmpeg = RunPbvr({"render", scene, "--time", "all", "-o", dir + "/movie.mp4"}, {{"PATH", "/nonexistent"}});
  ExpectError(noFfmpeg, 2, {"ffmpeg"});
  EXPECT_FALSE(FileExists(dir + "/movie_frames/frame_00000.png"));
}

TEST(TimeSeries, MovieOfAnOrbitOfAStaticMesh) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1 && command -v ffprobe >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "ffmpeg/ffprobe not installed (scripts/setup.sh installs them)";
  const std::string dir = MakeTempDir("ts_movie");
  auto grid = MakeBoxMesh(Box{{-0.5, -0.3, -0.4}, {0.5, 0.3, 0.4}}, 2, 2, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  WriteMesh(grid, dir + "/mesh.vtu");
  json scene = SeriesScene("mesh.vtu");
  scene["image"]["width"] = 33;  // odd: padded to even for yuv420p
  scene["camera_path"] = {{"orbit", {{"axis", {0, 1, 0}}, {"degrees_per_frame", 90}}}, {"frames", 4}};
  WriteJson(scene, dir + "/s.json");
  RunResult r = RunPbvr({"render", dir + "/s.json", "-o", dir + "/orbit.mp4", "--fps", "8"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (int f = 0; f < 4; ++f) {
    char name[64];
    std::snprintf(name, sizeof name, "/orbit_frames/frame_%05d.png", f);
    EXPECT_TRUE(FileExists(dir + name)) << name;
  }
  EXPECT_NE(ReadBytes(dir + "/orbit_frames/frame_00000.png"), ReadBytes(dir + "/orbit_frames/frame_00001.png"));
  const std::string probe = dir + "/probe.txt";
  ASSERT_EQ(std::system(("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
                         "stream=codec_name,pix_fmt,width,height,nb_read_frames -of default=nw=1 " +
                         Quote(dir + "/orbit.mp4") + " > " + Quote(probe)).c_str()), 0);
  const std::string info = ReadBytes(probe);
  EXPECT_NE(info.find("codec_name=h264"), std::string::npos) << info;
  EXPECT_NE(info.find("pix_fmt=yuv420p"), std::string::npos) << info;
  EXPECT_NE(info.find("width=34"), std::string::npos) << info;
  EXPECT_NE(info.find("nb_read_frames=4"), std::string::npos) << info;
}

// ---------------------------------------------------------------------------------------------
// Step selection and patterns (no rendering).
TEST(TimeSpec, SelectsIndicesNearestValuesListsAllAndRanges) {
  const std::vector<double> times = {0.0, 0.5, 1.25, 2.0, 4.0};
  const auto select = [&](const json& j) { return SelectSteps(ParseTimeSpec(j, "time"), times, "time"); };
  EXPECT_EQ(select(json(2)), (std::vector<size_t>{2}));
  EXPECT_EQ(select(json(1.0)), (std::vector<size_t>{2}));   // |1 - 1.25| < |1 - 0.5|
  EXPECT_EQ(select(json(1.7)), (std::vector<size_t>{3}));
  EXPECT_EQ(select(json(-3.0)), (std::vector<size_t>{0}));
  EXPECT_EQ(select(json(2.0)), (std::vector<size_t>{3}));   // a float is a time value, not index 2
  EXPECT_EQ(select(json::parse("[4, 0, 3.9]")), (std::vector<size_t>{4, 0, 4}));
  EXPECT_EQ(select(json("all")), (std::vector<size_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(select(json::parse(R"({"first": 1, "stride": 2})")), (std::vector<size_t>{1, 3}));
  EXPECT_EQ(select(json::parse(R"({"first": 0, "last": 3, "stride": 3})")), (std::vector<size_t>{0, 3}));
  EXPECT_EQ(SelectSteps(ParseTimeFlag("1:2"), times, "--time"), (std::vector<size_t>{1, 2}));
  EXPECT_EQ(SelectSteps(ParseTimeFlag("all"), times, "--time").size(), 5u);
  EXPECT_THROW(select(json(5)), UsageError);
  EXPECT_THROW(select(json::parse(R"({"first": 2, "last": 9})")), UsageError);
  EXPECT_THROW(ParseTimeSpec(json::parse(R"({"first": 2, "last": 1})"), "time"), UsageError);
  EXPECT_THROW(ParseTimeSpec(json::parse(R"({"stride": 0})"), "time"), UsageError);
  EXPECT_THROW(ParseTimeSpec(json::parse("[]"), "time"), UsageError);
  EXPECT_THROW(ParseTimeSpec(json("some"), "time"), UsageError);
  EXPECT_THROW(ParseTimeSpec(json(-1), "time"), UsageError);
  EXPECT_THROW(ParseTimeFlag("x:y"), UsageError);
}

TEST(TimeSpec, FilePatternsHoldExactlyOneIntegerConversion) {
  EXPECT_EQ(FormatFilePattern("frames/frame_%05d.png", 42), "frames/frame_00042.png");
  EXPECT_EQ(FormatFilePattern("a_%d_100%%.png", 7), "a_7_100%.png");
  EXPECT_EQ(FormatFilePattern("s%3i.exr", 5), "s  5.exr");
  EXPECT_NO_THROW(CheckFilePattern("x_%u.png", "-o"));
  EXPECT_THROW(CheckFilePattern("x.png", "-o"), UsageError);
  EXPECT_THROW(CheckFilePattern("x_%d_%d.png", "-o"), UsageError);
  EXPECT_THROW(CheckFilePattern("x_%s.png", "-o"), UsageError);
  EXPECT_THROW(CheckFilePattern("x_%f.png", "-o"), UsageError);
  EXPECT_THROW(CheckFilePattern("x_%ld.png", "-o"), UsageError);
  EXPECT_TRUE(IsFilePattern("a%d"));
  EXPECT_FALSE(IsFilePattern("100%%.png"));
}

TEST(TimeSeries, PvdStepsGroupPartsByTimestepInTimeOrder) {
  const std::string dir = MakeTempDir("ts_pvdparse");
  WriteText(dir + "/c.pvd",
            "<VTKFile type=\"Collection\"><Collection>\n"
            "<DataSet timestep=\"2.5\" part=\"1\" file=\"b1.vtu\"/>\n"
            "<DataSet timestep=\"2.5\" part=\"0\" file=\"b0.vtu\"/>\n"
            "<DataSet timestep=\"0.5\" group=\"\" part=\"0\" file=\"sub/a.pvtu\"/>\n"
            "</Collection></VTKFile>\n");
  const TimeSeries s = OpenTimeSeries(dir + "/c.pvd");
  ASSERT_EQ(s.steps.size(), 2u);
  EXPECT_EQ(s.steps[0].time, 0.5);
  EXPECT_EQ(s.steps[0].files, (std::vector<std::string>{dir + "/sub/a.pvtu"}));
  EXPECT_EQ(s.steps[1].time, 2.5);
  EXPECT_EQ(s.steps[1].files, (std::vector<std::string>{dir + "/b0.vtu", dir + "/b1.vtu"}));
  WriteText(dir + "/empty.pvd", "<VTKFile type=\"Collection\"><Collection></Collection></VTKFile>");
  EXPECT_THROW(OpenTimeSeries(dir + "/empty.pvd"), DataError);
  WriteText(dir + "/bad.pvd", "<VTKFile><Collection><DataSet timestep=\"x\" file=\"a.vtu\"/></Collection></VTKFile>");
  EXPECT_THROW(OpenTimeSeries(dir + "/bad.pvd"), DataError);
}

TEST(TimeSeries, TimeStepsThroughTheCAndCppApis) {
  const std::string dir = MakeTempDir("ts_capi");
  WriteText(dir + "/c.pvd",
            "<VTKFile type=\"Collection\"><Collection>\n"
            "<DataSet timestep=\"3\" file=\"c.vtu\"/><DataSet timestep=\"-1.5\" file=\"a.vtu\"/>"
            "<DataSet timestep=\"7.25\" file=\"d.vtu\"/>\n</Collection></VTKFile>\n");
  EXPECT_EQ(pbvr::TimeSteps(dir + "/c.pvd"), (std::vector<double>{-1.5, 3, 7.25}));
  double times[2] = {0, 0};
  size_t count = 0;
  ASSERT_EQ(pbvr_time_steps((dir + "/c.pvd").c_str(), times, 2, &count), PBVR_OK) << pbvr_last_error();
  EXPECT_EQ(count, 3u);
  EXPECT_EQ(times[0], -1.5);
  EXPECT_EQ(times[1], 3.0);
  EXPECT_EQ(pbvr_time_steps((dir + "/none.pvd").c_str(), nullptr, 0, &count), PBVR_ERROR_DATA);
  EXPECT_EQ(pbvr_time_steps((dir + "/x_%d_%d.vtu").c_str(), nullptr, 0, &count), PBVR_ERROR_USAGE);
}

// ---------------------------------------------------------------------------------------------
// Camera paths against their closed forms.
CameraSpec Camera(std::array<double, 3> position, std::array<double, 3> focal, std::array<double, 3> up, double angle) {
  CameraSpec c;
  c.position = position;
  c.focalPoint = focal;
  c.viewUp = up;
  c.viewAngle = angle;
  return c;
}

void ExpectNear(const std::array<double, 3>& a, const std::array<double, 3>& b, double tol, const std::string& what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a[k], b[k], tol) << what << "[" << k << "]";
}

TEST(CameraPath, KeyFramesAreHitExactlyAndCollinearEvenKeysMoveLinearly) {
  const json j = json::parse(R"({"keys": [
      {"frame": 0, "position": [0, 0, 10], "focal_point": [0, 0, 0], "view_up": [0, 1, 0], "view_angle": 30},
      {"frame": 4, "position": [4, 0, 10], "focal_point": [1, 0, 0], "view_up": [0, 1, 0], "view_angle": 40},
      {"fraction": 0.8, "position": [8, 0, 10], "focal_point": [2, 0, 0], "view_up": [1, 1, 0], "view_angle": 20},
      {"fraction": 1.0, "position": [8, 5, 10], "focal_point": [2, 0, 1], "view_up": [0, 1, 0], "view_angle": 30}]})");
  const CameraPath path = ParseCameraPath(j, "s.json");
  const int frames = 11;  // fraction 0.8 -> frame 8, 1.0 -> frame 10
  const int at[4] = {0, 4, 8, 10};
  for (int k = 0; k < 4; ++k) {
    const CameraSpec c = CameraAt(path, at[k], frames, CameraSpec{});
    const CameraSpec& key = path.keys[size_t(k)].camera;
    EXPECT_EQ(c.position, key.position) << "key " << k;
    EXPECT_EQ(c.focalPoint, key.focalPoint) << "key " << k;
    EXPECT_EQ(c.viewUp, key.viewUp) << "key " << k;
    EXPECT_EQ(c.viewAngle, key.viewAngle) << "key " << k;
  }
  // Keys 0, 1, 2 are evenly spaced on a line: Catmull-Rom reproduces the line at frame 2 (the
  // Hermite cubic of linear data with finite-difference tangents is linear).
  const CameraSpec mid = CameraAt(path, 2, frames, CameraSpec{});
  ExpectNear(mid.position, {2, 0, 10}, 1e-12, "position");
  ExpectNear(mid.focalPoint, {0.5, 0, 0}, 1e-12, "focal point");
  EXPECT_NEAR(mid.viewAngle, 35, 1e-12);  // linear between 30 and 40
  // View up: unit and orthogonal to the view direction everywhere.
  for (int f = 0; f <= 20; ++f) {
    const CameraSpec c = CameraAt(path, f, 21, CameraSpec{});
    std::array<double, 3> d{c.focalPoint[0] - c.position[0], c.focalPoint[1] - c.position[1], c.focalPoint[2] - c.position[2]};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double up = std::sqrt(c.viewUp[0] * c.viewUp[0] + c.viewUp[1] * c.viewUp[1] + c.viewUp[2] * c.viewUp[2]);
    const bool isKey = f == 0 || f == 4 || f == 16 || f == 20;  // fractions 0.8 and 1 of 20
    if (!isKey) {
      EXPECT_NEAR(up, 1.0, 1e-12) << f;
      EXPECT_NEAR((d[0] * c.viewUp[0] + d[1] * c.viewUp[1] + d[2] * c.viewUp[2]) / n, 0.0, 1e-12) << f;
    }
  }
  // Before the first and after the last key: the end keys.
  EXPECT_EQ(CameraAt(path, 30, frames, CameraSpec{}).position, path.keys.back().camera.position);
}

TEST(CameraPath, OrbitTurnsAboutTheFocalPointAndReturnsAfter360Degrees) {
  const CameraPath path = ParseCameraPath(json::parse(R"({"orbit": {"axis": [0, 0, 2], "degrees_per_frame": 7.2}})"), "s");
  const CameraSpec start = Camera({3, 1, 5}, {1, 1, 2}, {0, 1, 0}, 30);
  // 90 degrees (12.5 frames) about +z through (1, 1, 2): (3, 1, 5) -> (1, 3, 5); view up (0,1,0) -> (-1,0,0).
  const CameraSpec quarter = CameraAt(path, 0, 51, start);
  ExpectNear(quarter.position, start.position, 0, "frame 0");
  CameraPath q = path;
  q.orbit->degreesPerFrame = 90;
  const CameraSpec turned = CameraAt(q, 1, 2, start);
  ExpectNear(turned.position, {1, 3, 5}, 1e-12, "quarter turn position");
  ExpectNear(turned.viewUp, {-1, 0, 0}, 1e-12, "quarter turn view up");
  ExpectNear(turned.focalPoint, start.focalPoint, 0, "focal point");
  const CameraSpec full = CameraAt(path, 50, 51, start);  // 50 x 7.2 = 360
  ExpectNear(full.position, start.position, 1e-12, "after 360 degrees");
  ExpectNear(full.viewUp, start.viewUp, 1e-12, "view up after 360 degrees");
  // The distance to the focal point stays.
  for (int f = 0; f < 50; f += 7) {
    const CameraSpec c = CameraAt(path, f, 51, start);
    const double dx = c.position[0] - 1, dy = c.position[1] - 1, dz = c.position[2] - 2;
    EXPECT_NEAR(dx * dx + dy * dy + dz * dz, 4 + 9, 1e-12) << f;
  }
}

TEST(CameraPath, BadPathsAreSceneErrors) {
  const auto bad = [](const char* text) { return ParseCameraPath(json::parse(text), "s.json"); };
  EXPECT_THROW(bad(R"({"frames": 3})"), UsageError);
  EXPECT_THROW(bad(R"({"orbit": {"axis": [0, 0, 0], "degrees_per_frame": 1}})"), UsageError);
  EXPECT_THROW(bad(R"({"orbit": {"axis": [0, 0, 1]}})"), UsageError);
  EXPECT_THROW(bad(R"({"keys": []})"), UsageError);
  EXPECT_THROW(bad(R"({"keys": [{"position": [0, 0, 1], "focal_point": [0, 0, 0]}]})"), UsageError);
  EXPECT_THROW(bad(R"({"keys": [{"fraction": 2, "position": [0, 0, 1], "focal_point": [0, 0, 0]}]})"), UsageError);
  EXPECT_THROW(bad(R"({"keys": [{"frame": 0, "position": [0, 0, 1]}]})"), UsageError);
  const CameraPath unordered = bad(R"({"keys": [{"frame": 3, "position": [0, 0, 1], "focal_point": [0, 0, 0]},
                                                 {"frame": 1, "position": [0, 0, 2], "focal_point": [0, 0, 0]}]})");
  EXPECT_THROW(CameraAt(unordered, 0, 5, CameraSpec{}), UsageError);
}

TEST(SceneFile, TransferFunctionWithoutPointsIsAnError) {
  json scene = SeriesScene("mesh.vtu");
  scene["transfer_function"].erase("Points");
  try {
    ParseScene(scene.dump(), ".", "s.json");
    FAIL() << "a transfer function without Points was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("transfer_function.Points"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pbvr::test
