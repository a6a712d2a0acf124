// What a frame is rendered with: the scene file's "image", "camera", "transfer_function" and
// "render" keys as plain structs (docs/scene.md says what each key means), and which field of a
// mesh to render. A scene file is one way to fill them (pbvr::ParseFrameSettings); code may fill
// them directly.
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pbvr {

// Which scalar to render: a named array and a component ("" for a 1-component array, "magnitude",
// or a decimal index "0", "1", ...).
// The colour may come from a second array (colorName, with colorComponent as `component`); the
// opacity, hence the particle density, stays a function of `name` alone. colorName "": the colour
// follows `name` too.
struct FieldRequest {
  FieldRequest(std::string name_ = {}, std::string component_ = {})
      : name(std::move(name_)), component(std::move(component_)) {}
  std::string name;
  std::string component;
  std::string colorName;
  std::string colorComponent;
  // NaN values are kept (the transfer function's "nan" is not "error"), not an input-data error.
  bool nanAllowed = false;
};

struct CameraSpec {
  std::array<double, 3> position{0, 0, 1}, focalPoint{0, 0, 0}, viewUp{0, 1, 0};
  double viewAngle = 30.0;              // vertical field of view, degrees
  bool parallel = false;
  std::optional<double> parallelScale;  // half image height in world units
};

enum class OpacitySemantics { kOpacity, kAttenuation };
// What a NaN field value does: an input-data error, nothing (the cells it touches emit no
// particles), or (colour field) the colour NanColor.
enum class NanMode { kError, kTransparent, kColor };

struct TransferFunctionSpec {
  std::vector<double> rgbPoints;               // x r g b ...
  std::vector<double> points;                  // x alpha midpoint sharpness ...
  std::optional<std::array<double, 2>> range;  // maps the control points' x span onto [lo, hi]
  double unitDistance = 1.0;                   // d, world units
  OpacitySemantics semantics = OpacitySemantics::kOpacity;
  std::string colorSpace = "RGB";              // RGB, Lab, Diverging, HSV (non-RGB resampled)
  // The colour map's own range when the colour comes from a colour field (FieldRequest::colorName):
  // absent, the colour field's range. Without a colour field it is unused (`range` maps both).
  std::optional<std::array<double, 2>> colorRange;
  std::array<double, 3> nanColor{1, 1, 0};     // ParaView's NanColor (its default: yellow)
  NanMode nan = NanMode::kError;
};

constexpr int kMaxSubdivide = 5;  // = PBVR_MAX_SUBDIVIDE (node/device/kernels/TetraRefinement.h)

enum class CountMode { kPoisson = 0, kRounding = 1 };
enum class PassSampling { kIndependent = 0, kStratified = 1 };
// Where a pixel's opacity comes from: the passes' coverage (each pass an unbiased image, averaged),
// or the pixel's optical depth, ray-integrated once per view, the passes then giving only the colour
// of the covered pixels (node/opacity/ProjectedOpacity.h). kAuto: kRays where the frame allows it
// (Poisson counts, no hard core, sub-pixel level 1), else kPasses.
enum class Opacity { kPasses = 0, kRays = 1, kAuto = 2 };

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
  double workBudget = 0;        // most predicted candidates per frame, all ranks; 0: the default (WorkBudget.h)
  int convergedTiles = 0;       // > 0 with targetError: square tiles of this many (fine) pixels a side
                                // stop taking passes once their own estimate is below the target
  bool predictParticles = false;  // each new view's plan also predicts the particles (timings' predicted_particles)
  Opacity opacity = Opacity::kAuto;  // kRays: Poisson counts, no hard core, sub-pixel level 1
  int opacityRays = 1;               // kRays: opacityRays^2 rays per pixel
  // Whether the frame's opacity is ray-integrated (kRays, or kAuto where the frame allows it).
  bool RaysOpacity() const {
    return opacity == Opacity::kRays ||
           (opacity == Opacity::kAuto && count == CountMode::kPoisson && !hardCore && subpixelLevel == 1);
  }
  // The default grows with the frame: 1/8 of all passes' z-buffers (`allPassesMB`), at least 128 MB
  // (the paper's 49 passes at 512^2 in one visit of each cell), at most 256. With subdivision every
  // batch re-derives all children, so fewer and bigger batches win: 256. Where a cell visit yields
  // few particles (`visitBound`: many more cells than pixels) the visits are the work: a frame whose
  // passes' z-buffers fit `visitBoundMB` (the kernel filters 4 blocks of 64 passes in one visit)
  // takes them in one batch. (Frames of several such batches composited slowly: docs/performance.md.)
  double BatchMemoryMB(double allPassesMB, bool visitBound = false, double visitBoundMB = 0) const {
    if (batchMemoryMB > 0) return batchMemoryMB;
    if (subdivide > 0) return 256;
    if (visitBound && allPassesMB <= visitBoundMB) return std::max(allPassesMB, 128.0);
    return std::clamp(allPassesMB / 8, 128.0, 256.0);
  }
};

// One frame: image size and background, camera (absent: fitted to the mesh bounds, looking down
// -z), transfer function and render settings, and the index of its first pass (pass p is keyed by
// (seed, p), so frames over disjoint pass ranges are independent and can be averaged).
struct FrameSettings {
  int width = 512, height = 512;
  std::array<double, 3> background{0, 0, 0};
  std::optional<CameraSpec> camera;
  TransferFunctionSpec transferFunction;
  RenderSpec render;
  uint32_t firstPass = 0;
};

// Parses a JSON object with the scene file's "image", "camera", "transfer_function" and "render"
// keys (docs/scene.md; other keys are errors). `baseDir` resolves a relative transfer-function
// preset path. Throws UsageError naming the key at fault.
FrameSettings ParseFrameSettings(const std::string& json, const std::string& baseDir = ".");

}  // namespace pbvr
