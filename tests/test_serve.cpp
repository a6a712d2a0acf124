// The request loop (`pbvr serve`): every frame is the image `pbvr render` makes of the same scene
// with the request's overrides, byte for byte, whatever frames came before it; one JSON answer per
// request; a bad request ends the server with one line naming the request and the key.
#include <gtest/gtest.h>

#include <sstream>

#include "tests/RenderHarness.h"
#include "tests/TestMeshes.h"

namespace pbvr::test {
namespace {

struct ServeDir {
  std::string dir, scene;
  nlohmann::json doc;
};

// A 3x3x2-cube box of tets with a linear field, 40x32 pixels, 4 passes.
ServeDir MakeServeDir(const std::string& tag) {
  ServeDir d;
  d.dir = MakeTempDir(tag);
  auto grid = MakeBoxMesh(Box{{-0.8, -0.8, -0.5}, {0.8, 0.8, 0.5}}, 3, 3, 2, CubeSplit::kSixTets);
  AddLinearPointField(grid, "f", 0.0, {0.5, 0.3, 1.0});
  WriteMesh(grid, d.dir + "/mesh.vtu");
  CameraModel cam;
  cam.position = {0.3, 0.2, 5};
  d.doc = StandardScene("mesh.vtu", 40, 32, cam);
  d.scene = d.dir + "/scene.json";
  WriteJson(d.doc, d.scene);
  return d;
}

RunResult Serve(const ServeDir& d, const std::vector<nlohmann::json>& requests, const std::string& extraLines = "") {
  std::string text;
  for (const auto& r : requests) text += r.dump() + "\n\n";  // blank lines are skipped
  WriteText(d.dir + "/requests.jsonl", text + extraLines);
  return RunPbvr({"serve", d.scene}, {}, "", 240, d.dir + "/requests.jsonl");
}

// `pbvr render` of `doc` (written to dir/name.json) into dir/name.exr; returns the bytes.
std::string RenderBytes(const ServeDir& d, const nlohmann::json& doc, const std::string& name,
                        const std::vector<std::string>& extra = {}) {
  WriteJson(doc, d.dir + "/" + name + ".json");
  std::vector<std::string> args{"render", d.dir + "/" + name + ".json", "-o", d.dir + "/" + name + ".exr"};
  args.insert(args.end(), extra.begin(), extra.end());
  RunResult r = RunPbvr(args);
  EXPECT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  return ReadBytes(d.dir + "/" + name + ".exr");
}

std::vector<nlohmann::json> Answers(const std::string& out) {
  std::vector<nlohmann::json> v;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) v.push_back(nlohmann::json::parse(line));
  return v;
}

TEST(Serve, FramesEqualRendersOfTheOverriddenScene) {
  const ServeDir d = MakeServeDir("serve");
  CameraModel side;
  side.position = {4.0, 1.0, 2.5};
  nlohmann::json tf = d.doc["transfer_function"];
  tf["Points"] = {0, 0.6, 0.5, 0, 1, 0.1, 0.5, 0};
  const std::string o = d.dir + "/";
  RunResult r = Serve(d, {{{"output", o + "a.exr"}},
                          {{"output", o + "b.exr"}, {"camera", side.ToJson()}},
                          {{"output", o + "c.exr"}, {"transfer_function", tf}, {"render", {{"passes", 3}}}},
                          {{"output", o + "d.exr"}},
                          {{"output", o + "e.exr"}, {"first_pass", 2}, {"render", {{"passes", 1}, {"seed", 7}}}}});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;

  const std::string plain = RenderBytes(d, d.doc, "plain");
  ASSERT_FALSE(plain.empty());
  EXPECT_TRUE(ReadBytes(o + "a.exr") == plain) << "first frame differs from pbvr render";
  EXPECT_TRUE(ReadBytes(o + "d.exr") == plain) << "a frame after a camera and transfer-function change differs";
  nlohmann::json sideDoc = d.doc;
  sideDoc["camera"] = side.ToJson();
  EXPECT_TRUE(ReadBytes(o + "b.exr") == RenderBytes(d, sideDoc, "side")) << "camera override";
  nlohmann::json tfDoc = d.doc;
  tfDoc["transfer_function"] = tf;
  tfDoc["render"]["passes"] = 3;
  EXPECT_TRUE(ReadBytes(o + "c.exr") == RenderBytes(d, tfDoc, "tf")) << "transfer function + passes override";
  nlohmann::json seedDoc = d.doc;
  seedDoc["render"]["seed"] = 7;
  EXPECT_TRUE(ReadBytes(o + "e.exr") == RenderBytes(d, seedDoc, "seed", {"--first-pass", "2", "--passes", "1"}))
      << "first_pass + seed override";
  EXPECT_FALSE(ReadBytes(o + "b.exr") == plain);
  EXPECT_FALSE(ReadBytes(o + "c.exr") == plain);

  const auto answers = Answers(r.out);
  ASSERT_EQ(answers.size(), 6u) << r.out;
  EXPECT_EQ(answers[0].value("ready", false), true);
  EXPECT_TRUE(answers[0]["stages_seconds"].contains("read"));
  const int passes[] = {4, 4, 3, 4, 1};
  for (int k = 1; k <= 5; ++k) {
    EXPECT_EQ(answers[k]["request"], k);
    EXPECT_EQ(answers[k]["passes"], passes[k - 1]);
    EXPECT_GT(answers[k]["frame_seconds"].get<double>(), 0.0);
    EXPECT_GT(answers[k]["particles"].get<uint64_t>(), 0u);
  }
}

void ExpectBadRequest(const ServeDir& d, const std::string& line, const std::string& mention) {
  const std::string first = d.dir + "/first.exr";
  std::remove(first.c_str());
  RunResult r = Serve(d, {{{"output", first}}}, line + "\n");
  EXPECT_EQ(r.exitCode, 2) << r.command << " with request: " << line << "\n" << r.err;
  EXPECT_TRUE(IsOneLine(r.err)) << r.err;
  EXPECT_NE(r.err.find("request 2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(mention), std::string::npos) << line << " -> " << r.err;
  EXPECT_TRUE(FileExists(first)) << "the good request before the bad one was not rendered";
  EXPECT_EQ(Answers(r.out).size(), 2u) << r.out;
}

TEST(Serve, BadRequestsEndTheServerNamingRequestAndKey) {
  const ServeDir d = MakeServeDir("serve_err");
  const std::string o = d.dir + "/x.exr";
  ExpectBadRequest(d, "{\"output\": ", "invalid JSON");
  ExpectBadRequest(d, "[1, 2]", "must be a JSON object");
  ExpectBadRequest(d, "{\"render\": {\"passes\": 2}}", "output");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"image\": {\"width\": 8}}", "image");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"render\": {\"passes\": 0}}", "render.passes");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"render\": {\"subpixel_level\": 2}}", "render.subpixel_level");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"camera\": {\"position\": [0, 0, 1]}}", "camera");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"transfer_function\": {\"Points\": [0, 2, 0.5, 0]}}",
                   "transfer_function");
  ExpectBadRequest(d, "{\"output\": \"" + o + "\", \"render\": {\"predict_particles\": 1}}",
                   "render.predict_particles");
  ExpectBadRequest(d, "{\"output\": \"" + d.dir + "/x.jpg\"}", "x.jpg");
  ExpectBadRequest(d, "{\"output\": \"" + d.dir + "/no/such/dir/x.exr\"}", "no such directory");
}

// The particle prediction (ParticleExpectation.h) runs only for a frame that asks for it
// (render.predict_particles), whose answer alone names it; it never changes the image.
TEST(Serve, ParticlesArePredictedOnlyWhereAsked) {
  const ServeDir d = MakeServeDir("serve_predict");
  const std::string o = d.dir + "/";
  CameraModel side;
  side.position = {4.0, 1.0, 2.5};
  RunResult r = Serve(d, {{{"output", o + "a.exr"}},
                          {{"output", o + "b.exr"}, {"render", {{"predict_particles", true}}}},
                          {{"output", o + "c.exr"}},
                          {{"output", o + "d.exr"}, {"camera", side.ToJson()}, {"render", {{"predict_particles", true}}}},
                          {{"output", o + "e.exr"}, {"camera", side.ToJson()}}});
  ASSERT_EQ(r.exitCode, 0) << r.command << "\n" << r.err;
  const auto answers = Answers(r.out);
  ASSERT_EQ(answers.size(), 6u) << r.out;
  for (int k : {1, 3, 5}) {
    EXPECT_FALSE(answers[size_t(k)].contains("predicted_particles")) << answers[size_t(k)].dump();
    EXPECT_FALSE(answers[size_t(k)].contains("predicted_particles_bounds")) << answers[size_t(k)].dump();
  }
  for (int k : {2, 4}) {
    const nlohmann::json& t = answers[size_t(k)];
    ASSERT_TRUE(t.contains("predicted_particles")) << t.dump();
    const double lo = t["predicted_particles_bounds"][0].get<double>(), hi = t["predicted_particles_bounds"][1].get<double>();
    EXPECT_GT(t["predicted_particles"].get<double>(), 0.0);
    EXPECT_LE(lo, t["predicted_particles"].get<double>());
    EXPECT_LE(t["predicted_particles"].get<double>(), hi);
  }
  const std::string a = ReadBytes(o + "a.exr");
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(ReadBytes(o + "b.exr") == a) << "predicting the particles changed the image";
  EXPECT_TRUE(ReadBytes(o + "c.exr") == a);
  EXPECT_TRUE(ReadBytes(o + "e.exr") == ReadBytes(o + "d.exr")) << "predicting the particles changed the image";
}

TEST(Serve, EmptyInputRendersNothing) {
  const ServeDir d = MakeServeDir("serve_empty");
  RunResult r = Serve(d, {});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  ASSERT_EQ(Answers(r.out).size(), 1u) << r.out;
  EXPECT_EQ(Answers(r.out)[0].value("ready", false), true);
}

}  // namespace
}  // namespace pbvr::test
