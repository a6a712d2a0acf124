// The scene file (docs/scene.md): mesh, field, image, camera, transfer function, render settings.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "node/MeshReader.h"
#include "node/TransferFunction.h"

namespace pbvr {

struct CameraSpec {
  std::array<double, 3> position{0, 0, 1}, focalPoint{0, 0, 0}, viewUp{0, 1, 0};
  double viewAngle = 30.0;          // vertical field of view, degrees
  bool parallel = false;
  std::optional<double> parallelScale;  // half image height in world units
};

constexpr int kMaxSubdivide = 5;  // = PBVR_MAX_SUBDIVIDE (node/kernels/TetraRefinement.h)

enum class CountMode { kPoisson = 0, kRounding = 1 };
enum class PassSampling { kIndependent = 0, kStratified = 1 };

struct RenderSpec {
  int passes = 100;
  uint32_t seed = 1;
  CountMode count = CountMode::kPoisson;
  PassSampling passSampling = PassSampling::kStratified;  // how counts and positions vary across passes
  bool hardCore = false;        // eq. 7 density clamp
  double batchMemoryMB = 0;     // z-buffers of one batch of passes; 0: BatchMemoryMB()'s default
  double targetError = 0;       // > 0: stop once the estimated eq. 17 error is below it (passes = max)
  int subpixelLevel = 1;        // Algorithm 1: l x l sub-pixel z-buffers per pixel, averaged
  int subdivide = 0;            // each tet split into 8^subdivide children while streaming (Table 3)
  // The default grows with the frame: 1/8 of all passes' z-buffers (`allPassesMB`), at least 128 MB
  // (the paper's 49 passes at 512^2 in one visit of each cell: the first batch's memory is filled
  // during the mesh read), at most 256 (8 visits of each cell, until many passes reach the cap:
  // fresh pages cost more than the visits saved). With subdivision every batch re-derives all
  // children, so fewer and bigger batches win: 256.
  double BatchMemoryMB(double allPassesMB) const {
    if (batchMemoryMB > 0) return batchMemoryMB;
    if (subdivide > 0) return 256;
    return std::clamp(allPassesMB / 8, 128.0, 256.0);
  }
};

struct Scene {
  std::string meshPath;   // resolved against the scene file's directory
  std::string sceneDir;
  FieldRequest field;
  int width = 512, height = 512;
  std::array<double, 3> background{0, 0, 0};
  std::optional<CameraSpec> camera;  // absent: fit to the mesh bounds
  TransferFunctionSpec transferFunction;
  RenderSpec render;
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

}  // namespace pbvr
