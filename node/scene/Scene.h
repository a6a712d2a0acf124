// The scene file (docs/scene.md): mesh, field, image, camera, transfer function, render settings.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pbvr/Settings.hpp"
#include "node/model/TransferFunction.h"
#include "node/scene/CameraPath.h"
#include "node/scene/TimeSpec.h"

namespace pbvr {

// The caps of the scene file (docs/scene.md), which the command line's overrides obey too.
inline constexpr int64_t kMaxCount = int64_t(1) << 20;   // image.width, image.height, render.passes
inline constexpr int64_t kMaxPixels = int64_t(1) << 28;  // image.width x image.height

// A scene file: the mesh and field, and the frame settings.
struct Scene : FrameSettings {
  std::string meshPath;   // resolved against the scene file's directory
  std::string sceneDir;
  std::string presetPath;  // transfer_function.preset resolved like meshPath; "" without one
  FieldRequest field;
  std::optional<TimeSpec> time;          // "time": the steps of a series to render
  std::optional<CameraPath> cameraPath;  // "camera_path": a camera per frame
};

// Reads and validates a scene file; throws UsageError naming the file and key at fault.
Scene LoadScene(const std::string& path);
// The text of a scene file (UsageError if it cannot be read).
std::string ReadSceneText(const std::string& path);

// One frame request of `pbvr serve` (docs/scene.md, "Requests"): the scene with "camera" and
// "transfer_function" replaced and "render" keys overridden, the output image and first pass.
struct SceneRequest {
  Scene scene;
  std::string output;
  uint32_t firstPass = 0;
};
// `sceneText`: the scene file's JSON; `requestText`: one request object. Throws UsageError
// prefixed with `origin` ("request 3: render.passes: ...").
SceneRequest ParseSceneRequest(const std::string& sceneText, const std::string& requestText,
                               const std::string& sceneDir, const std::string& origin);
// Same from parsed JSON text (`origin` names the source in messages).
Scene ParseScene(const std::string& jsonText, const std::string& sceneDir, const std::string& origin);

// A "camera" object (docs/scene.md); messages start with `origin` ("scene.json: camera_path.keys[0]").
CameraSpec ParseCameraObject(const nlohmann::json& j, const std::string& origin);

// Command-line overrides of scene keys, checked by the scene file's own rules (types, caps):
// `keys` is {"image": {...}, "render": {...}} with the keys a flag sets; messages start with
// `origin`, the flag ("--passes: render.passes: must be a positive integer (got -1)").
void OverrideSceneKeys(FrameSettings& settings, const nlohmann::json& keys, const std::string& origin);

// The files a render of `scene` (read from `scenePath`) reads, which no output may replace: the
// mesh (a .pvtu with its pieces), the scene file and the transfer function's preset.
std::vector<std::string> SceneInputFiles(const Scene& scene, const std::string& scenePath);

}  // namespace pbvr
