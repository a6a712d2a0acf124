#include "cli/RenderJob.h"

#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

#include "common/SafeOutput.h"
#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "mpi/StageStats.h"
#include "node/scene/DemoScene.h"

namespace pbvr {
namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double StageSeconds(const FrameTimings& t, const std::string& name) {
  for (const auto& [stage, sec] : t.stages)
    if (stage == name) return sec;
  return 0;
}

// Rank 0's one-line summary of a frame on stderr.
void PrintSummary(const Scene& scene, const RenderOptions& opt, const Frame& f, const nlohmann::json& t) {
  const double gp = t["stages_seconds"]["generate+project"]["max"].get<double>();
  const uint64_t particles = t["particles"];
  std::fprintf(stderr, "pbvr: %s %dx%d, %d passes, %llu cells (%llu culled by transfer function, %llu outside view), "
               "%llu particles, generate+project %.3f s (%.1f M particles/s)\n",
               opt.output.c_str(), scene.width, scene.height, f.timings.passes,
               (unsigned long long)t["cells"].get<uint64_t>(),
               (unsigned long long)t["cells_culled_transfer_function"].get<uint64_t>(),
               (unsigned long long)t["cells_outside_view"].get<uint64_t>(), (unsigned long long)particles, gp,
               gp > 0 ? particles / gp * 1e-6 : 0.0);
}

// Before any work: the image and timings paths can be written, and neither is an input or the
// other.
void CheckOutputs(const RenderOptions& opt) {
  CheckImagePath(opt.output);
  RefuseInput(opt.output, opt.inputs, "output");
  if (opt.timingsPath.empty()) return;
  if (const std::string problem = OutputPathProblem(opt.timingsPath); !problem.empty())
    throw UsageError("--timings: " + opt.timingsPath + ": " + problem);
  RefuseInput(opt.timingsPath, opt.inputs, "--timings");
  if (SamePath(opt.timingsPath, opt.output))
    throw UsageError("--timings: '" + opt.timingsPath + "' is the output image '" + opt.output + "'");
}

// One frame: the renderer made with the frame known ahead, the mesh set by `setMesh`, the image
// written, the summary line and the timings file. frame_seconds: wall time from the end of the
// mesh read to the written image, on the slowest rank.
void RenderOne(const Scene& scene, const RenderOptions& opt, MPI_Comm comm,
               const std::function<void(Renderer&)>& setMesh) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  RunAgreed(comm, [&] { CheckOutputs(opt); });
  const double start = Now();
  RendererOptions ro;
  ro.compositor = opt.compositor;
  ro.progress = opt.progress;
  FrameSettings frame = scene;
  frame.firstPass = opt.firstPass;
  if (!opt.timingsPath.empty()) frame.render.predictParticles = true;  // the timings name the predicted particles
  ro.firstFrame = frame;
  Renderer renderer(comm, ro);
  setMesh(renderer);
  const Frame f = renderer.Render(frame);
  nlohmann::json t = WriteFrame(f, opt.output, comm);
  double seconds = Now() - start - StageSeconds(f.timings, "read");
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, comm);
  t["compositor"] = opt.compositor;
  t["frame_seconds"] = seconds;
  if (rank == 0) PrintSummary(scene, opt, f, t);
  RunAgreed(comm, [&] {
    if (rank != 0 || opt.timingsPath.empty()) return;
    if (const std::string why = WriteTextReplacing(opt.timingsPath, t.dump(2) + "\n"); !why.empty())
      throw UsageError("--timings: " + opt.timingsPath + ": cannot write: " + why);
  });
}

}  // namespace

nlohmann::json WriteFrame(const Frame& frame, const std::string& output, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  const double t0 = Now();
  RunAgreed(comm, [&] { if (rank == 0) WriteImage(frame.image, output); });
  nlohmann::json t = nlohmann::json::parse(frame.timings.json);
  t["stages_seconds"]["write"] = MinMeanMax(Now() - t0, comm);
  return t;
}

void RunRender(const Scene& scene, const RenderOptions& opt, MPI_Comm comm) {
  RenderOne(scene, opt, comm, [&](Renderer& r) { r.ReadMesh(scene.meshPath, scene.field, scene); });
}

void RunDemo(const Scene& scene, const RenderOptions& opt, MPI_Comm comm) {
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  // Every rank makes the whole procedural mesh and hands the library its own range of cells.
  const MeshPartition demo = MakeDemoMesh();
  const int64_t n = demo.CellCount(), first = n * rank / size, last = n * (rank + 1) / size;
  std::vector<int64_t> offsets(size_t(last - first) + 1);
  for (int64_t c = first; c <= last; ++c) offsets[size_t(c - first)] = demo.offsets[size_t(c)] - demo.offsets[size_t(first)];
  std::vector<uint8_t> types(size_t(last - first));
  for (int64_t c = first; c < last; ++c) {
    const uint8_t k = demo.kinds[size_t(c)];
    types[size_t(c - first)] = k == kTetra ? cell::kTetra : k == kWedge ? cell::kWedge : cell::kHexahedron;
  }
  MeshView view;
  view.points = demo.points.data();
  view.pointType = ValueType::kFloat32;
  view.pointCount = demo.PointCount();
  view.connectivity = demo.connectivity.data() + demo.offsets[size_t(first)];
  view.connectivityType = IndexType::kInt32;
  view.connectivitySize = offsets.back();
  view.offsets = offsets.data();
  view.offsetType = IndexType::kInt64;
  view.cellTypes = types.data();
  view.cellCount = last - first;
  view.globalCellIds = demo.globalCellIds.data() + first;
  view.field.values = demo.scalars.data();
  view.field.type = ValueType::kFloat32;
  view.field.tuples = demo.PointCount();
  view.field.name = scene.field.name;
  RenderOne(scene, opt, comm, [&](Renderer& r) { r.SetMesh(view); });
}

}  // namespace pbvr
