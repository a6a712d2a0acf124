// End-to-end harness: writes scene JSON, runs the pbvr binary, reads its images, and computes the
// analytic emission-absorption expectation and mean / standard-error statistics the render tests use.
// The expectation here is an independent oracle: it does not use any renderer code.
#pragma once
#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbvr::test {

using Vec3 = std::array<double, 3>;
using Rgba = std::array<double, 4>;  // RGB + alpha (coverage probability 1 - T)

// ---------------------------------------------------------------------------------------------
// Running the binary
struct RunResult {
  int exitCode = -1;       // exit status; 128+signal when killed; -1 when it could not start
  std::string out, err;    // captured stdout / stderr
  std::string command;     // the command line, for messages
};

// Runs PBVR_BINARY with `args` (no shell), extra environment `env` (NAME, VALUE), in `cwd` (empty:
// the current directory), standard input from `stdinPath`. Kills the child after `timeoutS` seconds
// (exit code 124 then).
RunResult RunPbvr(const std::vector<std::string>& args,
                  const std::vector<std::pair<std::string, std::string>>& env = {},
                  const std::string& cwd = "", int timeoutS = 240, const std::string& stdinPath = "/dev/null");

// `s` in single quotes for a POSIX shell.
std::string Quote(const std::string& s);

// Runs `mpiexec -n ranks binary args...` under `timeout` (one PoCL thread per rank, --bind-to none,
// oversubscribed), capturing stdout/stderr in files under `dir`, standard input from `stdinPath`;
// `extraEnv`: more NAME=VALUE words.
RunResult RunMpiBinary(const std::string& binary, const std::string& dir, int ranks, const std::vector<std::string>& args,
                       const std::string& stdinPath = "/dev/null", const std::string& extraEnv = "", int timeoutS = 120);

// True when `err` is exactly one non-empty line (an optional trailing newline allowed).
bool IsOneLine(const std::string& err);

// GoogleTest expectations of an error: exit code `code`, exactly one line on stderr, mentioning
// each of `mention`.
void ExpectError(const RunResult& r, int code, const std::vector<std::string>& mention);

// Writes `scene` (pretty) to `path`.
void WriteJson(const nlohmann::json& scene, const std::string& path);
void WriteText(const std::string& path, const std::string& text);
std::string ReadBytes(const std::string& path);
bool FileExists(const std::string& path);

// Writes dir/scene.json and runs `pbvr render dir/scene.json -o dir/<out> <extra...>`.
RunResult RenderScene(const std::string& dir, const nlohmann::json& scene, const std::string& out,
                      const std::vector<std::string>& extra = {},
                      const std::vector<std::pair<std::string, std::string>>& env = {});

// ---------------------------------------------------------------------------------------------
// Images
struct Image {
  int width = 0, height = 0, channels = 0;
  std::string format;        // OIIO TypeDesc name of the file's pixel type ("float", "uint8", ...)
  std::vector<double> px;    // row-major, row 0 = first row in the file (= top), channels interleaved
  double At(int x, int y, int c) const { return px[(static_cast<size_t>(y) * width + x) * channels + c]; }
};

// Reads any image OIIO reads. native=false: values as float (uint formats normalised to [0,1]);
// native=true: integer code values for uint formats (0..255, 0..65535). Throws std::runtime_error.
Image ReadImage(const std::string& path, bool native = false);

// ---------------------------------------------------------------------------------------------
// Scene model (the test's own reading of the contract)
struct CameraModel {
  Vec3 position{0, 0, 10}, focalPoint{0, 0, 0}, viewUp{0, 1, 0};
  double viewAngle = 30;          // vertical field of view, degrees
  bool parallel = false;
  double parallelScale = 1.0;     // half the image height in world units
  nlohmann::json ToJson() const;
};

struct Ray {
  Vec3 origin, dir;  // dir normalised; t = world distance
};

// The ray through the centre of pixel (i, j) (j = 0 top row) of a W x H image.
// The suites' standard small scene: `mesh` with field "f", a W x H image on a fixed background, a
// blue-white-red colour map with moderate opacity (range from the data), 4 passes, seed 42.
nlohmann::json StandardScene(const std::string& mesh, int width, int height, const CameraModel& cam);

Ray PixelRay(const CameraModel& cam, int W, int H, double i, double j);

// Ray / axis-aligned box intersection: [t0, t1] with t0 >= 0; false when the ray misses.
bool IntersectBox(const Ray& ray, const Vec3& lo, const Vec3& hi, double& t0, double& t1);

// Transfer function as the contract defines it: colour and opacity piecewise linear in the control
// points' x, the x span mapped linearly onto [lo, hi]; alpha = opacity over unit distance d.
struct TfModel {
  std::vector<double> rgbPoints;   // x r g b ...
  std::vector<double> points;      // x alpha 0.5 0.0 ...
  std::array<double, 2> range{0, 1};
  bool writeRange = true;          // false: leave "range" out of the JSON (renderer uses field range)
  double unitDistance = 1.0;
  bool attenuation = false;        // opacity_semantics "attenuation": tau = alpha / d

  double Alpha(double s) const;
  double Tau(double s) const;
  std::array<double, 3> Colour(double s) const;
  nlohmann::json ToJson() const;

  // Constant colour c and opacity alpha everywhere.
  static TfModel Constant(std::array<double, 3> c, double alpha, double d, std::array<double, 2> range);
};

// `mesh` with field "f" seen by `cam` on a width x height image over `background`, with `tf`.
// Its opacity is the passes' coverage (render.opacity "passes"): the suites built on it hold the
// PBVR estimator itself, pass by pass, to closed forms; opacity from rays (the default "auto"
// where it can) has its own (test_projected_opacity.cpp), which sets it.
nlohmann::json FieldScene(const std::string& mesh, int width, int height, const std::array<double, 3>& background,
                          const CameraModel& cam, const TfModel& tf, int passes, int seed);

// Expected pixel value along `ray` through the volume occupying [t0, t1] (field(x) inside):
// RGB = integral c tau exp(-int tau) dt + bg * T, A = 1 - T, integrated with `steps` midpoint
// steps (exact per step for piecewise constant tau). tauFn overrides the model's tau (for
// computing what a wrong model would give).
Rgba ExpectedPixel(const Ray& ray, double t0, double t1, const std::function<double(const Vec3&)>& field,
                   const TfModel& tf, const std::array<double, 3>& bg, int steps,
                   const std::function<double(double)>& tauFn = {});

// Homogeneous medium: T = exp(-tau L), RGB = c (1 - T) + bg T, A = 1 - T.
Rgba HomogeneousPixel(double tau, double length, const std::array<double, 3>& c,
                      const std::array<double, 3>& bg);

// Pixels (as y*W+x) whose ray, and the rays of all pixel centres within `margin` pixels, hit the
// box [lo, hi]: interior pixels, away from the silhouette.
std::vector<int> InteriorPixels(const CameraModel& cam, int W, int H, const Vec3& lo, const Vec3& hi,
                                int margin);

// ---------------------------------------------------------------------------------------------
// Statistics
struct MeanSe {
  double mean = 0, sd = 0, se = 0;
  size_t n = 0;
};
MeanSe Summarize(const std::vector<double>& v);

// Residual statistics over `pixels` of channel c: values img(p, c) - expected[p][c].
MeanSe ResidualStats(const Image& img, const std::vector<Rgba>& expected, const std::vector<int>& pixels,
                     int c);

// Statistics of img(p, c) over `pixels`.
MeanSe ValueStats(const Image& img, const std::vector<int>& pixels, int c);

std::string Describe(const MeanSe& s);

// Path of a test data file in PBVR_SHARED_DIR/data (may not exist).
std::string SharedDataPath(const std::string& rel);

}  // namespace pbvr::test
