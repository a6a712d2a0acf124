#include "mpi/RenderSession.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <future>
#include <thread>

#include <sched.h>

#include <vtkCellTypes.h>

#include <nlohmann/json.hpp>

#include "compositor/OpacityCorrection.h"
#include "compositor/TileConvergence.h"
#include "mpi/CollectiveErrors.h"
#include "mpi/GlobalIdCheck.h"
#include "mpi/PassBatches.h"
#include "mpi/StageStats.h"
#include "node/scene/Camera.h"
#include "pbvr/Error.hpp"
#include "node/mesh/MeshReader.h"
#include "node/mesh/WorkBalance.h"
#include "node/model/LocalUnits.h"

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

double BytesPerPass(const FrameSettings& s) {
  const int l = s.render.subpixelLevel;
  return double(s.width) * s.height * l * l * sizeof(uint64_t);
}

// A cell visit yields few particles where each rank holds this many cells per (fine) pixel or more:
// its frame's work is the visits, and bigger batches visit each cell fewer times.
constexpr double kVisitBoundCellsPerPixel = 4;
constexpr double kVisitBoundMaxMB = 1024;
constexpr int kFilteredBlocks = 4;  // PBVR_FILTER_BLOCKS (kernels/VisitFilter.h): the blocks one visit filters

// The frame's batches of passes from `firstPass` (PassBatches.h); `globalCells` over `ranks` sets
// whether the visits are the work (0: unknown, the default).
std::vector<uint32_t> SceneBatches(const FrameSettings& s, uint32_t firstPass, uint64_t globalCells = 0, int ranks = 1) {
  const uint32_t passes = uint32_t(std::max(s.render.passes, 1));
  const double perPass = BytesPerPass(s), mb = 1024.0 * 1024.0;
  const double pixels = perPass / sizeof(uint64_t);
  const bool visitBound = double(globalCells) >= kVisitBoundCellsPerPixel * pixels * std::max(ranks, 1);
  const double blocksMB = kFilteredBlocks * PBVR_PASS_BLOCK * perPass / mb;  // one visit's blocks
  const double budget =
      s.render.BatchMemoryMB(passes * perPass / mb, visitBound, std::min(blocksMB, kVisitBoundMaxMB)) * mb;
  return CutPasses(firstPass, passes, uint32_t(std::clamp(budget / perPass, 1.0, double(passes))));
}

uint32_t LargestBatch(const std::vector<uint32_t>& batches) {
  return *std::max_element(batches.begin(), batches.end());
}

// OpenCL start-up (loading the ICD's compiler, fetching the cached kernel, one empty launch) and, on
// CPU devices, the first batch's empty z-buffers: the work that need not wait for the mesh, done
// during its read.
template <typename Start>
Start StartDevice(DeviceSelection selection, size_t zbufferBytes) {
  Start s{OpenClDevice(selection), {}};
  ParticleRenderer::WarmUp(s.cl);
  if (zbufferBytes > 0 && (s.cl.device.template getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU))
    s.emptyZbuffers = ParticleRenderer::EmptyHostZBuffers(zbufferBytes);
  return s;
}

// A single file read whole by every rank, cut into ranges of equal estimated work (node/mesh/WorkBalance.h).
std::pair<int64_t, int64_t> WorkRange(MeshPartition& whole, const FrameSettings& frame, int rank, int size) {
  SetOrigin(whole, whole.origin, LengthScaleOf(whole.bounds));  // the unit AgreeOnGlobalMesh will agree on
  const FieldFrame fieldFrame = FieldFrameOf(frame.transferFunction, whole.scalarRange[0], whole.scalarRange[1]);
  NormaliseField(whole, fieldFrame);
  const TransferFunction tf(LocalTransferFunction(frame.transferFunction, whole.scale, fieldFrame), 0, 1,
                            whole.HasColorField() ? std::optional(whole.colorScalarRange) : std::nullopt);
  const int level = frame.render.subpixelLevel;
  WorkEstimate estimate;
  estimate.view = MakeViewParams(frame.camera ? *frame.camera : FitCamera(whole.bounds), frame.width * level,
                                 frame.height * level, whole.origin, whole.bounds, whole.scale);
  estimate.passes = frame.render.passes;
  estimate.opacityRays = frame.render.RaysOpacity() ? frame.render.opacityRays : 0;
  return CellRangeByWork(whole, tf, frame.render.subdivide, rank, size, &estimate);
}

// This rank's cells [first, last) of a whole file's partition.
MeshPartition KeepRange(MeshPartition& whole, std::pair<int64_t, int64_t> range, int rank) {
  if (rank != 0) whole.skippedCellTypes.clear();  // counted once, by rank 0
  return KeepCells(whole, range.first, range.second);
}

MeshPartition ReadBalanced(const std::string& path, const FieldRequest& field, const FrameSettings& frame, int rank,
                           int size) {
  MeshPartition whole = ReadMesh(path, field, rank, size, true);
  if (whole.CellCount() == 0) return whole;
  return KeepRange(whole, WorkRange(whole, frame, rank, size), rank);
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

// The field's range over all ranks' cells ({+inf, -inf} where no rank has a cell).
std::array<double, 2> AgreeOnRange(const MeshPartition& mesh, MPI_Comm comm) {
  double r[2] = {-mesh.scalarRange[0], mesh.scalarRange[1]};
  if (mesh.CellCount() == 0) r[0] = r[1] = -INFINITY;
  MPI_Allreduce(MPI_IN_PLACE, r, 2, MPI_DOUBLE, MPI_MAX, comm);
  return {-r[0], r[1]};
}

// The colour field's range over the ranks (ranks without cells count nothing).
std::array<double, 2> AgreeOnColourRange(const MeshPartition& mesh, MPI_Comm comm) {
  double r[2] = {-mesh.colorScalarRange[0], mesh.colorScalarRange[1]};
  if (mesh.CellCount() == 0) r[0] = r[1] = -INFINITY;
  MPI_Allreduce(MPI_IN_PLACE, r, 2, MPI_DOUBLE, MPI_MAX, comm);
  return {-r[0], r[1]};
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
  CheckGlobalIdsAcrossRanks(mesh, comm);
  RunAgreed(comm, [&] {
    const double scale = LengthScaleOf(g.bounds);  // one local unit for all ranks (LocalUnits.h)
    if (!mesh.worldPoints.empty() || mesh.points.empty()) {
      SetOrigin(mesh, {0.5 * g.bounds[0] + 0.5 * g.bounds[1], 0.5 * g.bounds[2] + 0.5 * g.bounds[3],
                       0.5 * g.bounds[4] + 0.5 * g.bounds[5]}, scale);
      std::vector<double>().swap(mesh.worldPoints);
    }
    NormaliseField(mesh, ProvisionalFieldFrame(g.scalarRange[0], g.scalarRange[1]));
  });
  return g;
}

void Progress(bool on, int done, int total) {
  if (!on) return;
  std::fprintf(stderr, "\rpbvr: passes %d/%d", done, total);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}


uint64_t CountTetrahedra(const MeshPartition& mesh) {
  return uint64_t(std::count(mesh.kinds.begin(), mesh.kinds.end(), uint8_t(PBVR_KIND_TETRA)));
}

bool SameTransferFunction(const TransferFunctionSpec& a, const TransferFunctionSpec& b) {
  return a.rgbPoints == b.rgbPoints && a.points == b.points && a.range == b.range &&
         a.unitDistance == b.unitDistance && a.semantics == b.semantics && a.colorSpace == b.colorSpace &&
         a.colorRange == b.colorRange && a.nanColor == b.nanColor && a.nan == b.nan;
}

}  // namespace

nlohmann::json MinMeanMax(double v, MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  double mn, mx, sum;
  MPI_Allreduce(&v, &mn, 1, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(&v, &mx, 1, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(&v, &sum, 1, MPI_DOUBLE, MPI_SUM, comm);
  return {{"min", mn}, {"mean", sum / size}, {"max", mx}};
}

uint64_t SumOverRanks(uint64_t v, MPI_Comm comm) {
  uint64_t s;
  MPI_Allreduce(&v, &s, 1, MPI_UINT64_T, MPI_SUM, comm);
  return s;
}

RenderSession::RenderSession(MPI_Comm comm, SessionOptions options) : comm_(comm), options_(std::move(options)) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
  MPI_Comm node;
  MPI_Comm_split_type(comm_, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &nodeRanks_);
  MPI_Comm_free(&node);
  RunAgreed(comm_, [&] {
    if (options_.compositor != "reduce-scatter" && options_.compositor != "reduce")
      throw UsageError("compositor: '" + options_.compositor + "' is not one of reduce-scatter, reduce");
    if (!(options_.batchMemoryMB >= 0) || !std::isfinite(options_.batchMemoryMB))
      throw UsageError("batch memory: must be a finite number of MB >= 0");
  });
  size_t zbufferBytes = 0;
  if (options_.firstFrame) {
    const FrameSettings first = WithSessionDefaults(*options_.firstFrame);
    zbufferBytes = size_t(BytesPerPass(first)) * LargestBatch(SceneBatches(first, 0));
    // Not ahead of the work budget's check where they would not fit (the frame is then refused).
    if (double(zbufferBytes) > AvailableBytes()) zbufferBytes = 0;
  }
  if (options_.device.context) callerContext_ = cl::Context(options_.device.context, true);
  if (options_.device.device) callerDevice_ = cl::Device(options_.device.device, true);
  deviceStart_ = std::async(std::launch::async, StartDevice<DeviceStart>, options_.device, zbufferBytes);
}

RenderSession::~RenderSession() = default;

FrameSettings RenderSession::WithSessionDefaults(const FrameSettings& frame) const {
  FrameSettings f = frame;
  if (f.render.batchMemoryMB == 0) f.render.batchMemoryMB = options_.batchMemoryMB;
  return f;
}

void RenderSession::AwaitDevice() {
  if (cl_) return;
  if (!deviceStart_.valid()) throw DeviceError("the OpenCL device failed to start earlier");
  DeviceStart started = deviceStart_.get();
  cl_.emplace(std::move(started.cl));
  emptyZbuffers_ = std::move(started.emptyZbuffers);
}

// Collective until every rank's device has started once; afterwards local (no collective per frame).
std::string RenderSession::DeviceName() {
  if (!deviceAgreed_) RunAgreed(comm_, [&] { AwaitDevice(); });
  deviceAgreed_ = true;
  return cl_->description;
}

bool RenderSession::KernelFromCache() {
  if (!deviceAgreed_) RunAgreed(comm_, [&] { AwaitDevice(); });
  deviceAgreed_ = true;
  return cl_->programFromCache;
}

StageClock RenderSession::TakeSetupClock() {
  StageClock c = setupClock_;
  setupClock_.stages.clear();
  return c;
}

void RenderSession::ReadMesh(const std::string& path, const FieldRequest& field, const FrameSettings& balanceFor) {
  if (!hasMesh_ && setupClock_.stages.empty() && !options_.firstFrame) setupClock_.mark = StageClock::Now();
  steps_.Forget();
  RunAgreed(comm_, [&] {
    renderer_.reset();
    hasMesh_ = false;
    if (size_ > 1 && !IsPartitionedFile(path)) mesh_ = ReadBalanced(path, field, WithSessionDefaults(balanceFor), rank_, size_);
    else mesh_ = pbvr::ReadMesh(path, field, rank_, size_);
  });
  AfterMesh(path);
}

bool RenderSession::ReadStep(const SeriesStep& step, const std::string& label, const FieldRequest& field,
                             const FrameSettings& balanceFor) {
  if (!field.colorName.empty())  // the step reader converts the opacity field only
    RunAgreed(comm_, [] {
      throw UsageError("color_field: not supported for time series yet; render each step's file alone");
    });
  if (setupClock_.stages.empty() && (hasMesh_ || !options_.firstFrame)) setupClock_.mark = StageClock::Now();
  MeshPartition next;
  bool kept = false;
  const bool whole = size_ > 1 && IsSingleFileStep(step);
  RunAgreed(comm_, [&] { next = steps_.Read(step, label, field, rank_, size_, whole, kept); });
  const auto everyRank = [&](bool v) {
    int all = v ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &all, 1, MPI_INT, MPI_MIN, comm_);
    return all == 1;
  };
  const bool keptHere = kept;
  kept = everyRank(kept && hasMesh_);
  RunAgreed(comm_, [&] {
    if (!kept && keptHere) {  // another rank reads the step whole: so does this one
      steps_.Forget();
      bool again = false;
      next = steps_.Read(step, label, field, rank_, size_, whole, again);
    }
    if (!whole) return;
    if (kept) {  // the field of the whole file: this rank's cut of it
      if (next.cellScalars && int64_t(next.scalars.size()) >= stepRange_.second) {
        next.scalars = std::vector<float>(next.scalars.begin() + stepRange_.first, next.scalars.begin() + stepRange_.second);
        next.fieldValues = std::vector<double>(next.fieldValues.begin() + stepRange_.first,
                                               next.fieldValues.begin() + stepRange_.second);
      }
      return;
    }
    if (next.CellCount() == 0) return;
    stepRange_ = WorkRange(next, WithSessionDefaults(balanceFor), rank_, size_);
    next = KeepRange(next, stepRange_, rank_);
  });
  if (kept && !everyRank(next.scalars.size() == mesh_.ScalarCount() && next.cellScalars == mesh_.cellScalars)) {
    steps_.Forget();  // not the layout kept (not expected): read the step whole
    return ReadStep(step, label, field, balanceFor);
  }
  if (!kept) {
    renderer_.reset();
    hasMesh_ = false;
    mesh_ = std::move(next);
    AfterMesh(label);
    return false;
  }
  setupClock_.Lap("read");
  SetScalars(std::move(next.fieldValues), next.scalarRange);
  setupClock_.Lap("setup");
  return true;
}

void RenderSession::SetMesh(MeshPartition mesh, const std::string& name) {
  steps_.Forget();
  if (!hasMesh_ && setupClock_.stages.empty() && !options_.firstFrame) setupClock_.mark = StageClock::Now();
  renderer_.reset();
  hasMesh_ = false;
  mesh_ = std::move(mesh);
  AfterMesh(name);
}

// What follows a new partition: the ranks agree on bounds, field range and origin, then the
// per-cell ranges; the transfer function's cell setup waits for the next frame (or is done now for
// the session's known first frame).
void RenderSession::AfterMesh(const std::string& name) {
  tfSpec_.reset();
  const GlobalMesh global = AgreeOnGlobalMesh(mesh_, name, comm_);
  bounds_ = global.bounds;
  scalarRange_ = global.scalarRange;
  colourRange_.reset();
  if (mesh_.HasColorField()) colourRange_ = AgreeOnColourRange(mesh_, comm_);
  globalCells_ = global.cells;
  opacity_.reset();
  meshName_ = name;
  setupClock_.Lap("read");
  RunAgreed(comm_, [&] {
    ranges_ = ComputeCellRanges(mesh_);
    AwaitDevice();
  });
  deviceAgreed_ = true;
  hasMesh_ = true;
  if (options_.firstFrame) {
    Prepare(*options_.firstFrame);
    options_.firstFrame.reset();
  }
  setupClock_.Lap("setup");
}

void RenderSession::SetScalars(std::vector<double> scalars, std::array<double, 2> range, const float* borrowed) {
  RunAgreed(comm_, [&] {
    if (!hasMesh_) throw UsageError("update field: no mesh (set or read one first)");
    if (!borrowed && scalars.size() != mesh_.ScalarCount())
      throw DataError("update field: " + std::to_string(scalars.size()) + " values, the mesh has " +
                      std::to_string(mesh_.ScalarCount()));
    renderer_.reset();  // it reads the scalars in place
    tfSpec_.reset();
    mesh_.scalars.clear();
    mesh_.fieldValues = std::move(scalars);
    mesh_.borrowedScalars = borrowed;
    mesh_.scalarRange = range;
  });
  scalarRange_ = AgreeOnRange(mesh_, comm_);
  RunAgreed(comm_, [&] {
    NormaliseField(mesh_, ProvisionalFieldFrame(scalarRange_[0], scalarRange_[1]));
    UpdateFieldRanges(mesh_, ranges_);  // the geometric part stays (CellRanges.h)
  });
}

// Cell setup (culling, majorants, Morton order) for a new transfer function or count mode; the
// per-cell ranges are kept.
void RenderSession::SetTransferFunction(const FrameSettings& frame) {
  const bool withIntegral = frame.render.count == CountMode::kRounding;
  if (tfSpec_ && SameTransferFunction(*tfSpec_, frame.transferFunction) && withIntegral_ == withIntegral) return;
  RunAgreed(comm_, [&] {
    renderer_.reset();  // it reads tf_ and cells_ in place
    tfSpec_.reset();
    const FieldFrame fieldFrame = FieldFrameOf(frame.transferFunction, scalarRange_[0], scalarRange_[1]);
    if (FieldFrame{mesh_.fieldFrame[0], mesh_.fieldFrame[1]} != fieldFrame) {  // the range moved: renormalise
      NormaliseField(mesh_, fieldFrame);
      UpdateFieldRanges(mesh_, ranges_);
    }
    tf_.emplace(LocalTransferFunction(frame.transferFunction, mesh_.scale, fieldFrame), 0, 1, colourRange_);
    cells_ = PrepareCells(mesh_, ranges_, *tf_, withIntegral);
    renderer_.emplace(*cl_, mesh_, *tf_, cells_, std::move(emptyZbuffers_));
    tfSpec_ = frame.transferFunction;
    withIntegral_ = withIntegral;
    ++tfVersion_;
  });
}

// The compositor for the frame's fine image size and background (kept while they stay).
void RenderSession::SetCompositor(const FrameSettings& frame) {
  const int level = frame.render.subpixelLevel, fineW = frame.width * level, fineH = frame.height * level;
  const std::array<double, 5> shape{double(fineW), double(fineH), frame.background[0], frame.background[1],
                                    frame.background[2]};
  if (compositor_ && shape == compositorShape_) return;
  RunAgreed(comm_, [&] {
    if (frame.width <= 0 || frame.height <= 0 || level < 1)
      throw UsageError("image: width, height and subpixel level must be > 0");
    compositor_.reset();
    const double pixels = double(fineW) * fineH, tile = std::ceil(pixels / size_);  // ReduceScatterCompositor's tiles
    CheckPixelSumMemory(options_.compositor == "reduce" ? (rank_ == 0 ? pixels : 0.0)
                                                        : std::clamp(pixels - tile * rank_, 0.0, tile),
                        rank_);
    compositor_ = options_.compositor == "reduce" ? MakeReduceToRootCompositor(comm_, fineW, fineH, frame.background)
                                                  : MakeReduceScatterCompositor(comm_, fineW, fineH, frame.background);
    compositorShape_ = shape;
  });
}

FrameMemory RenderSession::SessionFrameMemory(const FrameSettings& frame, const std::vector<uint32_t>& batches) const {
  FrameMemory m{};
  const int level = frame.render.subpixelLevel;
  const double fine = double(frame.width) * level * frame.height * level, rgba = 4 * sizeof(float);
  const double batchBytes = BytesPerPass(frame) * LargestBatch(batches);
  m[kZBufferBuffer] = std::max(0.0, batchBytes - double(renderer_->ZBufferBytesHeld()));
  const bool reduce = options_.compositor == "reduce";
  const double tile = std::ceil(fine / size_);
  m[kImageTileBuffer] = rgba * (reduce ? (rank_ == 0 ? fine : 0.0) : std::clamp(fine - tile * rank_, 0.0, tile));
  if (rank_ == 0) {
    m[kGatheredImageBuffer] = rgba * ((size_ > 1 && !reduce ? fine : 0.0) +
                                      (level > 1 ? double(frame.width) * frame.height : 0.0));
    if (reduce && size_ > 1) m[kMergedBatchBuffer] = batchBytes;
  }
  if (frame.render.RaysOpacity())  // a thread's sums each, and the ranks' total (8 bytes a pixel)
    m[kOpacityBuffer] = 8.0 * frame.width * frame.height * (OpacityThreads() + 1);
  return m;
}

void RenderSession::Prepare(const FrameSettings& frame) {
  RunAgreed(comm_, [&] {
    if (!hasMesh_) throw UsageError("no mesh: set or read one before rendering");
  });
  SetTransferFunction(frame);
  SetCompositor(frame);
}

// The host threads of the opacity pass: the cores this rank may use, as many as PoCL's on a CPU
// device. A rank that its launcher bound to fewer cores than the node's uses those; unbound ranks
// share the node's cores (with 64 ranks on a 64-core node, 64 threads each would be 4096).
int RenderSession::OpacityThreads() const {
  const unsigned nodeCores = std::max(1u, std::thread::hardware_concurrency());
  unsigned bound = nodeCores;
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) bound = unsigned(std::max(1, CPU_COUNT(&set)));
  const unsigned cores = bound < nodeCores ? bound : std::max(1u, nodeCores / unsigned(std::max(1, nodeRanks_)));
  const bool cpu = (cl_->device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) != 0;
  return int(cpu ? std::min<unsigned>(cores, cl_->device.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>()) : cores);
}

// Opacity from rays (render.opacity "rays", or "auto" where the frame allows it): the summed optical
// depth of the frame's view on every rank, ray-integrated again only where the view, the transfer
// function (or field) or the rays per pixel changed. This rank's rays run here, without a
// collective: a failure waits in `failure` for the next agreement (the first batch's), and the sum
// over the ranks (SumOpacity) follows that batch, so that a rank with fewer rays generates its
// particles meanwhile instead of waiting (node/mesh/WorkBalance.h splits by the sum of both).
void RenderSession::UpdateOpacity(const device::ViewParams& view, const FrameSettings& scene,
                                  std::exception_ptr& failure) {
  const RenderSpec& r = scene.render;
  RunAgreed(comm_, [&] {
    const char* why = r.subpixelLevel > 1             ? "needs render.subpixel_level 1"
                      : r.count != CountMode::kPoisson  ? "needs render.count \"poisson\""
                      : r.hardCore                      ? "does not combine with render.hard_core"
                                                        : nullptr;
    if (why) throw UsageError(std::string("render.opacity \"rays\": ") + why + " (use \"passes\")");
  });
  if (opacity_ && std::memcmp(&opacity_->view, &view, sizeof view) == 0 && opacity_->tfVersion == tfVersion_ &&
      opacity_->rays == r.opacityRays)
    return;
  opacity_.reset();
  localOpacity_ = OpacityCache{view, tfVersion_, r.opacityRays, {}};
  try {
    AddOpticalDepth(mesh_, *tf_, view, r.opacityRays, cells_.visible, OpacityThreads(), localOpacity_->depth);
  } catch (...) {
    failure = std::current_exception();
  }
}

// The ranks' sum of the optical depth UpdateOpacity left in localOpacity_, now the frame's (every
// rank's: the tile owners estimate its error). Collective where one is pending.
void RenderSession::SumOpacity() {
  if (!localOpacity_) return;
  opacity_ = std::move(*localOpacity_);
  localOpacity_.reset();
  std::vector<uint64_t>& sum = opacity_->depth.sum;
  MPI_Allreduce(MPI_IN_PLACE, sum.data(), int(sum.size()), MPI_UINT64_T, MPI_SUM, comm_);
}

FrameReport RenderSession::RenderFrame(const FrameSettings& settings, const BatchHook* hook) {
  const FrameSettings scene = WithSessionDefaults(settings);
  FrameReport report;
  // Three collectives before the particles of a frame that keeps its transfer function and image
  // size (each costs a loaded machine about a millisecond): the checks with the view, the plan,
  // and the work budget's agreement (docs/performance.md, Fixed cost per steady frame).
  const int level = scene.render.subpixelLevel, fineW = scene.width * level, fineH = scene.height * level;
  device::ViewParams view{};
  RunAgreed(comm_, [&] {
    if (!hasMesh_) throw UsageError("no mesh: set or read one before rendering");
    if (scene.render.passes < 1) throw UsageError("render.passes: must be >= 1");
    if (scene.render.subdivide > 0) CheckIdsLeaveRoomForChildren(mesh_);
    if (scene.render.subdivide > 0 && mesh_.HasColorField())
      throw UsageError("render.subdivide: not supported with a colour field (color_field)");
    const CameraSpec camera = scene.camera ? *scene.camera : FitCamera(bounds_);
    view = MakeViewParams(camera, fineW, fineH, mesh_.origin, bounds_, mesh_.scale);
  });
  SetTransferFunction(scene);  // Prepare without its mesh check, done above
  SetCompositor(scene);
  const std::vector<uint32_t> batches = SceneBatches(scene, scene.firstPass, globalCells_, size_);
  // The work budget, before anything is generated (mpi/WorkBudget.h).
  WorkPrediction prediction;
  RunAgreed(comm_, [&] { prediction = renderer_->Predict(view, scene.render); });
  report.work = AgreeOnFrameWork(prediction, scene, SessionFrameMemory(scene, batches), comm_);
  if (PastWorkBudget(report.work) && !report.work.particlesPredicted) {  // the refusal names the particles
    RenderSpec withParticles = scene.render;
    withParticles.predictParticles = true;
    RunAgreed(comm_, [&] { prediction = renderer_->Predict(view, withParticles); });
    report.work = AgreeOnFrameWork(prediction, scene, SessionFrameMemory(scene, batches), comm_);
  }
  try {  // decided on agreed numbers: every rank throws alike, no collective needed
    CheckWorkBudget(report.work, scene);
  } catch (const UsageError& e) {
    throw UsageError(e.what(), true);
  }
  compositor_->Reset();
  report.clock.Lap("setup");
  const bool rays = scene.render.RaysOpacity();
  std::exception_ptr opacityFailure;  // this rank's, agreed with the first batch
  if (rays) {
    UpdateOpacity(view, scene, opacityFailure);
    report.clock.Lap("opacity");
  }

  const int maxPasses = scene.render.passes;
  const double target = scene.render.targetError;
  const uint32_t budget = LargestBatch(batches);
  const bool progress = options_.progress && rank_ == 0;
  int done = 0;
  double estimate = 0;
  size_t batch = 0;
  std::optional<TileGrid> tiles;  // error-target tiles that stop once converged (TileConvergence.h)
  if (target > 0 && scene.render.convergedTiles > 0) {
    tiles.emplace(fineW, fineH, scene.render.convergedTiles * level);
    tiles->version = uint64_t(++tiledFrames_) << 32;  // the renderer's kept items are per version
  }
  uint32_t first = target > 0 ? std::min<uint32_t>(budget, 8) : batches[0];
  if (hook) first = std::clamp<uint32_t>(hook->firstBatchPasses, 1, budget);
  double batchStart = StageClock::Now();
  for (uint32_t next = first; done < maxPasses;) {
    const uint32_t n = std::min<uint32_t>(next, uint32_t(maxPasses - done));
    FragmentBatch local;
    const double planBefore = report.generate.planSeconds;
    RunAgreed(comm_, [&] {
      if (opacityFailure) std::rethrow_exception(std::exchange(opacityFailure, nullptr));
      local = renderer_->RenderPasses(view, scene.render, scene.firstPass + uint32_t(done), n, report.generate,
                                      tiles ? &*tiles : nullptr);
      const double plan = report.generate.planSeconds - planBefore;  // stages are disjoint
      report.clock.Lap("generate+project");
      report.clock.Add("generate+project", -plan);
      report.clock.Add("plan", plan);
    });
    report.clock.Lap("wait");  // for the slower rank's particles (first batch: and its opacity rays)
    if (rays && done == 0) {  // after the first batch: the ranks' optical depths summed (UpdateOpacity)
      SumOpacity();
      compositor_->UseOpticalDepth(opacity_->depth.sum.data());
      report.clock.Lap("opacity");
    }
    compositor_->AddPasses(local);
    done += int(n);
    if (target > 0) {
      estimate = compositor_->EstimatedError();  // E ~ 1/sqrt(passes): aim straight at the target
      if (estimate <= target) break;
      const double needed = std::isfinite(estimate) ? done * (estimate / target) * (estimate / target) : 2.0 * done;
      next = uint32_t(std::clamp(needed - done, 1.0, double(budget)));
      if (tiles) {  // batches that end where the next tile stops, growing by at least half
        double tileNeeded = kMinTilePasses;
        if (done >= kMinTilePasses) MarkConvergedTiles(*compositor_, *tiles, target, done, comm_, tileNeeded);
        const double step = std::max(std::min(tileNeeded, needed) - done, 0.5 * done);
        next = uint32_t(std::clamp(step, 1.0, double(budget)));
      }
    } else if (++batch < batches.size()) {
      next = batches[batch];
    }
    report.clock.Lap("composite+average");
    Progress(progress, done, maxPasses);
    if (hook && done < maxPasses) {  // progressive: rank 0 sees the running average, may stop (BatchHook.h)
      const auto average = [&] {
        std::optional<AveragedImage> img = compositor_->Finish();
        if (img && level > 1) *img = AverageSubpixels(*img, level);
        if (img && rays) CorrectOpacity(*img, opacity_->depth, scene.background);
        return img;
      };
      const double now = StageClock::Now();
      const BatchDecision d = AskAfterBatch(*hook, average, compositor_->EstimatedError(), done, n, now - batchStart, comm_);
      batchStart = StageClock::Now();
      report.clock.Lap("progressive");
      if (d.stop) {
        report.cancelled = true;
        break;
      }
      next = target > 0 ? std::min(next, d.nextPasses) : std::min(d.nextPasses, budget);
    }
  }
  report.clock.Lap("composite+average");
  report.passes = done;
  if (tiles) report.tiles = tiles->Tiles(), report.tilesConverged = tiles->convergedCount;
  if (target > 0) {
    report.estimatedError = estimate;
  } else {  // summed over the ranks in FrameSummaryJson's collective, not one of its own
    report.varianceTerms = compositor_->LocalVarianceTerms();
    report.pixels = compositor_->Pixels();
  }
  report.image = compositor_->Finish();
  if (report.image && level > 1) *report.image = AverageSubpixels(*report.image, level);
  if (report.image && rays) CorrectOpacity(*report.image, opacity_->depth, scene.background);
  report.clock.Lap("gather");
  report.composite = compositor_->Stats();
  return report;
}

// Two collectives in all (min and max in one MPI_MAX; the stage seconds and the counts in one
// MPI_SUM), whatever the number of stages: each collective costs a frame about a millisecond on a
// loaded machine. A count travels as its two 32-bit halves in doubles, each sum exact below 2^21 ranks.
std::string FrameSummaryJson(RenderSession& session, const FrameReport& frame, const FrameSettings& settings,
                             const StageClock* setup, FrameTotals* totals) {
  MPI_Comm comm = session.Comm();
  int size;
  MPI_Comm_size(comm, &size);
  StageClock clock;
  if (setup) clock.stages = setup->stages;
  for (auto& [name, sec] : frame.clock.stages) clock.Add(name, sec);
  const CompositeStats& cs = frame.composite;
  clock.stages.emplace_back("composite", cs.compositeSeconds);
  clock.stages.emplace_back("average", cs.averageSeconds);
  const size_t n = clock.stages.size();
  const GenerateStats& gen = frame.generate;
  enum { kTets, kCulled, kDegenerate, kOutside, kCandidates, kChildrenCulled, kVisits, kSkipped, kParticles, kBytes, kCount };
  uint64_t total[kCount] = {CountTetrahedra(session.Mesh()), uint64_t(session.Cells().culledByTransferFunction),
                            uint64_t(session.Cells().degenerate), gen.cellsOutsideView, gen.candidates,
                            gen.childrenCulled, gen.visits, gen.visitsSkipped, gen.particles, cs.bytesSent};
  // max of v, max of -v; sum of v, counts, the variance terms
  std::vector<double> extremes(2 * n), sums(n + 2 * kCount + 4);
  const bool pending = frame.varianceTerms.has_value();
  if (pending) {
    const VarianceTerms& v = *frame.varianceTerms;
    std::copy_n(std::array<double, 4>{v.known, v.unpooled, v.squares, v.freedom}.begin(), 4, sums.end() - 4);
  }
  for (size_t i = 0; i < n; ++i) {
    extremes[i] = clock.stages[i].second;
    extremes[n + i] = -clock.stages[i].second;
    sums[i] = clock.stages[i].second;
  }
  for (size_t k = 0; k < kCount; ++k) {
    sums[n + 2 * k] = double(total[k] >> 32);
    sums[n + 2 * k + 1] = double(total[k] & 0xFFFFFFFFu);
  }
  MPI_Allreduce(MPI_IN_PLACE, extremes.data(), int(2 * n), MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, comm);
  for (size_t k = 0; k < kCount; ++k) total[k] = (uint64_t(sums[n + 2 * k]) << 32) + uint64_t(sums[n + 2 * k + 1]);
  const VarianceTerms summed{sums[sums.size() - 4], sums[sums.size() - 3], sums[sums.size() - 2], sums.back()};
  const double estimatedError = pending ? ErrorOfVarianceSum(summed.Total(), frame.pixels) : frame.estimatedError;
  if (totals) *totals = {total[kParticles], total[kCandidates], total[kVisits], estimatedError};
  nlohmann::json stages = nlohmann::json::object();
  for (size_t i = 0; i < n; ++i)
    stages[clock.stages[i].first] = {{"min", -extremes[n + i]}, {"mean", sums[i] / size}, {"max", extremes[i]}};
  const uint64_t cells = session.GlobalCells() + total[kTets] * ((uint64_t(1) << (3 * settings.render.subdivide)) - 1);
  nlohmann::json j = {
      {"ranks", size}, {"passes", frame.passes}, {"width", settings.width}, {"height", settings.height},
      {"device", session.DeviceName()}, {"kernel_binary_cached", session.KernelFromCache()},
      {"stages_seconds", stages}, {"cells", cells},
      {"cells_culled_transfer_function", total[kCulled]},
      {"cells_degenerate", total[kDegenerate]},
      {"cells_outside_view", total[kOutside]},
      {"candidates", total[kCandidates]}, {"subdivide", settings.render.subdivide},
      {"mesh_cells", session.GlobalCells()},
      {"subdivided_children_culled", total[kChildrenCulled]},
      {"cell_visits", total[kVisits]},
      {"cell_visits_skipped", total[kSkipped]},
      {"particles", total[kParticles]}, {"bytes_sent", total[kBytes]},
      {"predicted_candidates", frame.work.candidates}, {"work_budget", frame.work.budget},
      {"predicted_memory_bytes", frame.work.hostBytes},
      {"near_cells_refined", frame.work.nearParents}, {"near_children", frame.work.nearChildren},
      {"target_error", settings.render.targetError}, {"estimated_error", estimatedError},
      {"opacity", settings.render.RaysOpacity() ? "rays" : "passes"}};
  if (frame.work.particlesPredicted) {  // render.predict_particles (`pbvr render --timings` sets it)
    j["predicted_particles"] = frame.work.particles;
    j["predicted_particles_bounds"] = {frame.work.particlesLo, frame.work.particlesHi};
  }
  if (frame.tiles > 0) {
    j["tiles"] = frame.tiles;
    j["tiles_converged_early"] = frame.tilesConverged;
  }
  return j.dump();
}

}  // namespace pbvr
