// The scene key "camera_path" (docs/scene.md): a camera per frame of a sequence, from key frames
// interpolated smoothly or from an orbit about the focal point.
#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pbvr/Settings.hpp"

namespace pbvr {

struct CameraKey {
  double at = 0;          // a frame index, or with `fraction` a fraction of the sequence in [0, 1]
  bool fraction = false;
  CameraSpec camera;
};

struct CameraOrbit {
  std::array<double, 3> axis{0, 0, 1};  // world direction, through the focal point
  double degreesPerFrame = 0;           // right-handed about `axis`
};

struct CameraPath {
  std::vector<CameraKey> keys;       // or
  std::optional<CameraOrbit> orbit;  // exactly one of the two
  std::optional<int> frames;         // the frame count (for a single time step)
};

// UsageError prefixed with `origin` ("scene.json: camera_path...").
CameraPath ParseCameraPath(const nlohmann::json& j, const std::string& origin);

// The camera of frame `frame` of `frames`. Key frames: cubic Hermite interpolation with
// Catmull-Rom tangents (finite differences over the key frames' frame positions) of position,
// focal point and view up, view up then made orthogonal to the view direction and unit; view
// angle and parallel scale linear; before the first (after the last) key its camera. An orbit:
// `start` turned by frame x degreesPerFrame about the axis through start's focal point (position
// and view up turned alike).
CameraSpec CameraAt(const CameraPath& path, int frame, int frames, const CameraSpec& start);

}  // namespace pbvr
