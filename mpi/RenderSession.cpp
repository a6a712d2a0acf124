#include "mpi/RenderSession.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>

#include <vtkCellTypes.h>

#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "mpi/PassBatches.h"
#include "node/Camera.h"
#include "node/Error.h"
#include "node/MeshReader.h"
#include "node/WorkBalance.h"

namespace pbvr {

double StageClock::Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void StageClock::Lap(const std::string& name) {
  double t = Now();
  Add(name, t - mark);
  mark = t;
}

void StageClock::Add(const std::string& name, double seconds) {
  auto it = std::find_if(stages.begin(), stages.end(), [&](auto& s) { return s.first == name; });
  if (it == stages.end()) stages.emplace_back(name, seconds); else it->second += seconds;
}

double StageClock::Seconds(const std::string& name) const {
  auto it = std::find_if(stages.begin(), stages.end(), [&](auto& s) { return s.first == name; });
  return it == stages.end() ? 0.0 : it->second;
}

namespace {

double BytesPerPass(const Scene& s) {
  const int l = s.render.subpixelLevel;
  return double(s.width) * s.height * l * l * sizeof(uint64_t);
}

// The frame's batches of passes from `firstPass` (PassBatches.h).
std::vector<uint32_t> SceneBatches(const Scene& s, uint32_t firstPass) {
  const uint32_t passes = uint32_t(std::max(s.render.passes, 1));
  const double perPass = BytesPerPass(s), mb = 1024.0 * 1024.0;
  const double budget = s.render.BatchMemoryMB(passes * perPass / mb) * mb;
  return CutPasses(firstPass, passes, uint32_t(std::clamp(budget / perPass, 1.0, double(passes))));
}

uint32_t LargestBatch(const std::vector<uint32_t>& batches) {
  return *std::max_element(batches.begin(), batches.end());
}

// OpenCL start-up (loading the ICD's compiler, fetching the cached kernel, one empty launch) and, on
// CPU devices, the first batch's empty z-buffers: the work that need not wait for the mesh, done
// during its read.
struct DeviceStart {
  ClDevice cl;
  HugePageBuffer emptyZbuffers;
};

DeviceStart StartDevice(size_t zbufferBytes) {
  DeviceStart s{OpenClDevice(), {}};
  ParticleRenderer::WarmUp(s.cl);
  if (s.cl.device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU)
    s.emptyZbuffers = ParticleRenderer::EmptyHostZBuffers(zbufferBytes);
  return s;
}

// A single file read whole by every rank, cut into ranges of equal estimated work (node/WorkBalance.h).
MeshPartition ReadBalanced(const Scene& scene, int rank, int size) {
  MeshPartition whole = ReadMesh(scene.meshPath, scene.field, rank, size, true);
  if (whole.CellCount() == 0) return whole;
  const TransferFunction tf(scene.transferFunction, whole.scalarRange[0], whole.scalarRange[1]);
  const int level = scene.render.subpixelLevel;
  WorkEstimate estimate;
  estimate.view = MakeViewParams(scene.camera ? *scene.camera : FitCamera(whole.bounds), scene.width * level,
                                 scene.height * level, whole.origin);
  estimate.passes = scene.render.passes;
  const auto [first, last] = CellRangeByWork(whole, tf, scene.render.subdivide, rank, size, &estimate);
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


bool SameTransferFunction(const TransferFunctionSpec& a, const TransferFunctionSpec& b) {
  return a.rgbPoints == b.rgbPoints && a.points == b.points && a.range == b.range &&
         a.unitDistance == b.unitDistance && a.semantics == b.semantics && a.colorSpace == b.colorSpace;
}

}  // namespace

uint64_t SumOverRanks(uint64_t v, MPI_Comm comm) {
  uint64_t s;
  MPI_Allreduce(&v, &s, 1, MPI_UINT64_T, MPI_SUM, comm);
  return s;
}

RenderSession::RenderSession(const Scene& scene, std::optional<MeshPartition> meshIn, const std::string& compositor,
                             MPI_Comm comm)
    : comm_(comm), scene_(scene) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  const size_t zbufferBytes = size_t(BytesPerPass(scene)) * LargestBatch(SceneBatches(scene, 0));
  std::future<DeviceStart> device = std::async(std::launch::async, StartDevice, zbufferBytes);
  RunAgreed(comm_, [&] {
    if (meshIn) mesh_ = KeepCellRange(*meshIn, rank_, size_);
    else if (size_ > 1 && !IsPartitionedFile(scene.meshPath)) mesh_ = ReadBalanced(scene, rank_, size_);
    else mesh_ = ReadMesh(scene.meshPath, scene.field, rank_, size_);
  });
  meshIn.reset();
  const GlobalMesh global = AgreeOnGlobalMesh(mesh_, scene.meshPath, comm_);
  bounds_ = global.bounds;
  scalarRange_ = global.scalarRange;
  globalCells_ = global.cells;
  setupClock_.Lap("read");
  const int level = scene.render.subpixelLevel, fineW = scene.width * level, fineH = scene.height * level;
  RunAgreed(comm_, [&] {
    ranges_ = ComputeCellRanges(mesh_);
    DeviceStart started = device.get();
    cl_.emplace(std::move(started.cl));
    emptyZbuffers_ = std::move(started.emptyZbuffers);
  });
  SetTransferFunction(scene);
  compositor_ = compositor == "reduce" ? MakeReduceToRootCompositor(comm_, fineW, fineH, scene.background)
                                       : MakeReduceScatterCompositor(comm_, fineW, fineH, scene.background);
  setupClock_.Lap("setup");
}

RenderSession::~RenderSession() = default;

// Cell setup (culling, majorants, Morton order) for a new transfer function or count mode; the
// per-cell ranges are kept.
void RenderSession::SetTransferFunction(const Scene& scene) {
  const bool withIntegral = scene.render.count == CountMode::kRounding;
  if (tfSpec_ && SameTransferFunction(*tfSpec_, scene.transferFunction) && withIntegral_ == withIntegral) return;
  RunAgreed(comm_, [&] {
    renderer_.reset();  // it reads tf_ and cells_ in place
    tfSpec_.reset();
    tf_.emplace(scene.transferFunction, scalarRange_[0], scalarRange_[1]);
    cells_ = PrepareCells(mesh_, ranges_, *tf_, withIntegral);
    renderer_.emplace(*cl_, mesh_, *tf_, cells_, std::move(emptyZbuffers_));
    tfSpec_ = scene.transferFunction;
    withIntegral_ = withIntegral;
  });
}

FrameReport RenderSession::RenderFrame(const FrameRequest& request) {
  const Scene& scene = request.scene;
  FrameReport report;
  RunAgreed(comm_, [&] {
    if (scene.meshPath != scene_.meshPath || scene.width != scene_.width || scene.height != scene_.height ||
        scene.render.subpixelLevel != scene_.render.subpixelLevel || scene.background != scene_.background)
      throw UsageError("a frame cannot change the mesh, image size, background or subpixel level of the session");
    if (scene.render.subdivide > 0) CheckIdsLeaveRoomForChildren(mesh_);
    CheckImagePath(request.output);
  });
  SetTransferFunction(scene);
  const int level = scene.render.subpixelLevel, fineW = scene.width * level, fineH = scene.height * level;
  device::ViewParams view{};
  RunAgreed(comm_, [&] {
    const CameraSpec camera = scene.camera ? *scene.camera : FitCamera(bounds_);
    view = MakeViewParams(camera, fineW, fineH, mesh_.origin);
  });
  compositor_->Reset();
  report.clock.Lap("setup");

  const int maxPasses = scene.render.passes;
  const double target = scene.render.targetError;
  const std::vector<uint32_t> batches = SceneBatches(scene, request.firstPass);
  const uint32_t budget = LargestBatch(batches);
  const bool progress = request.progress && rank_ == 0;
  int done = 0;
  double estimate = 0;
  size_t batch = 0;
  for (uint32_t next = target > 0 ? std::min<uint32_t>(budget, 8) : batches[0]; done < maxPasses;) {
    const uint32_t n = std::min<uint32_t>(next, uint32_t(maxPasses - done));
    FragmentBatch local;
    RunAgreed(comm_, [&] {
      local = renderer_->RenderPasses(view, scene.render, request.firstPass + uint32_t(done), n, report.generate);
    });
    report.clock.Lap("generate+project");
    compositor_->AddPasses(local);
    done += int(n);
    if (target > 0) {
      estimate = compositor_->EstimatedError();  // E ~ 1/sqrt(passes): aim straight at the target
      if (estimate <= target) break;
      const double needed = std::isfinite(estimate) ? done * (estimate / target) * (estimate / target) : 2.0 * done;
      next = uint32_t(std::clamp(needed - done, 1.0, double(budget)));
    } else if (++batch < batches.size()) {
      next = batches[batch];
    }
    report.clock.Lap("composite+average");
    Progress(progress, done, maxPasses);
  }
  report.clock.Lap("composite+average");
  report.passes = done;
  report.estimatedError = target > 0 ? estimate : compositor_->EstimatedError();
  std::optional<AveragedImage> image = compositor_->Finish();
  if (image && level > 1) *image = AverageSubpixels(*image, level);
  report.clock.Lap("gather");
  RunAgreed(comm_, [&] { if (rank_ == 0) WriteImage(*image, request.output); });
  report.clock.Lap("write");
  report.composite = compositor_->Stats();
  return report;
}

}  // namespace pbvr
