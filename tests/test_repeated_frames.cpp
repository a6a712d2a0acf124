// Repeated frames of one session (`pbvr serve`, and pbvr::Renderer::Render called again and again:
// tests/api/repeat_driver.cpp) render exactly what a fresh one-shot render of the same scene and
// settings renders, byte for byte, on a hexahedral and a tetrahedral mesh, with fixed passes and
// with a target error; and an error-target frame's estimate agrees with its error measured against
// the independent CPU ray cast, whichever frame of the session it is. Before the z-buffer fill fix
// (ParticleRenderer: a batch larger than the last fill read what older batches, of earlier frames
// too, had left there), later frames of a session counted stale fragments: they stopped at other
// pass counts, biased (docs/performance.md, Error-target mode).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/StatTest.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

constexpr int kSize = 48;
constexpr double kTarget = 3.0;
// The serve-against-fresh frames' target: with the default opacity from rays, low enough that the
// target frames take more passes than the fixed ones (and batches past their z-buffers' fill).
constexpr double kServeTarget = 0.8;
constexpr int kMaxPasses = 4096;  // the cap of the error-target frames (never reached here)
constexpr int kTimeoutS = 240;

struct Session {
  std::string dir, scene;
  nlohmann::json doc;
};

// A box of 6 x 6 x 6 cubes as hexahedra or as six tetrahedra each, with a linear field through a
// kinked transfer function, seen obliquely in perspective (background, thin and thick parts).
Session MakeSession(const std::string& tag, CubeSplit split, uint32_t seed) {
  Session s;
  s.dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-1, -1, -1}, {1, 1, 1}}, 6, 6, 6, split);
  AddLinearPointField(grid, "f", 0.0, {0.25, 0.15, 0.1});
  WriteMesh(grid, s.dir + "/box.vtu");
  CameraModel cam;
  cam.position = {3.5, -4.5, 2.8};
  cam.focalPoint = {0, 0, 0};
  cam.viewUp = {0, 0, 1};
  s.doc = {{"mesh", "box.vtu"}, {"field", "f"},
           {"image", {{"width", kSize}, {"height", kSize}, {"background", {0.1, 0.1, 0.1}}}},
           {"camera", cam.ToJson()},
           {"transfer_function",
            {{"RGBPoints", {-0.5, 0.1, 0.2, 0.9, 0.0, 0.9, 0.9, 0.9, 0.5, 0.9, 0.1, 0.1}},
             {"Points", {-0.5, 0.02, 0.5, 0.0, 0.0, 0.1, 0.5, 0.0, 0.3, 0.05, 0.5, 0.0, 0.5, 0.9, 0.5, 0.0}},
             {"unit_distance", 0.8}}},
           {"render", {{"passes", 16}, {"seed", int(seed & 0x7FFFFFFFu)}}}};
  s.scene = s.dir + "/scene.json";
  WriteJson(s.doc, s.scene);
  return s;
}

std::vector<nlohmann::json> Answers(const std::string& out) {
  std::vector<nlohmann::json> v;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) v.push_back(nlohmann::json::parse(line));
  return v;
}

// `pbvr serve` of `requests` on `ranks` ranks; the answers after the "ready" line.
std::vector<nlohmann::json> Serve(const Session& s, int ranks, const std::vector<nlohmann::json>& requests) {
  std::string text;
  for (const auto& r : requests) text += r.dump() + "\n";
  const std::string input = s.dir + "/requests" + std::to_string(ranks) + ".jsonl";
  WriteText(input, text);
  RunResult r = RunMpiBinary(PBVR_BINARY, s.dir, ranks, {"serve", s.scene}, input, "", kTimeoutS);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  std::vector<nlohmann::json> answers = Answers(r.out);
  if (!answers.empty() && answers.front().contains("ready")) answers.erase(answers.begin());
  EXPECT_EQ(answers.size(), requests.size()) << r.out << r.err;
  return answers;
}

// A fresh one-shot `pbvr render` of the scene with the request's render keys; its timings JSON.
nlohmann::json FreshRender(const Session& s, const nlohmann::json& render, const std::string& out) {
  nlohmann::json doc = s.doc;
  for (auto& [k, v] : render.items()) doc["render"][k] = v;
  const std::string scene = s.dir + "/" + out + ".json", timings = s.dir + "/" + out + "_timings.json";
  WriteJson(doc, scene);
  RunResult r = RunPbvr({"render", scene, "-o", s.dir + "/" + out + ".exr", "--timings", timings});
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return nlohmann::json::parse(ReadBytes(timings));
}

// Frames of fixed passes (one batch each at this size) and error-target frames in an order that
// makes a batch larger than the last z-buffer fill: 160 passes, 160 of another seed, 24 three
// times (the third fills), 160 (the first batch past that fill), the target three times, 160, the
// target, 24. Every one is the fresh render's bytes, on 1 and 2 ranks. (Before the fill fix the
// sixth frame counted the other seed's fragments as its own, and a target frame after a larger
// frame stopped at another pass count.)
TEST(RepeatedFrames, ServeFramesEqualFreshRendersOnHexAndTetMeshes) {
  const nlohmann::json fixed = {{"passes", 24}}, larger = {{"passes", 160}},
                       target = {{"passes", kMaxPasses}, {"target_error", kServeTarget}};
  nlohmann::json other = larger;
  const std::vector<std::string> frames = {"larger", "other", "fixed", "fixed", "fixed", "larger",
                                           "target", "target", "target", "larger", "target", "fixed"};
  for (const auto& [name, split] : {std::pair{"hex", CubeSplit::kHex}, std::pair{"tet", CubeSplit::kSixTets}}) {
    const Session s = MakeSession(std::string("repeat-serve-") + name, split, TestSeed(5));
    other["seed"] = s.doc["render"]["seed"].get<int>() ^ 1;
    const std::map<std::string, nlohmann::json> render = {
        {"fixed", fixed}, {"larger", larger}, {"other", other}, {"target", target}};
    const nlohmann::json freshFixed = FreshRender(s, fixed, "fresh_fixed"),
                         freshLarger = FreshRender(s, larger, "fresh_larger"),
                         freshOther = FreshRender(s, other, "fresh_other"),
                         freshTarget = FreshRender(s, target, "fresh_target");
    ASSERT_LT(freshTarget["passes"].get<int>(), kMaxPasses) << "the target was not reached";
    ASSERT_GT(freshTarget["passes"].get<int>(), 24) << "the target needs more passes than the fixed frame";
    for (int ranks : {1, 2}) {
      std::vector<nlohmann::json> requests;
      for (size_t k = 0; k < frames.size(); ++k)
        requests.push_back({{"output", s.dir + "/r" + std::to_string(ranks) + "_" + std::to_string(k) + ".exr"},
                            {"render", render.at(frames[k])}});
      const std::vector<nlohmann::json> answers = Serve(s, ranks, requests);
      ASSERT_EQ(answers.size(), frames.size());
      for (size_t k = 0; k < frames.size(); ++k) {
        const std::string& kind = frames[k];
        const nlohmann::json& fresh = kind == "fixed"    ? freshFixed
                                      : kind == "larger" ? freshLarger
                                      : kind == "other"  ? freshOther
                                                         : freshTarget;
        SCOPED_TRACE(std::string(name) + " mesh, " + std::to_string(ranks) + " rank(s), frame " + std::to_string(k + 1) +
                     " (" + kind + "), " + s.dir);
        EXPECT_EQ(answers[k]["passes"], fresh["passes"]) << "the frame stopped at another pass count";
        // (The estimate is a sum over each rank's pixels, then over the ranks: equal to rounding.)
        EXPECT_NEAR(answers[k]["estimated_error"].get<double>(), fresh["estimated_error"].get<double>(),
                    1e-9 * fresh["estimated_error"].get<double>());
        EXPECT_TRUE(ReadBytes(requests[k]["output"]) == ReadBytes(s.dir + "/fresh_" + kind + ".exr"))
            << "the frame's image differs from a fresh render's";
      }
    }
  }
}

// The same through the C++ API: one renderer rendering fixed and error-target frames again and
// again, each against a fresh renderer's frame (tests/api/repeat_driver.cpp), on 1 and 2 ranks.
TEST(RepeatedFrames, LibraryFramesEqualFreshRenderersOnHexAndTetMeshes) {
  const std::string dir = MakeTempDir("repeat-library");
  for (const std::string kind : {"hex", "tet"})
    for (int ranks : {1, 2}) {
      RunResult r = RunMpiBinary(PBVR_REPEAT_DRIVER, dir, ranks, {kind}, "/dev/null", "", kTimeoutS);
      EXPECT_EQ(r.exitCode, 0) << kind << " on " << ranks << " rank(s): " << r.command << "\n" << r.err;
      EXPECT_NE(r.out.find("repeat: ok"), std::string::npos) << r.out;
    }
}

// Per pixel i, q_i = sum over RGB of (255 (a - b))^2: eq. 17's E^2 is the mean of q over the pixels.
std::vector<double> SquaredErrors(const std::string& a, const std::string& b) {
  const Image A = ReadImage(a), B = ReadImage(b);
  EXPECT_EQ(A.width, B.width);
  EXPECT_EQ(A.height, B.height);
  std::vector<double> q;
  for (int y = 0; y < A.height; ++y)
    for (int x = 0; x < A.width; ++x) {
      double sum = 0;
      for (int c = 0; c < 3; ++c) {
        const double d = 255.0 * (A.At(x, y, c) - B.At(x, y, c));
        sum += d * d;
      }
      q.push_back(sum);
    }
  return q;
}

// Each error-target frame of a session (after a fixed frame; the second seed's frame repeated)
// against the ray cast (4 x 4 rays per pixel: PBVR's pixel is a box filter over its footprint).
// What a wrong frame does (stale fragments, a biased image) is raise the measured error above the
// estimate, so the test is one-sided: under the null hypothesis (the frame is unbiased), E[mean q]
// = E[estimate^2] + b^2 at most, b^2 the ray cast's own squared error, small here, and less where
// the passes are stratified (the default: passes of a block of 64 are negatively correlated, so
// the i.i.d. estimate is on the pessimistic side; 3 fresh seeds x 8 frames gave z from -4.6 to
// +0.9). z = (mean q - estimate^2) / SE(mean q), the M = 48^2 pixels taken as independent;
// family-wise false-alarm rate 1e-3 over the 8 comparisons (2 meshes x 4 frames), Bonferroni, one
// sided: z < TwoSidedZ(2 * 1e-3 / 8) = 3.66. The bug this guards against gave E 2.57 and 5.39
// where the estimate said 2 (z far above 10 at this M). The other side is a fixed bound, not a
// statistical one: a measured E below estimate / 1.3 means an estimate too pessimistic to steer by.
TEST(RepeatedFrames, ErrorTargetEstimateAgreesWithRayCastInEveryFrame) {
  const double bound = TwoSidedZ(2 * 1e-3 / 8);  // one-sided at 1e-3 / 8
  for (const auto& [name, split] : {std::pair{"hex", CubeSplit::kHex}, std::pair{"tet", CubeSplit::kSixTets}}) {
    const Session s = MakeSession(std::string("repeat-estimate-") + name, split, TestSeed(7));
    RunResult ref = RunPbvr({"raycast", s.scene, "-o", s.dir + "/ref.exr", "--rays-per-pixel", "4"});
    ASSERT_EQ(ref.exitCode, 0) << ref.err;
    const uint32_t seeds[4] = {TestSeed(11), TestSeed(12), TestSeed(13), TestSeed(12)};
    std::vector<nlohmann::json> requests = {{{"output", s.dir + "/warm.exr"}, {"render", {{"passes", 200}}}}};
    for (int k = 0; k < 4; ++k)
      requests.push_back({{"output", s.dir + "/t" + std::to_string(k) + ".exr"},
                          {"render", {{"passes", kMaxPasses}, {"target_error", kTarget},
                                      {"seed", int(seeds[k] & 0x7FFFFFFFu)}}}});
    const std::vector<nlohmann::json> answers = Serve(s, 2, requests);
    ASSERT_EQ(answers.size(), requests.size());
    for (int k = 0; k < 4; ++k) {
      const nlohmann::json& a = answers[size_t(k) + 1];
      const double estimate = a["estimated_error"].get<double>();
      const MeanSe q = Summarize(SquaredErrors(requests[size_t(k) + 1]["output"], s.dir + "/ref.exr"));
      const double z = (q.mean - estimate * estimate) / q.se;
      SCOPED_TRACE(std::string(name) + " frame " + std::to_string(k + 2) + ": seed " + std::to_string(seeds[k]) +
                   ", passes " + std::to_string(a["passes"].get<int>()) + ", estimate " + std::to_string(estimate) +
                   ", E against the ray cast " + std::to_string(std::sqrt(q.mean)) + ", z " + std::to_string(z) +
                   " (" + s.dir + ")");
      std::printf("%s frame %d: %d passes, estimate %.4f, E against the ray cast %.4f, z %.2f\n", name, k + 2,
                  a["passes"].get<int>(), estimate, std::sqrt(q.mean), z);
      EXPECT_LE(estimate, kTarget);
      EXPECT_LT(a["passes"].get<int>(), kMaxPasses) << "the target was not reached";
      EXPECT_LT(z, bound) << "the measured error is above what the frame's estimate says: a biased frame";
      EXPECT_GT(std::sqrt(q.mean), estimate / 1.3) << "the estimate is far too pessimistic";
    }
    EXPECT_EQ(answers[2]["passes"], answers[4]["passes"]) << "the same request gave another frame";
  }
}

// Real data (skipped without ../shared): combustor_hex (43 k hexahedra) at 256 x 256 on 2 ranks, the
// scene of the reported bug: three error-target frames and a fixed one after them, each the fresh
// render's bytes. (Before the fix its third frame stopped after 8 passes with an estimate of 0.)
TEST(RepeatedFrames, CombustorHexServeRepeatsEqualFreshRender) {
  const std::string mesh = SharedDataPath("combustor/combustor_hex.vtu");
  if (!std::filesystem::exists(mesh)) GTEST_SKIP() << mesh << " not present";
  Session s;
  s.dir = MakeTempDir("repeat-combustor");
  s.doc = nlohmann::json::parse(ReadBytes(std::string(PBVR_SOURCE_DIR) + "/scenes/combustor_hex.json"));
  s.doc["mesh"] = mesh;
  s.doc["image"]["width"] = s.doc["image"]["height"] = 256;
  s.scene = s.dir + "/scene.json";
  WriteJson(s.doc, s.scene);
  const nlohmann::json target = {{"passes", kMaxPasses}, {"target_error", 4.0}}, fixed = {{"passes", 32}};
  const nlohmann::json freshTarget = FreshRender(s, target, "fresh_target"), freshFixed = FreshRender(s, fixed, "fresh_fixed");
  std::vector<nlohmann::json> requests;
  for (int k = 0; k < 4; ++k)
    requests.push_back({{"output", s.dir + "/r" + std::to_string(k) + ".exr"}, {"render", k < 3 ? target : fixed}});
  const std::vector<nlohmann::json> answers = Serve(s, 2, requests);
  ASSERT_EQ(answers.size(), requests.size());
  for (int k = 0; k < 4; ++k) {
    const bool isTarget = k < 3;
    SCOPED_TRACE("frame " + std::to_string(k + 1) + (isTarget ? " (target)" : " (fixed)") + ", " + s.dir);
    EXPECT_EQ(answers[size_t(k)]["passes"], (isTarget ? freshTarget : freshFixed)["passes"]);
    EXPECT_TRUE(ReadBytes(requests[size_t(k)]["output"]) ==
                ReadBytes(s.dir + (isTarget ? "/fresh_target.exr" : "/fresh_fixed.exr")))
        << "the frame's image differs from a fresh render's";
  }
}

}  // namespace
}  // namespace pbvr::test
