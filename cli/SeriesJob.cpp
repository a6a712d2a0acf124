#include "cli/SeriesJob.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "common/SafeOutput.h"
#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "node/mesh/TimeSeries.h"
#include "node/scene/Camera.h"
#include "pbvr/pbvr.hpp"

extern char** environ;

namespace pbvr {
namespace {

namespace fs = std::filesystem;

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

bool IsMovie(const std::string& path) { return LowerExtension(path) == ".mp4"; }

// The ffmpeg on PATH ("" when there is none).
std::string FindFfmpeg() {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  for (size_t from = 0; from <= dirs.size();) {
    const size_t to = std::min(dirs.find(':', from), dirs.size());
    const std::string candidate = (to > from ? dirs.substr(from, to - from) : ".") + "/ffmpeg";
    if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return candidate;
    from = to + 1;
  }
  return "";
}

// What the sequence renders: a step per frame and an image path per frame.
struct Plan {
  std::vector<double> times;       // of all the series' steps
  std::vector<size_t> steps;       // per frame
  std::vector<std::string> images; // per frame
  std::string movie, ffmpeg;       // an .mp4 output and the encoder
  std::string framePattern;        // the images' pattern ("" for one image)
};

std::string FramesDirOf(const std::string& movie) {
  const fs::path p = movie;
  return (p.parent_path() / (p.stem().string() + "_frames")).string();
}

Plan MakePlan(const Scene& scene, const RenderOptions& render, const SeriesOptions& series, int rank, MPI_Comm comm) {
  Plan plan;
  RunAgreed(comm, [&] {
    plan.times = TimeSteps(scene.meshPath);
    std::optional<TimeSpec> spec = scene.time;
    std::string origin = "time";
    if (!series.timeFlag.empty()) spec = ParseTimeFlag(series.timeFlag), origin = "--time";
    if (spec) {
      plan.steps = SelectSteps(*spec, plan.times, origin);
    } else {
      plan.steps = {0};
      if (plan.times.size() > 1 && rank == 0)
        std::fprintf(stderr, "warning: %s holds %zu time steps; rendering step 0 (set \"time\" or --time)\n",
                     scene.meshPath.c_str(), plan.times.size());
    }
    if (scene.cameraPath && scene.cameraPath->frames) {
      const size_t frames = size_t(*scene.cameraPath->frames);
      if (plan.steps.size() == 1) plan.steps.assign(frames, plan.steps[0]);
      else if (frames != plan.steps.size())
        throw UsageError("camera_path.frames: " + std::to_string(frames) + " frames, but time selects " +
                         std::to_string(plan.steps.size()) + " steps (one frame each; leave frames out)");
    }
    if (scene.cameraPath && !scene.cameraPath->keys.empty())
      CameraAt(*scene.cameraPath, 0, int(plan.steps.size()), CameraSpec{});  // checks the key frames' order
    const size_t n = plan.steps.size();
    if (IsMovie(render.output)) {
      plan.ffmpeg = FindFfmpeg();
      if (plan.ffmpeg.empty())
        throw UsageError("-o " + render.output + ": an .mp4 needs ffmpeg, which is not on PATH (apt-get install ffmpeg), "
                         "or write frames with -o frames/frame_%05d.png");
      if (!(series.fps > 0 && series.fps <= 1000)) throw UsageError("--fps: must lie in (0, 1000]");
      plan.movie = render.output;
      plan.framePattern = (fs::path(FramesDirOf(plan.movie)) / "frame_%05d.png").string();
    } else if (IsFilePattern(render.output)) {
      CheckFilePattern(render.output, "-o");
      if (IsFilePattern(fs::path(render.output).parent_path().string()))
        throw UsageError("-o: '" + render.output + "': the pattern must be in the file name, not a directory");
      plan.framePattern = render.output;
    } else if (n > 1) {
      throw UsageError("-o " + render.output + ": " + std::to_string(n) +
                       " frames need an image pattern (-o frames/frame_%05d.png) or a movie (-o movie.mp4)");
    }
    for (size_t f = 0; f < n; ++f)
      plan.images.push_back(plan.framePattern.empty() ? render.output : FormatFilePattern(plan.framePattern, (long long)f));
  });
  // The frames' directory is made (rank 0) once the plan holds, then every path is checked.
  RunAgreed(comm, [&] {
    if (rank != 0 || plan.framePattern.empty()) return;
    const fs::path dir = fs::path(plan.framePattern).parent_path();
    std::error_code ec;
    if (!dir.empty() && !fs::is_directory(dir)) fs::create_directories(dir, ec);
    if (ec) throw UsageError("-o: cannot make the directory " + dir.string() + ": " + ec.message());
  });
  RunAgreed(comm, [&] {
    std::set<std::string> seen;
    for (const std::string& image : plan.images) {
      if (!seen.insert(image).second) continue;
      CheckImagePath(image);
      RefuseInput(image, render.inputs, "output");
    }
    if (!plan.movie.empty()) {
      if (const std::string problem = OutputPathProblem(plan.movie); !problem.empty())
        throw UsageError("-o: " + plan.movie + ": " + problem);
      RefuseInput(plan.movie, render.inputs, "output");
    }
    if (render.timingsPath.empty()) return;
    if (const std::string problem = OutputPathProblem(render.timingsPath); !problem.empty())
      throw UsageError("--timings: " + render.timingsPath + ": " + problem);
    RefuseInput(render.timingsPath, render.inputs, "--timings");
    for (const std::string& out : {plan.images.front(), plan.images.back(), plan.movie})
      if (!out.empty() && SamePath(render.timingsPath, out))
        throw UsageError("--timings: '" + render.timingsPath + "' is the output '" + out + "'");
  });
  return plan;
}

// ffmpeg -framerate FPS -i PATTERN -frames:v N: H.264 (libx264), yuv420p, sides padded to even, into `temp`.
std::string Encode(const Plan& plan, double fps, const std::string& temp) {
  const std::string frames = std::to_string(plan.images.size());  // not older frames left in the folder
  char rate[32];
  std::snprintf(rate, sizeof rate, "%.6g", fps);
  std::vector<std::string> args = {plan.ffmpeg, "-nostdin", "-y", "-loglevel", "error", "-framerate", rate,
                                   "-i", plan.framePattern, "-frames:v", frames, "-c:v", "libx264", "-pix_fmt", "yuv420p",
                                   "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-f", "mp4", temp};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (const int err = posix_spawn(&pid, plan.ffmpeg.c_str(), nullptr, nullptr, argv.data(), environ); err != 0)
    return "cannot start " + plan.ffmpeg + ": " + std::strerror(err);
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return "waiting for ffmpeg failed";
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return "ffmpeg failed (" + std::string(WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : "killed") +
           "; its message is above)";
  return "";
}

}  // namespace

bool IsSequence(const Scene& scene, const RenderOptions& render, const SeriesOptions& series) {
  const std::string ext = LowerExtension(scene.meshPath);
  return scene.time || scene.cameraPath || !series.timeFlag.empty() || series.rangeOverTime || ext == ".pvd" ||
         IsFilePattern(scene.meshPath) || IsFilePattern(render.output) || IsMovie(render.output);
}

void WarnUnaskedSteps(const Scene& scene, MPI_Comm comm) {
  const std::string ext = LowerExtension(scene.meshPath);
  if (ext != ".e" && ext != ".exo" && ext != ".ex2") return;
  int rank;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) return;
  size_t steps = 1;
  try {
    steps = TimeSteps(scene.meshPath).size();
  } catch (const std::exception&) {  // the read reports it
  }
  if (steps > 1)
    std::fprintf(stderr, "warning: %s holds %zu time steps; rendering step 0 (set \"time\" or --time)\n",
                 scene.meshPath.c_str(), steps);
}

void RunSeries(const Scene& scene, const RenderOptions& render, const SeriesOptions& series, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  const Plan plan = MakePlan(scene, render, series, rank, comm);
  const size_t n = plan.steps.size();
  RendererOptions ro;
  ro.compositor = render.compositor;
  ro.progress = render.progress;
  FrameSettings base = scene;
  base.firstPass = render.firstPass;
  if (!render.timingsPath.empty()) base.render.predictParticles = true;  // the timings name the predicted particles
  ro.firstFrame = base;
  Renderer renderer(comm, ro);
  nlohmann::json records = nlohmann::json::array();

  // --range-over-time: every selected step's field range first (the transfer function's range).
  if (series.rangeOverTime && base.transferFunction.range) {
    if (rank == 0) std::fprintf(stderr, "warning: --range-over-time: transfer_function.range is fixed; ignored\n");
  } else if (series.rangeOverTime) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    const std::set<size_t> unique(plan.steps.begin(), plan.steps.end());
    for (size_t step : unique) {
      const StepRead read = renderer.ReadTimeStep(scene.meshPath, step, scene.field, base);
      const MeshSummary m = renderer.Mesh();
      lo = std::min(lo, m.fieldRange[0]);
      hi = std::max(hi, m.fieldRange[1]);
      records.push_back({{"range_pass_step", step}, {"read_seconds", read.seconds}, {"field_only", read.fieldOnly},
                         {"field_range", {m.fieldRange[0], m.fieldRange[1]}}});
    }
    if (lo < hi) base.transferFunction.range = std::array<double, 2>{lo, hi};
    if (rank == 0) std::fprintf(stderr, "pbvr: field range over %zu steps: [%g, %g]\n", unique.size(), lo, hi);
  }

  std::optional<CameraSpec> start = scene.camera;
  std::optional<size_t> current;
  double total = 0;
  for (size_t f = 0; f < n; ++f) {
    const size_t step = plan.steps[f];
    if (render.progress && rank == 0)
      std::fprintf(stderr, "pbvr: frame %zu/%zu: step %zu (time %g)\n", f + 1, n, step, plan.times[step]);
    const double t0 = Now();
    StepRead read;
    bool didRead = false;
    if (!current || *current != step) {
      read = renderer.ReadTimeStep(scene.meshPath, step, scene.field, base);
      current = step;
      didRead = true;
    }
    FrameSettings frame = base;
    if (scene.cameraPath) {
      if (!start) start = FitCamera(renderer.Mesh().bounds);
      frame.camera = CameraAt(*scene.cameraPath, int(f), int(n), *start);
    }
    const Frame image = renderer.Render(frame);
    nlohmann::json t = WriteFrame(image, plan.images[f], comm);
    double seconds = Now() - t0;
    MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, comm);
    total += seconds;
    t["frame"] = f;
    t["step"] = step;
    t["time"] = plan.times[step];
    t["output"] = plan.images[f];
    t["read_seconds"] = didRead ? read.seconds : 0.0;
    t["field_only"] = didRead && read.fieldOnly;
    t["frame_seconds"] = seconds;  // the read (if any), the frame and its write, on the slowest rank
    t["compositor"] = render.compositor;
    if (rank == 0)
      std::fprintf(stderr, "pbvr: %s: step %zu (time %g), %d passes, read %.3f s%s, frame %.3f s\n",
                   plan.images[f].c_str(), step, plan.times[step], image.timings.passes, didRead ? read.seconds : 0.0,
                   didRead ? (read.fieldOnly ? " (field only)" : " (mesh)") : " (none)", seconds);
    records.push_back(std::move(t));
  }
  if (!plan.movie.empty()) {
    RunAgreed(comm, [&] {
      if (rank != 0) return;
      const std::string why = WriteReplacing(plan.movie, [&](const std::string& temp) { return Encode(plan, series.fps, temp); });
      if (!why.empty()) throw UsageError("-o " + plan.movie + ": " + why);
      std::fprintf(stderr, "pbvr: %s: %zu frames at %g fps (frames in %s)\n", plan.movie.c_str(), n, series.fps,
                   FramesDirOf(plan.movie).c_str());
    });
  }
  if (rank == 0 && n > 1) std::fprintf(stderr, "pbvr: %zu frames in %.3f s\n", n, total);
  RunAgreed(comm, [&] {
    if (rank != 0 || render.timingsPath.empty()) return;
    if (const std::string why = WriteTextReplacing(render.timingsPath, records.dump(2) + "\n"); !why.empty())
      throw UsageError("--timings: " + render.timingsPath + ": cannot write: " + why);
  });
}

}  // namespace pbvr
