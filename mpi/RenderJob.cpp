#include "mpi/RenderJob.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>
#include <vtkCellTypes.h>

#include "compositor/Compositor.h"
#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "node/Camera.h"
#include "node/CellSetup.h"
#include "node/Error.h"
#include "node/MeshReader.h"
#include "node/ClDevice.h"
#include "node/ParticleRenderer.h"
#include "node/TransferFunction.h"
#include "node/WorkBalance.h"

namespace pbvr {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Wall seconds per stage on this rank, in pipeline order.
struct StageClock {
  std::vector<std::pair<std::string, double>> stages;
  double mark = Now();
  void Lap(const std::string& name) {
    double t = Now();
    auto it = std::find_if(stages.begin(), stages.end(), [&](auto& s) { return s.first == name; });
    if (it == stages.end()) stages.emplace_back(name, t - mark); else it->second += t - mark;
    mark = t;
  }
};

uint32_t PassesPerBatch(const Scene& s) {
  const int l = s.render.subpixelLevel;
  const double perPass = double(s.width) * s.height * l * l * sizeof(uint64_t);
  const double budget = s.render.BatchMemoryMB() * 1024.0 * 1024.0;
  return uint32_t(std::clamp(budget / perPass, 1.0, double(s.render.passes)));
}

nlohmann::json MinMeanMax(double v, MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  double mn, mx, sum;
  MPI_Allreduce(&v, &mn, 1, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(&v, &mx, 1, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(&v, &sum, 1, MPI_DOUBLE, MPI_SUM, comm);
  return {{"min", mn}, {"mean", sum / size}, {"max", mx}};
}

// A single file read whole by every rank, cut into ranges of equal estimated work (node/WorkBalance.h).
MeshPartition ReadBalanced(const Scene& scene, int rank, int size) {
  MeshPartition whole = ReadMesh(scene.meshPath, scene.field, rank, size, true);
  if (whole.CellCount() == 0) return whole;
  const TransferFunction tf(scene.transferFunction, whole.scalarRange[0], whole.scalarRange[1]);
  const auto [first, last] = CellRangeByWork(whole, tf, scene.render.subdivide, rank, size);
  if (rank != 0) whole.skippedCellTypes.clear();  // counted once, by rank 0
  return KeepCells(whole, first, last);
}

// Subdivided children take bits 40-55 of their parent's global id.
void CheckIdsLeaveRoomForChildren(const MeshPartition& mesh) {
  for (uint64_t id : mesh.globalCellIds)
    if ((id >> 40) & 0xFFFFu)
      throw DataError("render.subdivide: global cell id " + std::to_string(id) +
                      " uses bits 40-55, which subdivided children need");
}

uint64_t CountTetrahedra(const MeshPartition& mesh) {
  return uint64_t(std::count(mesh.kinds.begin(), mesh.kinds.end(), uint8_t(PBVR_KIND_TETRA)));
}

uint64_t SumOverRanks(uint64_t v, MPI_Comm comm) {
  uint64_t s;
  MPI_Allreduce(&v, &s, 1, MPI_UINT64_T, MPI_SUM, comm);
  return s;
}

// Algorithm 1's last step: each pixel is the mean of its level x level sub-pixels.
AveragedImage AverageSubpixels(const AveragedImage& fine, int level) {
  AveragedImage img;
  img.width = fine.width / level;
  img.height = fine.height / level;
  img.rgba.assign(size_t(img.width) * img.height * 4, 0.0f);
  const double norm = 1.0 / (level * level);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 4; ++c) {
        double sum = 0;
        for (int dy = 0; dy < level; ++dy)
          for (int dx = 0; dx < level; ++dx)
            sum += fine.rgba[4 * (size_t(y * level + dy) * fine.width + size_t(x * level + dx)) + c];
        img.rgba[4 * (size_t(y) * img.width + x) + c] = float(sum * norm);
      }
  return img;
}

// What the ranks agree on after reading: bounds, field range, cell count; one origin for all ranks
// so that float coordinates, hence images, do not depend on the rank count.
struct GlobalMesh {
  std::array<double, 6> bounds;
  std::array<double, 2> scalarRange;
  uint64_t cells = 0;
};

void WarnSkippedCells(const MeshPartition& mesh, const std::string& path, MPI_Comm comm) {
  std::vector<int64_t> byType(256, 0), total(256, 0);
  for (int t = 0; t < 256; ++t) {
    const char* name = vtkCellTypes::GetClassNameFromTypeId(t);
    auto it = name ? mesh.skippedCellTypes.find(name) : mesh.skippedCellTypes.end();
    if (it != mesh.skippedCellTypes.end()) byType[t] = it->second;
  }
  MPI_Reduce(byType.data(), total.data(), 256, MPI_INT64_T, MPI_SUM, 0, comm);
  int rank;
  MPI_Comm_rank(comm, &rank);
  int64_t sum = 0;
  std::string detail;
  for (int t = 0; t < 256; ++t)
    if (total[t] > 0) {
      sum += total[t];
      detail += (detail.empty() ? "" : ", ") + std::string(vtkCellTypes::GetClassNameFromTypeId(t)) + " " +
                std::to_string(total[t]);
    }
  if (rank == 0 && sum > 0)
    std::fprintf(stderr, "warning: %s: skipped %lld cells of unsupported types (%s)\n", path.c_str(),
                 (long long)sum, detail.c_str());
}

GlobalMesh AgreeOnGlobalMesh(MeshPartition& mesh, const std::string& path, MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  GlobalMesh g;
  double lo[4] = {-mesh.bounds[0], -mesh.bounds[2], -mesh.bounds[4], -mesh.scalarRange[0]};
  double hi[4] = {mesh.bounds[1], mesh.bounds[3], mesh.bounds[5], mesh.scalarRange[1]};
  if (mesh.CellCount() == 0) std::fill(lo, lo + 4, -INFINITY), std::fill(hi, hi + 4, -INFINITY);
  MPI_Allreduce(MPI_IN_PLACE, lo, 4, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(MPI_IN_PLACE, hi, 4, MPI_DOUBLE, MPI_MAX, comm);
  g.bounds = {-lo[0], hi[0], -lo[1], hi[1], -lo[2], hi[2]};
  g.scalarRange = {-lo[3], hi[3]};
  g.cells = SumOverRanks(uint64_t(mesh.CellCount()), comm);
  RunAgreed(comm, [&] {
    if (g.cells == 0) throw DataError(path + ": no cells of a supported type");
  });
  if (size > 1) WarnSkippedCells(mesh, path, comm);
  if (!mesh.worldPoints.empty() || mesh.points.empty()) {
    SetOrigin(mesh, {0.5 * (g.bounds[0] + g.bounds[1]), 0.5 * (g.bounds[2] + g.bounds[3]),
                     0.5 * (g.bounds[4] + g.bounds[5])});
    std::vector<double>().swap(mesh.worldPoints);
  }
  return g;
}

void Progress(bool on, int done, int total) {
  if (!on) return;
  std::fprintf(stderr, "\rpbvr: passes %d/%d", done, total);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace

void RunRender(const Scene& scene, std::optional<MeshPartition> meshIn, const RenderOptions& opt,
               MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  StageClock clock;
  int size;
  MPI_Comm_size(comm, &size);
  MeshPartition mesh;
  RunAgreed(comm, [&] {
    if (meshIn) mesh = KeepCellRange(*meshIn, rank, size);
    else if (size > 1 && !IsPartitionedFile(scene.meshPath)) mesh = ReadBalanced(scene, rank, size);
    else mesh = ReadMesh(scene.meshPath, scene.field, rank, size);
  });
  GlobalMesh global = AgreeOnGlobalMesh(mesh, scene.meshPath, comm);
  clock.Lap("read");

  std::optional<TransferFunction> tf;
  CellSetup cells;
  device::ViewParams view{};
  std::optional<ClDevice> cl;
  std::optional<ParticleRenderer> renderer;
  const int level = scene.render.subpixelLevel, fineW = scene.width * level, fineH = scene.height * level;
  RunAgreed(comm, [&] {
    tf.emplace(scene.transferFunction, global.scalarRange[0], global.scalarRange[1]);
    if (scene.render.subdivide > 0) CheckIdsLeaveRoomForChildren(mesh);
    cells = PrepareCells(mesh, ComputeCellRanges(mesh), *tf, scene.render.count == CountMode::kRounding);
    CameraSpec camera = scene.camera ? *scene.camera : FitCamera(global.bounds);
    view = MakeViewParams(camera, fineW, fineH, mesh.origin);
    cl.emplace(OpenClDevice());
    renderer.emplace(*cl, mesh, *tf, cells);
  });
  auto compositor = opt.compositor == "reduce"
                        ? MakeReduceToRootCompositor(comm, fineW, fineH, scene.background)
                        : MakeReduceScatterCompositor(comm, fineW, fineH, scene.background);
  clock.Lap("setup");

  const int maxPasses = scene.render.passes;
  const double target = scene.render.targetError;
  const uint32_t budget = PassesPerBatch(scene);
  const bool progress = opt.progress && rank == 0;
  GenerateStats gen;
  FragmentBatch local{fineW, fineH, 0, nullptr};
  int done = 0;
  double estimate = 0;
  for (uint32_t next = target > 0 ? std::min<uint32_t>(budget, 8) : budget; done < maxPasses;) {
    const uint32_t n = std::min<uint32_t>(next, uint32_t(maxPasses - done));
    RunAgreed(comm, [&] {
      local.fragments = renderer->RenderPasses(view, scene.render, opt.firstPass + uint32_t(done), n, gen);
    });
    local.passes = int(n);
    clock.Lap("generate+project");
    compositor->AddPasses(local);
    done += int(n);
    if (target > 0) {
      estimate = compositor->EstimatedError();  // E ~ 1/sqrt(passes): aim straight at the target
      if (estimate <= target) break;
      const double needed = std::isfinite(estimate) ? done * (estimate / target) * (estimate / target) : 2.0 * done;
      next = uint32_t(std::clamp(needed - done, 1.0, double(budget)));
    }
    clock.Lap("composite+average");
    Progress(progress, done, maxPasses);
  }
  clock.Lap("composite+average");
  const int total = done;
  if (target <= 0) estimate = compositor->EstimatedError();
  std::optional<AveragedImage> image = compositor->Finish();
  if (image && level > 1) *image = AverageSubpixels(*image, level);
  clock.Lap("gather");
  RunAgreed(comm, [&] { if (rank == 0) WriteImage(*image, opt.output); });
  clock.Lap("write");

  nlohmann::json stages = nlohmann::json::object();
  for (auto& [name, sec] : clock.stages) stages[name] = MinMeanMax(sec, comm);
  const uint64_t particles = SumOverRanks(gen.particles, comm);
  const uint64_t candidates = SumOverRanks(gen.candidates, comm);
  const uint64_t culledTf = SumOverRanks(uint64_t(cells.culledByTransferFunction), comm);
  const uint64_t degenerate = SumOverRanks(uint64_t(cells.degenerate), comm);
  const uint64_t outside = SumOverRanks(gen.cellsOutsideView, comm);
  const uint64_t tets = SumOverRanks(CountTetrahedra(mesh), comm);
  const uint64_t cellsTotal = global.cells + tets * ((uint64_t(1) << (3 * scene.render.subdivide)) - 1);
  const uint64_t childrenCulled = SumOverRanks(gen.childrenCulled, comm);
  const CompositeStats& cs = compositor->Stats();
  const uint64_t bytes = SumOverRanks(cs.bytesSent, comm);
  stages["composite"] = MinMeanMax(cs.compositeSeconds, comm);
  stages["average"] = MinMeanMax(cs.averageSeconds, comm);
  if (rank != 0) return;
  double gp = stages["generate+project"]["max"].get<double>();
  std::fprintf(stderr, "pbvr: %s %dx%d, %d passes, %llu cells (%llu culled by transfer function, %llu outside view), "
               "%llu particles, generate+project %.3f s (%.1f M particles/s)\n",
               opt.output.c_str(), scene.width, scene.height, total, (unsigned long long)cellsTotal,
               (unsigned long long)culledTf, (unsigned long long)outside, (unsigned long long)particles, gp,
               gp > 0 ? particles / gp * 1e-6 : 0.0);
  if (opt.timingsPath.empty()) return;
  nlohmann::json t = {{"ranks", size}, {"passes", total}, {"width", scene.width}, {"height", scene.height},
                      {"device", cl->description}, {"compositor", opt.compositor}, {"stages_seconds", stages}, {"cells", cellsTotal},
                      {"cells_culled_transfer_function", culledTf}, {"cells_degenerate", degenerate},
                      {"cells_outside_view", outside}, {"candidates", candidates},
                      {"subdivide", scene.render.subdivide}, {"mesh_cells", global.cells},
                      {"subdivided_children_culled", childrenCulled},
                      {"particles", particles}, {"bytes_sent", bytes},
                      {"target_error", target}, {"estimated_error", estimate}};
  std::ofstream(opt.timingsPath) << t.dump(2) << "\n";
}

}  // namespace pbvr
