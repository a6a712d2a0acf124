#include "node/scene/Scene.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "node/mesh/MeshFiles.h"
#include "node/model/PresetLibrary.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

using nlohmann::json;

[[noreturn]] void Fail(const std::string& origin, const std::string& key, const std::string& what) {
  throw UsageError(origin + ": " + key + ": " + what);
}

void CheckKeys(const json& j, const std::set<std::string>& allowed, const std::string& origin,
               const std::string& where) {
  if (!j.is_object()) {
    if (where.empty()) throw UsageError(origin + ": must be a JSON object");
    Fail(origin, where, "must be an object");
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!allowed.count(it.key()))
      Fail(origin, where.empty() ? it.key() : where + "." + it.key(), "unknown key");
}

double Number(const json& j, const std::string& origin, const std::string& key) {
  if (!j.is_number()) Fail(origin, key, "must be a number");
  double v = j.get<double>();
  if (!std::isfinite(v)) Fail(origin, key, "must be finite");
  return v;
}

std::array<double, 3> Vec3(const json& j, const std::string& origin, const std::string& key) {
  if (!j.is_array() || j.size() != 3) Fail(origin, key, "must be an array of 3 numbers");
  return {Number(j[0], origin, key + "[0]"), Number(j[1], origin, key + "[1]"),
          Number(j[2], origin, key + "[2]")};
}

// An integer in [1, kMaxCount].
int PositiveInt(const json& j, const std::string& origin, const std::string& key) {
  if (!j.is_number_integer()) Fail(origin, key, "must be an integer");
  if (j.is_number_unsigned() ? j.get<uint64_t>() == 0 : j.get<int64_t>() <= 0)
    Fail(origin, key, "must be a positive integer (got " + j.dump() + ")");
  if (j.get<uint64_t>() > uint64_t(kMaxCount))
    Fail(origin, key, "must be at most " + std::to_string(kMaxCount) + " (got " + j.dump() + ")");
  return static_cast<int>(j.get<uint64_t>());
}

void ParseImage(const json& j, const std::string& origin, FrameSettings& s) {
  CheckKeys(j, {"width", "height", "background"}, origin, "image");
  if (j.contains("width")) s.width = PositiveInt(j["width"], origin, "image.width");
  if (j.contains("height")) s.height = PositiveInt(j["height"], origin, "image.height");
  if (int64_t(s.width) * s.height > kMaxPixels)
    Fail(origin, "image", "too many pixels (" + std::to_string(s.width) + "x" + std::to_string(s.height) +
                              "; width x height must be at most " + std::to_string(kMaxPixels) + ")");
  if (j.contains("background")) {
    s.background = Vec3(j["background"], origin, "image.background");
    for (double c : s.background)
      if (c < 0 || c > 1) Fail(origin, "image.background", "components must lie in [0, 1]");
  }
}

CameraSpec ParseCamera(const json& j, const std::string& origin) {
  CheckKeys(j, {"position", "focal_point", "view_up", "view_angle", "parallel_projection", "parallel_scale"},
            origin, "camera");
  CameraSpec c;
  if (!j.contains("position") || !j.contains("focal_point"))
    Fail(origin, "camera", "needs position and focal_point (or omit camera to fit the mesh)");
  c.position = Vec3(j["position"], origin, "camera.position");
  c.focalPoint = Vec3(j["focal_point"], origin, "camera.focal_point");
  if (j.contains("view_up")) c.viewUp = Vec3(j["view_up"], origin, "camera.view_up");
  if (j.contains("view_angle")) c.viewAngle = Number(j["view_angle"], origin, "camera.view_angle");
  if (!(c.viewAngle > 0 && c.viewAngle < 180)) Fail(origin, "camera.view_angle", "must lie in (0, 180) degrees");
  if (j.contains("parallel_projection")) {
    if (!j["parallel_projection"].is_boolean()) Fail(origin, "camera.parallel_projection", "must be true or false");
    c.parallel = j["parallel_projection"].get<bool>();
  }
  if (j.contains("parallel_scale")) {
    c.parallelScale = Number(j["parallel_scale"], origin, "camera.parallel_scale");
    if (!(*c.parallelScale > 0)) Fail(origin, "camera.parallel_scale", "must be > 0");
  }
  return c;
}

void ParseRender(const json& j, const std::string& origin, RenderSpec& r) {
  CheckKeys(j, {"passes", "seed", "count", "pass_sampling", "hard_core", "batch_memory_mb", "subpixel_level",
                "target_error", "subdivide", "work_budget", "converged_tiles", "predict_particles", "opacity",
                "opacity_rays"},
            origin, "render");
  if (j.contains("target_error")) {
    r.targetError = Number(j["target_error"], origin, "render.target_error");
    if (!(r.targetError > 0)) Fail(origin, "render.target_error", "must be > 0 (eq. 17 error, 0-255 scale)");
  }
  if (j.contains("converged_tiles")) {
    if (!j["converged_tiles"].is_number_unsigned() || j["converged_tiles"].get<uint64_t>() > 4096)
      Fail(origin, "render.converged_tiles", "must be an integer in [0, 4096] (tile side in pixels; 0: off)");
    r.convergedTiles = int(j["converged_tiles"].get<uint64_t>());
  }
  if (j.contains("subpixel_level")) {
    r.subpixelLevel = PositiveInt(j["subpixel_level"], origin, "render.subpixel_level");
    if (r.subpixelLevel > 16) Fail(origin, "render.subpixel_level", "must lie in [1, 16]");
  }
  if (j.contains("subdivide")) {
    if (!j["subdivide"].is_number_unsigned() || j["subdivide"].get<uint64_t>() > uint64_t(kMaxSubdivide))
      Fail(origin, "render.subdivide", "must be an integer in [0, 5] (levels of 1:8 tet refinement)");
    r.subdivide = int(j["subdivide"].get<uint64_t>());
  }
  if (j.contains("passes")) r.passes = PositiveInt(j["passes"], origin, "render.passes");
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned() || j["seed"].get<uint64_t>() > 0xFFFFFFFFull)
      Fail(origin, "render.seed", "must be an unsigned 32-bit integer");
    r.seed = static_cast<uint32_t>(j["seed"].get<uint64_t>());
  }
  if (j.contains("count")) {
    std::string m = j["count"].is_string() ? j["count"].get<std::string>() : "";
    if (m == "poisson") r.count = CountMode::kPoisson;
    else if (m == "rounding") r.count = CountMode::kRounding;
    else Fail(origin, "render.count", "must be \"poisson\" or \"rounding\"");
  }
  if (j.contains("pass_sampling")) {
    std::string m = j["pass_sampling"].is_string() ? j["pass_sampling"].get<std::string>() : "";
    if (m == "stratified") r.passSampling = PassSampling::kStratified;
    else if (m == "independent") r.passSampling = PassSampling::kIndependent;
    else Fail(origin, "render.pass_sampling", "must be \"stratified\" or \"independent\"");
  }
  if (j.contains("opacity")) {
    std::string m = j["opacity"].is_string() ? j["opacity"].get<std::string>() : "";
    if (m == "passes") r.opacity = Opacity::kPasses;
    else if (m == "rays") r.opacity = Opacity::kRays;
    else if (m == "auto") r.opacity = Opacity::kAuto;
    else Fail(origin, "render.opacity", "must be \"auto\", \"passes\" or \"rays\"");
  }
  if (j.contains("opacity_rays")) {
    r.opacityRays = PositiveInt(j["opacity_rays"], origin, "render.opacity_rays");
    if (r.opacityRays > 16) Fail(origin, "render.opacity_rays", "must lie in [1, 16] (rays per pixel side)");
  }
  if (j.contains("predict_particles")) {
    if (!j["predict_particles"].is_boolean()) Fail(origin, "render.predict_particles", "must be true or false");
    r.predictParticles = j["predict_particles"].get<bool>();
  }
  if (j.contains("hard_core")) {
    if (!j["hard_core"].is_boolean()) Fail(origin, "render.hard_core", "must be true or false");
    r.hardCore = j["hard_core"].get<bool>();
  }
  if (r.subdivide > 0 && r.count != CountMode::kPoisson)
    Fail(origin, "render.subdivide", "needs render.count \"poisson\" (eq. 9 rounding needs each child's integral)");
  if (j.contains("batch_memory_mb")) {
    r.batchMemoryMB = Number(j["batch_memory_mb"], origin, "render.batch_memory_mb");
    if (!(r.batchMemoryMB >= 1)) Fail(origin, "render.batch_memory_mb", "must be >= 1");
  }
  if (j.contains("work_budget")) {
    r.workBudget = Number(j["work_budget"], origin, "render.work_budget");
    if (!(r.workBudget >= 1) || !std::isfinite(r.workBudget))
      Fail(origin, "render.work_budget", "must be a finite number of candidates >= 1");
  }
}

// "color_field" and "color_component": the colour from a second array (docs/scene.md).
void ParseColourField(const json& doc, const std::string& origin, FieldRequest& f) {
  if (doc.contains("color_component") && !doc.contains("color_field"))
    Fail(origin, "color_component", "needs color_field");
  if (!doc.contains("color_field")) return;
  if (!doc["color_field"].is_string() || doc["color_field"].get<std::string>().empty())
    Fail(origin, "color_field", "must be the name of a point or cell array");
  f.colorName = doc["color_field"].get<std::string>();
  if (doc.contains("color_component")) {
    const json& c = doc["color_component"];
    if (c.is_number_unsigned()) f.colorComponent = std::to_string(c.get<uint64_t>());
    else if (c.is_string() && (c.get<std::string>() == "magnitude")) f.colorComponent = "magnitude";
    else Fail(origin, "color_component", "must be \"magnitude\" or a component index >= 0");
  }
}

FieldRequest ParseField(const json& doc, const std::string& origin) {
  FieldRequest f;
  if (!doc.contains("field") || !doc["field"].is_string() || doc["field"].get<std::string>().empty())
    Fail(origin, "field", "required: the name of a point or cell array");
  f.name = doc["field"].get<std::string>();
  if (doc.contains("component")) {
    const json& c = doc["component"];
    if (c.is_number_unsigned()) f.component = std::to_string(c.get<uint64_t>());
    else if (c.is_string() && (c.get<std::string>() == "magnitude")) f.component = "magnitude";
    else Fail(origin, "component", "must be \"magnitude\" or a component index >= 0");
  }
  ParseColourField(doc, origin, f);
  return f;
}

json ParseJson(const std::string& text, const std::string& origin) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e400
    std::string msg = e.what();
    throw UsageError(origin + ": invalid JSON: " + msg.substr(msg.find(']') + 2));
  }
}

// The frame keys of a scene or frame object: image, camera, transfer_function, render.
void ParseFrameKeys(const json& doc, const std::string& sceneDir, const std::string& origin, FrameSettings& s) {
  if (doc.contains("image")) ParseImage(doc["image"], origin, s);
  if (doc.contains("camera")) s.camera = ParseCamera(doc["camera"], origin);
  if (!doc.contains("transfer_function")) Fail(origin, "transfer_function", "required");
  try {
    s.transferFunction = ParseTransferFunction(doc["transfer_function"], sceneDir);
  } catch (const UsageError& e) {
    throw UsageError(origin + ": " + e.what());
  }
  if (s.transferFunction.points.empty())  // docs/scene.md: required unless the preset gives them
    Fail(origin, "transfer_function.Points", "required: opacity control points (in the scene or its preset)");
  if (doc.contains("render")) ParseRender(doc["render"], origin, s.render);
}

}  // namespace

Scene ParseScene(const std::string& jsonText, const std::string& sceneDir, const std::string& origin) {
  json doc = ParseJson(jsonText, origin);
  CheckKeys(doc, {"mesh", "field", "component", "image", "camera", "transfer_function", "render", "time", "camera_path",
                  "color_field", "color_component"}, origin, "");
  Scene s;
  s.sceneDir = sceneDir;
  if (!doc.contains("mesh") || !doc["mesh"].is_string() || doc["mesh"].get<std::string>().empty())
    Fail(origin, "mesh", "required: path of the mesh file");
  std::filesystem::path mesh = doc["mesh"].get<std::string>();
  s.meshPath = (mesh.is_absolute() ? mesh : std::filesystem::path(sceneDir) / mesh).lexically_normal().string();
  s.field = ParseField(doc, origin);
  ParseFrameKeys(doc, sceneDir, origin, s);
  if (doc.contains("time")) s.time = ParseTimeSpec(doc["time"], origin + ": time");
  if (doc.contains("camera_path")) s.cameraPath = ParseCameraPath(doc["camera_path"], origin);
  s.field.nanAllowed = s.transferFunction.nan != NanMode::kError;
  if (const json& tf = doc["transfer_function"]; tf.contains("preset")) {
    const json& p = tf["preset"];
    const json* file = p.is_string() ? (FindBuiltinPreset(p.get<std::string>()) ? nullptr : &p) : p.is_object() && p.contains("file") && p["file"].is_string() ? &p["file"] : nullptr;
    if (file) {
      const std::filesystem::path preset = file->get<std::string>();
      s.presetPath = (preset.is_relative() ? std::filesystem::path(sceneDir) / preset : preset).string();
    }
  }
  return s;
}

CameraSpec ParseCameraObject(const nlohmann::json& j, const std::string& origin) { return ParseCamera(j, origin); }

void OverrideSceneKeys(FrameSettings& s, const nlohmann::json& keys, const std::string& origin) {
  CheckKeys(keys, {"image", "render"}, origin, "");
  if (keys.contains("image")) ParseImage(keys["image"], origin, s);
  if (keys.contains("render")) ParseRender(keys["render"], origin, s.render);
}

std::vector<std::string> SceneInputFiles(const Scene& scene, const std::string& scenePath) {
  std::vector<std::string> files = MeshFiles(scene.meshPath);
  files.push_back(scenePath);
  if (!scene.presetPath.empty()) files.push_back(scene.presetPath);
  return files;
}

FrameSettings ParseFrameSettings(const std::string& jsonText, const std::string& baseDir) {
  const std::string origin = "frame";
  json doc = ParseJson(jsonText, origin);
  CheckKeys(doc, {"image", "camera", "transfer_function", "render", "first_pass"}, origin, "");
  FrameSettings s;
  ParseFrameKeys(doc, baseDir.empty() ? "." : baseDir, origin, s);
  if (doc.contains("first_pass")) {
    if (!doc["first_pass"].is_number_unsigned() || doc["first_pass"].get<uint64_t>() > 0x7FFFFFFFull)
      Fail(origin, "first_pass", "must be an integer in [0, 2^31)");
    s.firstPass = uint32_t(doc["first_pass"].get<uint64_t>());
  }
  return s;
}

std::string ReadSceneText(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw UsageError(path + ": no such scene file");
  std::ifstream in(path);
  if (!in) throw UsageError(path + ": cannot open scene file");
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw UsageError(path + ": cannot read scene file");
  return text.str();
}

Scene LoadScene(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  return ParseScene(ReadSceneText(path), dir.empty() ? "." : dir, path);
}

SceneRequest ParseSceneRequest(const std::string& sceneText, const std::string& requestText,
                               const std::string& sceneDir, const std::string& origin) {
  json doc = ParseJson(sceneText, origin + ": scene"), req = ParseJson(requestText, origin);
  CheckKeys(req, {"output", "camera", "transfer_function", "render", "first_pass"}, origin, "");
  SceneRequest r;
  if (!req.contains("output") || !req["output"].is_string() || req["output"].get<std::string>().empty())
    Fail(origin, "output", "required: the image path (.png, .exr, .tif)");
  r.output = req["output"].get<std::string>();
  if (req.contains("first_pass")) {
    if (!req["first_pass"].is_number_unsigned() || req["first_pass"].get<uint64_t>() > 0x7FFFFFFFull)
      Fail(origin, "first_pass", "must be an integer in [0, 2^31)");
    r.firstPass = uint32_t(req["first_pass"].get<uint64_t>());
  }
  for (const char* key : {"camera", "transfer_function"})
    if (req.contains(key)) doc[key] = req[key];
  if (req.contains("render")) {
    CheckKeys(req["render"], {"passes", "seed", "count", "pass_sampling", "hard_core", "batch_memory_mb",
                              "target_error", "subdivide", "work_budget", "converged_tiles", "predict_particles", "opacity",
                              "opacity_rays"}, origin, "render");
    if (!doc.contains("render")) doc["render"] = json::object();
    for (auto it = req["render"].begin(); it != req["render"].end(); ++it) doc["render"][it.key()] = it.value();
  }
  r.scene = ParseScene(doc.dump(), sceneDir, origin);
  return r;
}

}  // namespace pbvr
