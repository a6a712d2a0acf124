// pbvr: command line, MPI launch and error-to-exit-code mapping.
#include <malloc.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <regex>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "mpi/CollectiveErrors.h"
#include "cli/RaycastJob.h"
#include "cli/RenderJob.h"
#include "cli/HttpServe.h"
#include "cli/SeriesJob.h"
#include "cli/ServeJob.h"
#include "common/SafeOutput.h"
#include "compositor/ImageWriter.h"
#include "compositor/ImageCompare.h"
#include "node/device/ClDevice.h"
#include "node/scene/DemoScene.h"
#include "pbvr/Error.hpp"
#include "node/mesh/MeshReader.h"
#include "node/mesh/Partitioner.h"
#include "node/scene/Scene.h"

namespace {

using namespace pbvr;

std::string OneLine(std::string s) {
  auto nl = s.find('\n');
  if (nl != std::string::npos) s = s.substr(0, nl);
  return s;
}

struct RenderArgs {
  std::string scene, output, timings, size, passSampling, opacity;
  int64_t passes = 0, seed = 0, subpixelLevel = 0, firstPass = 0;
  double targetError = 0, workBudget = 0;
  bool progress = false;
  std::string compositor = "reduce-scatter";
  // The flags that override scene keys; only those given (count() > 0) apply.
  SeriesOptions series;  // --time, --fps, --range-over-time (render only)
  CLI::Option *passesFlag = nullptr, *seedFlag = nullptr, *subpixelFlag = nullptr, *targetErrorFlag = nullptr,
              *sizeFlag = nullptr, *passSamplingFlag = nullptr, *opacityFlag = nullptr, *workBudgetFlag = nullptr;
};

bool Given(const CLI::Option* flag) { return flag && flag->count() > 0; }

// An integer as the scene file would hold it (non-negative ones unsigned).
nlohmann::json JsonInt(int64_t v) { return v >= 0 ? nlohmann::json(uint64_t(v)) : nlohmann::json(v); }

// The scene keys the flags override, each checked by the scene file's own rules and caps
// (node/scene/Scene.h), with the flag named in the message.
void ApplyOverrides(const RenderArgs& a, FrameSettings& s) {
  const auto override = [&](const CLI::Option* flag, const char* section, const char* key, const nlohmann::json& v) {
    if (!Given(flag)) return;
    nlohmann::json keys;
    keys[section][key] = v;
    OverrideSceneKeys(s, keys, flag->get_name());
  };
  override(a.passesFlag, "render", "passes", JsonInt(a.passes));
  override(a.seedFlag, "render", "seed", JsonInt(a.seed));
  override(a.passSamplingFlag, "render", "pass_sampling", a.passSampling);
  override(a.opacityFlag, "render", "opacity", a.opacity);
  override(a.subpixelFlag, "render", "subpixel_level", JsonInt(a.subpixelLevel));
  override(a.targetErrorFlag, "render", "target_error", a.targetError);
  override(a.workBudgetFlag, "render", "work_budget", a.workBudget);
  if (Given(a.sizeFlag)) {
    std::smatch m;
    if (!std::regex_match(a.size, m, std::regex(R"((\d+)x(\d+))")))
      throw UsageError("--size: expected WxH, e.g. 512x512 (got '" + a.size + "')");
    if (m[1].length() > 12 || m[2].length() > 12)
      throw UsageError("--size: width and height must be at most " + std::to_string(kMaxCount) + " (got '" + a.size + "')");
    nlohmann::json keys;
    keys["image"]["width"] = JsonInt(std::stoll(m[1]));
    keys["image"]["height"] = JsonInt(std::stoll(m[2]));
    OverrideSceneKeys(s, keys, "--size");
  }
}

RenderOptions Options(const RenderArgs& a, const std::string& defaultOutput) {
  RenderOptions o;
  o.output = a.output.empty() ? defaultOutput : a.output;
  o.timingsPath = a.timings;
  o.firstPass = uint32_t(a.firstPass);
  o.progress = a.progress || isatty(STDERR_FILENO);
  o.compositor = a.compositor;
  return o;
}

void AddRenderFlags(CLI::App* cmd, RenderArgs& a, bool withScene) {
  if (withScene) cmd->add_option("scene", a.scene, "scene JSON file (docs/scene.md)")->required();
  cmd->add_option("-o,--output", a.output, "output image: .png (8-bit), .exr (float RGBA), .tif (16-bit)");
  // The scene keys' flags are checked as the scene file's keys are (ApplyOverrides).
  a.passesFlag = cmd->add_option("--passes", a.passes, "number of passes, in [1, 2^20] (overrides render.passes)");
  a.subpixelFlag = cmd->add_option("--subpixel-level", a.subpixelLevel,
                                   "Algorithm 1: l x l sub-pixels per pixel, in [1, 16] (default 1)");
  a.targetErrorFlag = cmd->add_option("--target-error", a.targetError,
                  "add passes until the estimated eq. 17 error (0-255) is below this; --passes is then the cap");
  a.seedFlag = cmd->add_option("--seed", a.seed, "random seed, unsigned 32-bit (overrides render.seed)");
  a.sizeFlag = cmd->add_option("--size", a.size, "image size WxH, each in [1, 2^20], W x H <= 2^28 (overrides image.width/height)");
  cmd->add_option("--timings", a.timings, "write per-stage timings as JSON to this file");
  cmd->add_option("--first-pass", a.firstPass, "index of the first pass (split a render across jobs)")
      ->check(CLI::Range(int64_t(0), int64_t(0x7FFFFFFF)));
  cmd->add_flag("--progress", a.progress, "print passes done/total on stderr");
  cmd->add_option("--compositor", a.compositor, "min-z compositing: reduce-scatter (default) or reduce")
      ->check(CLI::IsMember({"reduce-scatter", "reduce"}));
  a.passSamplingFlag = cmd->add_option("--pass-sampling", a.passSampling,
                                       "stratified (default) or independent (overrides render.pass_sampling)");
  a.opacityFlag = cmd->add_option("--opacity", a.opacity,
                                  "auto (default: rays where the frame allows it), passes or rays: each pixel's opacity ray-integrated (overrides render.opacity)");
  a.workBudgetFlag = cmd->add_option("--work-budget", a.workBudget,
                                     "most predicted particle candidates per frame (overrides render.work_budget)");
}

bool HasSubcommand(CLI::App& app, const std::string& name) {
  try {
    return app.get_subcommand(name) != nullptr;
  } catch (const CLI::OptionNotFound&) {
    return false;
  }
}

int Run(int argc, char** argv) {
  CLI::App app{"pbvr: sort-free particle-based volume rendering of unstructured meshes"};
  app.require_subcommand(1);
  RenderArgs render, demo;
  std::string infoMesh;
  auto* renderCmd = app.add_subcommand("render", "render a scene file");
  AddRenderFlags(renderCmd, render, true);
  renderCmd->add_option("--time", render.series.timeFlag,
                        "time steps: index, time value, all, I:J[:K] or JSON (overrides the scene's \"time\")");
  renderCmd->add_option("--fps", render.series.fps, "frames per second of an .mp4 output (default 24)");
  renderCmd->add_flag("--range-over-time", render.series.rangeOverTime,
                      "read every step's field range first: the transfer function's range over the whole series");
  std::string serveScene, serveCompositor = "reduce-scatter";
  auto* serveCmd = app.add_subcommand("serve", "render many frames of one scene: a JSON request per line on stdin");
  serveCmd->add_option("scene", serveScene, "scene JSON file (docs/scene.md)")->required();
  serveCmd->add_option("--compositor", serveCompositor, "min-z compositing: reduce-scatter (default) or reduce")
      ->check(CLI::IsMember({"reduce-scatter", "reduce"}));
  HttpOptions serveHttp;
  serveCmd->add_option("--http", serveHttp.listen, "serve over HTTP on [ADDR:]PORT (docs/service.md; ADDR default 127.0.0.1)");
  serveCmd->add_option("--token", serveHttp.tokenFile, "file holding the bearer token (required off loopback)");
  serveCmd->add_option("--queue", serveHttp.queueCapacity, "requests waiting at most, beyond them 503 (default 16)")
      ->check(CLI::Range(1, 1024));
  auto* infoCmd = app.add_subcommand("info", "describe a mesh file: cells, points, arrays, bounds");
  infoCmd->add_option("mesh", infoMesh, "mesh file")->required();
  auto* demoCmd = app.add_subcommand("demo", "render the built-in procedural demo");
  AddRenderFlags(demoCmd, demo, false);
  std::string rcScene, rcOut;
  int rcRays = 1, rcThreads = 0;
  auto* raycastCmd = app.add_subcommand("raycast", "reference image by exact CPU ray casting of the same model");
  raycastCmd->add_option("scene", rcScene, "scene JSON file")->required();
  raycastCmd->add_option("-o,--output", rcOut, "output image (.exr recommended)");
  raycastCmd->add_option("--rays-per-pixel", rcRays, "N: N x N stratified rays per pixel (box filter)")
      ->check(CLI::Range(1, 16));
  raycastCmd->add_option("--threads", rcThreads, "threads (default 0: all cores)")->check(CLI::Range(0, 1 << 16));
  RenderArgs rcArgs;
  rcArgs.sizeFlag = raycastCmd->add_option("--size", rcArgs.size, "image size WxH (overrides image.width/height)");
  std::string partIn, partOut;
  int partPieces = 0;
  std::vector<std::string> partArrays;
  auto* partitionCmd = app.add_subcommand("partition", "split a mesh into spatially coherent .pvtu pieces");
  partitionCmd->add_option("mesh", partIn, "input mesh")->required();
  partitionCmd->add_option("--pieces", partPieces, "number of pieces")->required()->check(CLI::Range(1, 1 << 20));
  partitionCmd->add_option("-o,--output", partOut, "output .pvtu")->required();
  partitionCmd->add_option("--arrays", partArrays, "point/cell arrays to keep (default: all)")->delimiter(',');
  std::string cmpA, cmpB, cmpDiff;
  double cmpScale = 10.0;
  auto* compareCmd = app.add_subcommand("compare", "image error of eq. 17 (0-255 scale), PSNR, max error");
  compareCmd->add_option("a", cmpA, "image A")->required();
  compareCmd->add_option("b", cmpB, "image B")->required();
  compareCmd->add_option("--diff", cmpDiff, "write |A-B| x scale to this image");
  compareCmd->add_option("--diff-scale", cmpScale, "scale of the difference image (default 10)");
  std::string parseError;
  if (argc > 1 && argv[1][0] != '-' && !HasSubcommand(app, argv[1]))
    parseError = std::string("unknown subcommand '") + argv[1] + "' (see pbvr --help)";
  else try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    parseError = OneLine(e.what()) + " (see pbvr --help)";
  }
  RunAgreed(MPI_COMM_WORLD, [&] { if (!parseError.empty()) throw UsageError(parseError); });
  if (infoCmd->parsed()) {
    std::string text;
    RunAgreed(MPI_COMM_WORLD, [&] { text = DescribeMesh(infoMesh); });
    int rank;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) std::cout << text;
    return kExitOk;
  }
  if (raycastCmd->parsed()) {
    Scene s;
    RunAgreed(MPI_COMM_WORLD, [&] {
      s = LoadScene(rcScene);
      ApplyOverrides(rcArgs, s);
      int rank;
      MPI_Comm_rank(MPI_COMM_WORLD, &rank);
      const std::string out = rcOut.empty() ? std::filesystem::path(rcScene).stem().string() + "_ref.exr" : rcOut;
      CheckImagePath(out);
      RefuseInput(out, SceneInputFiles(s, rcScene), "output");
      if (rank == 0) RunRaycast(s, out, rcRays, rcThreads);
    });
    return kExitOk;
  }
  if (partitionCmd->parsed()) {
    RunAgreed(MPI_COMM_WORLD, [&] {
      int rank;
      MPI_Comm_rank(MPI_COMM_WORLD, &rank);
      if (rank == 0) PartitionMesh(partIn, partPieces, partOut, partArrays);
    });
    return kExitOk;
  }
  if (compareCmd->parsed()) {
    ImageError e;
    RunAgreed(MPI_COMM_WORLD, [&] {
      if (!std::isfinite(cmpScale) || cmpScale <= 0) {
        char got[32];
        std::snprintf(got, sizeof got, "%g", cmpScale);
        throw UsageError(std::string("--diff-scale: must be a finite number > 0 (got ") + got + ")");
      }
      if (!cmpDiff.empty()) {
        if (const std::string problem = OutputPathProblem(cmpDiff); !problem.empty())
          throw UsageError("--diff: " + cmpDiff + ": " + problem);
        RefuseInput(cmpDiff, {cmpA, cmpB}, "--diff");
      }
      e = CompareImages(cmpA, cmpB, cmpDiff, cmpScale);
    });
    int rank;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) std::printf("E %.6f PSNR %.3f max %.3f pixels %ld\n", e.e17, e.psnr, e.maxError, e.pixels);
    return kExitOk;
  }
  if (serveCmd->parsed()) {
    RenderOptions o;
    o.compositor = serveCompositor;
    if (!serveHttp.listen.empty()) RunHttpServe(serveScene, o, serveHttp, MPI_COMM_WORLD);
    else RunServe(serveScene, o, std::cin, MPI_COMM_WORLD);
    return kExitOk;
  }
  if (demoCmd->parsed()) {
    Scene s = MakeDemoScene();
    RunAgreed(MPI_COMM_WORLD, [&] { ApplyOverrides(demo, s); });
    RunDemo(s, Options(demo, "demo.png"), MPI_COMM_WORLD);
    return kExitOk;
  }
  Scene s;
  RenderOptions options = Options(render, std::filesystem::path(render.scene).stem().string() + ".png");
  RunAgreed(MPI_COMM_WORLD, [&] {
    s = LoadScene(render.scene);
    ApplyOverrides(render, s);
    options.inputs = SceneInputFiles(s, render.scene);
  });
  if (IsSequence(s, options, render.series)) {
    RunSeries(s, options, render.series, MPI_COMM_WORLD);
    return kExitOk;
  }
  WarnUnaskedSteps(s, MPI_COMM_WORLD);
  RunRender(s, options, MPI_COMM_WORLD);
  return kExitOk;
}

// `agreed`: every rank has the error (rank 0 prints it); otherwise only this rank does, and it
// aborts the others.
int Fail(int code, const std::string& what, bool agreed) {
  int size = 1, rank = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (!agreed || rank == 0) {
    std::fprintf(stderr, "pbvr: error: %s\n", OneLine(what).c_str());
    std::fflush(stderr);
  }
  if (!agreed && size > 1) MPI_Abort(MPI_COMM_WORLD, code);
  MPI_Finalize();
  return code;
}

// PoCL's worker threads per rank default to cores / ranks on this node (an explicit
// POCL_MAX_PTHREAD_COUNT wins). Must run before the first OpenCL call.
void DefaultPoclThreads() {
  if (std::getenv("POCL_MAX_PTHREAD_COUNT")) return;
  MPI_Comm node;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int local = 1;
  MPI_Comm_size(node, &local);
  MPI_Comm_free(&node);
  const long cores = sysconf(_SC_NPROCESSORS_ONLN);
  setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(std::max(1L, cores / std::max(1, local))).c_str(), 0);
}

}  // namespace

// Freed memory stays in the process for the next allocations: first touch of fresh pages is slow
// in a VM (docs/performance.md), often more than the frame's own work on them, and a
// frame's buffers can reuse what the mesh read freed. Allocations up to 32 MB come from the heap
// (glibc's maximum for M_MMAP_THRESHOLD), and the heap is not trimmed; z-buffers and compositing
// buffers are mapped apart (HugePageBuffer). Peak memory is unchanged.
void KeepFreedMemory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
}

// The subcommands that render load the OpenCL runtime before MPI_Init, while the process has one
// thread (the libraries' constructors read the environment, which MPI_Init writes). The device
// start that overlaps the mesh read is then shorter, and the frame seldom waits for it.
void LoadOpenClRuntimeFor(int argc, char** argv) {
  if (argc < 2) return;
  const std::string command = argv[1];
  if (command == "render" || command == "demo" || command == "serve") LoadOpenClRuntime();
}

// Started without mpirun, Open MPI's singleton forks and waits for an `orted` daemon (which loads
// hwloc's OpenCL plugin, hence PoCL and LLVM) that pbvr never uses (it spawns no processes): the
// isolated singleton starts without it. Under mpirun the setting is not read; a caller's value wins.
void SingletonWithoutDaemon() { setenv("OMPI_MCA_ess_singleton_isolated", "1", 0); }

int main(int argc, char** argv) {
  KeepFreedMemory();
  LoadOpenClRuntimeFor(argc, argv);
  SingletonWithoutDaemon();
  MPI_Init(&argc, &argv);
  DefaultPoclThreads();
  int code;
  try {
    code = Run(argc, argv);
  } catch (const Error& e) {
    const int c = ExitCodeOf(e);
    const bool internal = c == kExitInternal && !e.EveryRank() && !dynamic_cast<const InternalError*>(&e);
    return Fail(c, (internal ? "internal: " : "") + std::string(e.what()), e.EveryRank());
  } catch (const std::exception& e) {
    const int c = ExitCodeOf(e);
    return Fail(c, (c == kExitInternal ? "internal: " : "") + std::string(e.what()), false);
  }
  MPI_Finalize();
  return code;
}
