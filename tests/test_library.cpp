// The public APIs (include/pbvr/pbvr.hpp, pbvr.h) under mpirun, through tests/api/api_driver.cpp:
// the same scene from the caller's arrays (C++ and C API) and from the file (`pbvr render`) gives
// byte-identical images at 1 and 2 ranks; updating the field equals setting the mesh with the new
// values; a bad view on one rank is a typed error on every rank, with no hang.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kTimeoutS = 120;

// A 4x4x3-cube box of mixed cells (hexes, tets, wedges, pyramids) with a linear point field f,
// the frame JSON (camera, transfer function, image, render) and the scene file of the same frame.
struct Case {
  std::string dir, mesh, frame, scene;
};

Case MakeCase(const std::string& tag) {
  Case c;
  c.dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.6}, {0.8, 0.8, 0.6}}, 4, 4, 3, CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  c.mesh = c.dir + "/mesh.vtu";
  WriteMesh(grid, c.mesh);
  CameraModel cam;
  cam.position = {0.6, -2.2, 3.8};
  cam.focalPoint = {0, 0, 0};
  cam.viewAngle = 35;
  nlohmann::json scene = StandardScene(c.mesh, 40, 32, cam);
  scene["render"]["passes"] = 6;
  WriteJson(scene, c.scene = c.dir + "/scene.json");
  nlohmann::json frame = scene;
  frame.erase("mesh");
  frame.erase("field");
  frame.erase("component");
  WriteJson(frame, c.frame = c.dir + "/frame.json");
  return c;
}

RunResult Drive(const Case& c, int ranks, const std::string& mode, const std::string& out,
                const std::string& bad = "none") {
  return RunMpiBinary(PBVR_API_DRIVER, c.dir, ranks, {mode, c.mesh, "f", c.frame, c.dir + "/" + out, bad},
                      "/dev/null", "", kTimeoutS);
}

std::string CliImage(const Case& c, int ranks, const std::string& out) {
  RunResult r = RunMpiBinary(PBVR_BINARY, c.dir, ranks, {"render", c.scene, "-o", c.dir + "/" + out}, "/dev/null",
                             "", kTimeoutS);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return ReadBytes(c.dir + "/" + out);
}

TEST(Library, CppAndCApiGiveTheCommandLinesBytes) {
  const Case c = MakeCase("library-bytes");
  const std::string reference = CliImage(c, 1, "cli1.exr");
  ASSERT_FALSE(reference.empty());
  EXPECT_TRUE(CliImage(c, 2, "cli2.exr") == reference) << "pbvr render on 2 ranks differs (" << c.dir << ")";
  for (const std::string mode : {"cpp", "c"})
    for (int ranks : {1, 2}) {
      const std::string out = mode + std::to_string(ranks) + ".exr";
      RunResult r = Drive(c, ranks, mode, out);
      ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
      EXPECT_TRUE(ReadBytes(c.dir + "/" + out) == reference)
          << mode << " API on " << ranks << " ranks differs from pbvr render (" << c.dir << ")";
    }
}

TEST(Library, UpdatingTheFieldEqualsSettingTheMeshWithIt) {
  const Case c = MakeCase("library-update");
  const std::string reference = CliImage(c, 1, "cli.exr");
  ASSERT_FALSE(reference.empty());
  for (const std::string mode : {"cpp-update", "c-update"}) {
    RunResult r = Drive(c, 2, mode, mode + ".exr");
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    EXPECT_TRUE(ReadBytes(c.dir + "/" + mode + ".exr") == reference) << mode << " (" << c.dir << ")";
  }
}

// The colour from a second field (MeshView::colorField, pbvr_set_mesh_colored) gives the bytes of
// pbvr render with "color_field": the driver passes half the field's values, the file holds them
// as "h" (exactly f / 2: every term of f's linear function halves exactly).
TEST(Library, ColourFieldGivesTheCommandLinesBytes) {
  Case c = MakeCase("library-colour");
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.6}, {0.8, 0.8, 0.6}}, 4, 4, 3, CubeSplit::kMixed);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  AddLinearPointField(grid, "h", 0.0, {0.25, 0.15, 0.5});
  WriteMesh(grid, c.mesh);
  nlohmann::json scene = nlohmann::json::parse(ReadBytes(c.scene));
  scene["color_field"] = "h";
  // The colour map over f's range: h (in its lower half) then gets other colours than f would.
  scene["transfer_function"]["color_range"] = {-1.24, 1.24};
  WriteJson(scene, c.scene);
  nlohmann::json frame = nlohmann::json::parse(ReadBytes(c.frame));
  frame["transfer_function"]["color_range"] = {-1.24, 1.24};
  WriteJson(frame, c.frame);
  const std::string reference = CliImage(c, 1, "cli.exr");
  ASSERT_FALSE(reference.empty());
  RunResult plain = Drive(c, 1, "cpp", "plain.exr");  // the same view and frame without the colour field
  ASSERT_EQ(plain.exitCode, 0) << plain.command << "\n" << plain.err;
  EXPECT_FALSE(ReadBytes(c.dir + "/plain.exr") == reference) << "the colour field changed nothing";
  for (const std::string mode : {"cpp-colour", "c-colour"}) {
    RunResult r = Drive(c, 2, mode, mode + ".exr");
    ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
    EXPECT_TRUE(ReadBytes(c.dir + "/" + mode + ".exr") == reference) << mode << " (" << c.dir << ")";
  }
}

// The caller's own OpenCL context and device give the same bytes.
TEST(Library, CallersOwnOpenClContextGivesTheSameBytes) {
  const Case c = MakeCase("library-device");
  const std::string reference = CliImage(c, 1, "cli.exr");
  ASSERT_FALSE(reference.empty());
  RunResult r = Drive(c, 2, "cpp-own-device", "own.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  EXPECT_TRUE(ReadBytes(c.dir + "/own.exr") == reference) << c.dir;
}

// A borrowed float field (read in place) gives the bytes of the same field copied.
TEST(Library, BorrowedFieldGivesTheCopiedFieldsBytes) {
  const Case c = MakeCase("library-borrow");
  RunResult copied = Drive(c, 1, "cpp-float", "float.exr");
  ASSERT_EQ(copied.exitCode, 0) << copied.command << "\n" << copied.err;
  RunResult borrowed = Drive(c, 1, "cpp-borrow", "borrow.exr");
  ASSERT_EQ(borrowed.exitCode, 0) << borrowed.command << "\n" << borrowed.err;
  const std::string reference = ReadBytes(c.dir + "/float.exr");
  ASSERT_FALSE(reference.empty());
  EXPECT_TRUE(ReadBytes(c.dir + "/borrow.exr") == reference) << c.dir;
}

// Each bad view, on the last of 2 ranks only, fails both ranks with DataError (exit 3), marked as
// agreed by every rank, naming the defect, within the timeout.
TEST(Library, BadViewOnOneRankIsATypedErrorOnEveryRank) {
  const Case c = MakeCase("library-bad");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"nan", "non-finite value"}, {"point-id", "out of range"}, {"sizes", "tuples, expected"},
      {"cell-type", "unsupported cell type 42"}, {"offsets", "offsets do not span"}, {"null-points", "points are missing"}};
  for (const std::string mode : {"cpp", "c"})
    for (const auto& [kind, message] : bad) {
      RunResult r = Drive(c, 2, mode, "bad.exr", kind);
      EXPECT_EQ(r.exitCode, 3) << mode << " " << kind << ": " << r.command << "\n" << r.err;
      for (int rank : {0, 1}) {
        const std::string line = "rank " + std::to_string(rank) + ": DataError: ";
        const size_t at = r.err.find(line);
        ASSERT_NE(at, std::string::npos) << mode << " " << kind << ": rank " << rank << " did not report\n" << r.err;
        EXPECT_NE(r.err.find(message, at), std::string::npos) << mode << " " << kind << "\n" << r.err;
        EXPECT_NE(r.err.find("rank 1"), std::string::npos) << "the message names the rank at fault\n" << r.err;
      }
      EXPECT_EQ(r.err.find("this rank only"), std::string::npos) << r.err;
    }
}

}  // namespace
}  // namespace pbvr::test
