// End-to-end on the real meshes in PBVR_SHARED_DIR/data (skipped when absent): the renders are
// finite, non-trivial and cover a reasonable part of the image, including meshes with inverted and
// zero-volume cells (see each folder's PROVENANCE.md).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"
#include "tests/StatTest.h"

namespace pbvr::test {
namespace {

struct RealCase {
  std::string name;       // test name
  std::string rel;        // path under data/
  std::string field;
  std::string component;  // "" = none
  double unitDistance;
  double minCoverage;     // fraction of pixels with A > 0
  friend void PrintTo(const RealCase& c, std::ostream* os) { *os << c.name; }
};

class RealData : public ::testing::TestWithParam<RealCase> {};

TEST_P(RealData, RendersFiniteNonTrivialImage) {
  const RealCase& rc = GetParam();
  const std::string src = SharedDataPath(rc.rel);
  if (!std::filesystem::exists(src)) GTEST_SKIP() << src << " not present";
  const std::string dir = MakeTempDir("real_" + rc.name);
  const std::string base = std::filesystem::path(src).filename().string();
  std::filesystem::create_symlink(src, dir + "/" + base);
  const std::array<double, 3> bg{0.2, 0.2, 0.2};
  nlohmann::json scene = {
      {"mesh", base},
      {"field", rc.field},
      {"image", {{"width", 96}, {"height", 96}, {"background", bg}}},
      {"transfer_function",
       {{"RGBPoints", {0, 0.23, 0.30, 0.75, 0.5, 0.87, 0.87, 0.87, 1, 0.71, 0.016, 0.15}},
        {"Points", {0, 0.0, 0.5, 0, 0.3, 0.05, 0.5, 0, 1, 0.6, 0.5, 0}},
        {"unit_distance", rc.unitDistance}}},
      {"render", {{"passes", 4}, {"seed", int(TestSeed(9) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
  if (!rc.component.empty()) scene["component"] = rc.component;
  const RunResult r = RenderScene(dir, scene, "o.exr");
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const Image img = ReadImage(dir + "/o.exr");
  ASSERT_EQ(img.width, 96);
  ASSERT_EQ(img.height, 96);
  ASSERT_EQ(img.channels, 4);
  size_t nonFinite = 0, outOfRange = 0, covered = 0;
  std::vector<double> red, redCovered;
  for (int p = 0; p < 96 * 96; ++p) {
    for (int c = 0; c < 4; ++c) {
      const double v = img.px[static_cast<size_t>(p) * 4 + c];
      if (!std::isfinite(v)) ++nonFinite;
      else if (v < -1e-3 || v > 1 + 1e-3) ++outOfRange;
    }
    const double A = img.px[static_cast<size_t>(p) * 4 + 3];
    red.push_back(img.px[static_cast<size_t>(p) * 4]);
    if (A > 0) {
      ++covered;
      redCovered.push_back(img.px[static_cast<size_t>(p) * 4]);
    }
    if (A == 0) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(img.px[static_cast<size_t>(p) * 4 + c], bg[c], 1e-6) << "uncovered pixel " << p << " not background";
      }
    }
  }
  EXPECT_EQ(nonFinite, 0u) << "NaN/Inf values in " << rc.name;
  EXPECT_EQ(outOfRange, 0u) << "values outside [0,1] in " << rc.name;
  const double coverage = static_cast<double>(covered) / (96 * 96);
  EXPECT_GE(coverage, rc.minCoverage) << rc.name << ": only " << coverage << " of the pixels covered";
  EXPECT_GT(Summarize(red).sd, 0.01) << rc.name << ": image (nearly) uniform";
  if (redCovered.size() > 10) {
    EXPECT_GT(Summarize(redCovered).sd, 0.005) << rc.name << ": covered part uniform";
  }
}

INSTANTIATE_TEST_SUITE_P(
    E2E, RealData,
    ::testing::Values(RealCase{"lox_post_tet", "lox_post/lox_post_tet.vtu", "Momentum", "magnitude", 2.0, 0.1},
                      RealCase{"bluntfin_hex", "bluntfin/bluntfin_hex.vtu", "Density", "", 1.0, 0.1},
                      // 116 zero-volume tets
                      RealCase{"bluntfin_tet", "bluntfin/bluntfin_tet.vtu", "Density", "", 1.0, 0.1},
                      // 3 negative-volume tets
                      RealCase{"combustor_tet", "combustor/combustor_tet.vtu", "Density", "", 1.0, 0.1}),
    [](const ::testing::TestParamInfo<RealCase>& info) { return info.param.name; });

}  // namespace
}  // namespace pbvr::test
