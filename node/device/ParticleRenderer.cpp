#include "node/device/ParticleRenderer.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "node/device/GenerateParamsLayout.h"
#include "node/device/NearRefinement.h"
#include "pbvr/Error.hpp"

namespace pbvr {
static_assert(kMaxSubdivide == PBVR_MAX_SUBDIVIDE);
static_assert(int(CountMode::kPoisson) == PBVR_COUNT_POISSON && int(CountMode::kRounding) == PBVR_COUNT_ROUNDING);
namespace {

// zeroCopy (CPU devices): the kernel reads the host vector in place (it must outlive the buffer);
// otherwise the data are copied to the device.
template <typename T>
cl::Buffer ReadOnly(cl::Context& ctx, const T* v, size_t count, bool zeroCopy) {
  static const T kDummy{};
  const void* data = count == 0 ? &kDummy : v;   // zero-size buffers are invalid in OpenCL
  size_t bytes = count == 0 ? sizeof(T) : count * sizeof(T);
  return cl::Buffer(ctx, CL_MEM_READ_ONLY | (zeroCopy ? CL_MEM_USE_HOST_PTR : CL_MEM_COPY_HOST_PTR), bytes,
                    const_cast<void*>(data));
}

template <typename T>
cl::Buffer ReadOnly(cl::Context& ctx, const std::vector<T>& v, bool zeroCopy) {
  return ReadOnly(ctx, v.data(), v.size(), zeroCopy);
}

// GenerateParams::edgeSlots: the stratified grid slots of the batch's passes in its first block
// and, when it ends inside another block, in its last; blocks in between are whole.
void SetEdgeBlockSlots(uint32_t firstPass, uint32_t count, device::GenerateParams& p) {
  const uint32_t B = PBVR_PASS_BLOCK, end = firstPass + count, first = firstPass / B * B, last = (end - 1) / B * B;
  p.edgeSlots[0] = device::PassSlotMask(int(firstPass - first), int(std::min(end - first, B)));
  p.edgeSlots[1] = device::PassSlotMask(0, int(end - last));
}

// Every fragment of the z-buffers empty.
void FillEmpty(void* zbuffers, size_t bytes) {
  std::fill_n(static_cast<uint64_t*>(zbuffers), bytes / sizeof(uint64_t), uint64_t(PBVR_EMPTY_FRAGMENT));
}

}  // namespace

// The refined cells' own partition, cell setup, plan and buffers; the tables, view and z-buffers are
// the renderer's.
struct ParticleRenderer::NearCells {
  NearRefinement refinement;
  CellSetup cells;
  WorkPlan plan;
  cl::Buffer points, scalars, offsets, conn, kinds, globalIds, majorant, boundLine, integral, opaque;
  cl::Buffer workCell, workFirst, workLast, workWMax, stats;
  size_t statsBytes = 0;
  // The near buffer standing in for kernel argument `name`, or null where the renderer's serves.
  const cl::Buffer* Arg(const std::string& name) const {
    static const char* const kNames[] = {"points", "scalars", "offsets", "conn", "kinds", "globalIds", "workCell",
                                         "workFirst", "workLast", "workWMax", "majorant", "boundLine",
                                         "tauIntegral", "opaqueRange", "stats"};
    const cl::Buffer* const kBuffers[] = {&points, &scalars, &offsets, &conn, &kinds, &globalIds, &workCell,
                                          &workFirst, &workLast, &workWMax, &majorant, &boundLine, &integral, &opaque,
                                          &stats};
    for (size_t i = 0; i < std::size(kNames); ++i)
      if (name == kNames[i]) return kBuffers[i];
    return nullptr;
  }
};

ParticleRenderer::ParticleRenderer(ClDevice& cl, const MeshPartition& mesh, const TransferFunction& tf,
                                   const CellSetup& cells, HugePageBuffer emptyZbuffers)
    : cl_(cl), mesh_(mesh), tf_(tf), cells_(cells),
      kernel_(mesh.HasColorField() ? ColourFieldProgram(cl, mesh.colorCellScalars) : cl.program, "GenerateProject"),
      cpu_((cl.device.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_CPU) != 0) {
  auto& ctx = cl_.context;
  points_ = ReadOnly(ctx, mesh.points, cpu_);
  scalars_ = ReadOnly(ctx, mesh.Scalars(), mesh.ScalarCount(), cpu_);
  offsets_ = ReadOnly(ctx, mesh.offsets, cpu_);
  conn_ = ReadOnly(ctx, mesh.connectivity, cpu_);
  kinds_ = ReadOnly(ctx, mesh.kinds, cpu_);
  globalIds_ = ReadOnly(ctx, mesh.globalCellIds, cpu_);
  majorant_ = ReadOnly(ctx, cells.majorant, cpu_);
  boundLine_ = ReadOnly(ctx, cells.boundLine, cpu_);
  integral_ = ReadOnly(ctx, cells.tauIntegral.empty() ? cells.majorant : cells.tauIntegral, cpu_);
  opaque_ = ReadOnly(ctx, cells.opaqueRange, cpu_);
  const TransferTables& t = tf.Tables();
  tauS_ = ReadOnly(ctx, t.tauS, cpu_);
  tauV_ = ReadOnly(ctx, t.tauV, cpu_);
  tauMax_ = ReadOnly(ctx, t.tauMaxSparse, cpu_);
  colS_ = ReadOnly(ctx, t.colS, cpu_);
  if (mesh.HasColorField()) {
    colorScalars_ = ReadOnly(ctx, mesh.colorScalars, cpu_);
    colRGBWithNan_ = t.colRGB;
    for (double c : tf.NanColour()) colRGBWithNan_.push_back(static_cast<float>(c));
    colRGB_ = ReadOnly(ctx, colRGBWithNan_, cpu_);
  } else {
    colorScalars_ = scalars_;
    colRGB_ = ReadOnly(ctx, t.colRGB, cpu_);
  }
  tauGrid_ = ReadOnly(ctx, t.tauGrid.cells, cpu_);
  colGrid_ = ReadOnly(ctx, t.colGrid.cells, cpu_);
  params_.cellScalars = mesh.cellScalars ? 1 : 0;
  params_.nTau = static_cast<int32_t>(t.tauS.size());
  params_.tauCells = static_cast<int32_t>(t.tauGrid.cells.size());
  params_.tauLo = t.tauGrid.lo;
  params_.tauInvH = t.tauGrid.invH;
  params_.nCol = static_cast<int32_t>(t.colS.size());
  params_.colCells = static_cast<int32_t>(t.colGrid.cells.size());
  params_.colLo = t.colGrid.lo;
  params_.colInvH = t.colGrid.invH;
  view_ = cl::Buffer(ctx, CL_MEM_READ_ONLY, sizeof(device::ViewParams));
  if (cpu_ && emptyZbuffers.size() > 0) {
    UseHostZbuffers(std::move(emptyZbuffers));
    zbufEmpty_ = true;  // the first batch's fill is already done
  }
}

// CPU devices: z-buffers in `memory` (zero-copy, few TLB misses), the old ones released first.
void ParticleRenderer::UseHostZbuffers(HugePageBuffer memory) {
  zbuf_ = cl::Buffer();
  hostZbuf_ = std::move(memory);
  zbufBytes_ = hostZbuf_.size();
  zbuf_ = cl::Buffer(cl_.context, CL_MEM_READ_WRITE | CL_MEM_USE_HOST_PTR, zbufBytes_, hostZbuf_.data());
}

bool ParticleRenderer::WarmUp(const ClDevice& cl) {
  try {
    cl::Kernel kernel(cl.program, "GenerateProject");
    // Every buffer one dummy (big enough for the __constant ViewParams); nWork = 0: every work item
    // returns before it reads one.
    cl::Buffer dummy(cl.context, CL_MEM_READ_WRITE, sizeof(device::ViewParams));
    for (cl_uint a = 0; a < kGenerateBuffers; ++a) kernel.setArg(a, dummy);
    kernel.setArg(kGenerateBuffers, device::GenerateParams{});
    cl.queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(kWorkGroupSize), cl::NDRange(kWorkGroupSize));
    cl.queue.finish();
    return true;
  } catch (const cl::Error&) {
    // Only a head start: a device that fails here fails the first frame with its DeviceError.
    return false;
  }
}

HugePageBuffer ParticleRenderer::EmptyHostZBuffers(size_t bytes) {
  HugePageBuffer memory(bytes);
  FillEmpty(memory.data(), memory.size());
  return memory;
}

const std::array<ParticleRenderer::BufferArg, ParticleRenderer::kGenerateBuffers>
    ParticleRenderer::kGenerateBufferArgs = {{
        {"points", &ParticleRenderer::points_},
        {"scalars", &ParticleRenderer::scalars_},
        {"offsets", &ParticleRenderer::offsets_},
        {"conn", &ParticleRenderer::conn_},
        {"kinds", &ParticleRenderer::kinds_},
        {"globalIds", &ParticleRenderer::globalIds_},
        {"workCell", &ParticleRenderer::workCell_},
        {"workFirst", &ParticleRenderer::workFirst_},
        {"workLast", &ParticleRenderer::workLast_},
        {"workWMax", &ParticleRenderer::workWMax_},
        {"majorant", &ParticleRenderer::majorant_},
        {"boundLine", &ParticleRenderer::boundLine_},
        {"tauIntegral", &ParticleRenderer::integral_},
        {"opaqueRange", &ParticleRenderer::opaque_},
        {"tauS", &ParticleRenderer::tauS_},
        {"tauV", &ParticleRenderer::tauV_},
        {"tauMax", &ParticleRenderer::tauMax_},
        {"tauGrid", &ParticleRenderer::tauGrid_},
        {"colS", &ParticleRenderer::colS_},
        {"colRGB", &ParticleRenderer::colRGB_},
        {"colGrid", &ParticleRenderer::colGrid_},
        {"vp", &ParticleRenderer::view_},
        {"zbuf", &ParticleRenderer::zbuf_},
        {"stats", &ParticleRenderer::stats_},
        {"colorScalars", &ParticleRenderer::colorScalars_},
    }};

device::GenerateParams ParticleRenderer::BatchParams(const RenderSpec& spec, uint32_t firstPass, uint32_t count,
                                                     uint32_t epoch) const {
  device::GenerateParams p = params_;
  SetEdgeBlockSlots(firstPass, count, p);
  p.nWork = workCount_;
  p.seed = spec.seed;
  p.firstPass = firstPass;
  p.passCount = count;
  p.epoch = epoch;
  p.countMode = static_cast<int32_t>(spec.count);
  p.stratified = spec.passSampling == PassSampling::kStratified ? 1 : 0;
  p.hardCore = spec.hardCore ? 1 : 0;
  p.subdivide = spec.subdivide;
  return p;
}

void ParticleRenderer::Plan(const device::ViewParams& view, CountMode mode, int subdivide, bool particles) {
  if (plannedMode_ == int(mode) && plannedSubdivide_ == subdivide && (plannedParticles_ || !particles) &&
      std::memcmp(&plannedView_, &view, sizeof view) == 0)
    return;
  const TransferFunction* predictWith = particles ? &tf_ : nullptr;
  workCell_ = workFirst_ = workLast_ = workWMax_ = cl::Buffer();  // before the plan they may point into goes
  near_.reset();
  // Cells near the eye refined for this view (Poisson counts, no subdivision, no colour field,
  // whose values the children do not carry: NearRefinement.h).
  if (mode == CountMode::kPoisson && subdivide == 0 && !mesh_.HasColorField()) {
    auto near = std::make_unique<NearCells>();
    near->refinement = RefineNearCells(mesh_, cells_, view);
    const NearRefinement& r = near->refinement;
    if (r.parents > 0 || r.dropped > 0 || r.overflow) near_ = std::move(near);
  }
  const bool refined = near_ && (near_->refinement.parents > 0 || near_->refinement.dropped > 0);
  plan_ = PlanWork(mesh_, cells_, view, mode, subdivide, refined ? &near_->refinement.refined : nullptr, predictWith);
  if (refined) {
    plan_.cellsOutsideView += near_->refinement.dropped;
    NearCells& n = *near_;
    const MeshPartition& m = n.refinement.mesh;
    n.cells = PrepareCells(m, tf_, false);
    n.plan = PlanWork(m, n.cells, view, mode, 0, nullptr, predictWith);
    auto& ctx = cl_.context;
    n.points = ReadOnly(ctx, m.points, cpu_);
    n.scalars = ReadOnly(ctx, m.scalars, cpu_);
    n.offsets = ReadOnly(ctx, m.offsets, cpu_);
    n.conn = ReadOnly(ctx, m.connectivity, cpu_);
    n.kinds = ReadOnly(ctx, m.kinds, cpu_);
    n.globalIds = ReadOnly(ctx, m.globalCellIds, cpu_);
    n.majorant = ReadOnly(ctx, n.cells.majorant, cpu_);
    n.boundLine = ReadOnly(ctx, n.cells.boundLine, cpu_);
    n.integral = ReadOnly(ctx, n.cells.majorant, cpu_);  // read only by eq. 9 rounding, never refined
    n.opaque = ReadOnly(ctx, n.cells.opaqueRange, cpu_);
    n.workCell = ReadOnly(ctx, n.plan.cell, cpu_);
    n.workFirst = ReadOnly(ctx, n.plan.first, cpu_);
    n.workLast = ReadOnly(ctx, n.plan.last, cpu_);
    n.workWMax = ReadOnly(ctx, n.plan.wMax, cpu_);
  }
  workCount_ = uint32_t(plan_.cell.size());
  outsideView_ = plan_.cellsOutsideView;
  workCell_ = ReadOnly(cl_.context, plan_.cell, cpu_);
  workFirst_ = ReadOnly(cl_.context, plan_.first, cpu_);
  workLast_ = ReadOnly(cl_.context, plan_.last, cpu_);
  workWMax_ = ReadOnly(cl_.context, plan_.wMax, cpu_);
  tileBoxesValid_ = false;
  keptVersion_ = UINT64_MAX;
  plannedView_ = view;
  plannedMode_ = int(mode);
  plannedSubdivide_ = subdivide;
  plannedParticles_ = particles;
}

WorkPrediction ParticleRenderer::Predict(const device::ViewParams& view, const RenderSpec& spec) {
  Plan(view, spec.count, spec.subdivide, spec.predictParticles);
  WorkPrediction w;
  w.particlesPredicted = spec.predictParticles;  // reported only where asked, even where a kept plan has them
  w.candidatesPerPass = plan_.expectedCandidatesPerPass;
  w.planEntries = plan_.entriesNeeded;
  w.overflow = plan_.overflow;
  const double itemBytes = 3 * sizeof(uint32_t) + sizeof(float);
  w.hostBytes = double(plan_.entriesNeeded) * itemBytes;
  if (spec.targetError > 0 && spec.convergedTiles > 0)
    w.tileFilterBytes = double(plan_.entriesNeeded) * (sizeof(TileBox) + itemBytes);
  w.particlesPerPass = plan_.expectedParticlesPerPass;
  w.particlesLo = plan_.particlesPerPassLo;
  w.particlesHi = plan_.particlesPerPassHi;
  if (near_) {
    const NearCells& n = *near_;
    w.overflow = w.overflow || n.refinement.overflow || n.plan.overflow;
    w.nearParents = n.refinement.parents;
    w.nearChildren = uint64_t(n.refinement.mesh.CellCount());
    w.candidatesPerPass += n.plan.expectedCandidatesPerPass;
    w.particlesPerPass += n.plan.expectedParticlesPerPass;
    w.particlesLo += n.plan.particlesPerPassLo;
    w.particlesHi += n.plan.particlesPerPassHi;
    w.planEntries += n.plan.entriesNeeded;
    const MeshPartition& m = n.refinement.mesh;
    // The children's mesh (points, field, connectivity, offsets, kinds, global ids), their cell
    // tables (ranges, majorant, bound line, tau~ integral and centroid, opaque flag, visible list) and items.
    w.nearBytes = double(n.plan.entriesNeeded) * itemBytes +
                  double(m.points.size() + m.scalars.size()) * sizeof(float) +
                  double(m.connectivity.size()) * sizeof(int32_t) + double(m.offsets.size()) * sizeof(int64_t) +
                  double(m.CellCount()) * (1 + sizeof(uint64_t) + 2 * sizeof(float) +  // kind, id, range
                                           7 * sizeof(float) + 1 + sizeof(uint32_t) + 1);  // tables, state
    w.hostBytes += w.nearBytes;
  }
  if (spec.hardCore) w.particlesLo = 0;
  return w;
}

// The refined near cells' launch, into the same z-buffers and batch as the renderer's own.
void ParticleRenderer::LaunchNear(const RenderSpec& spec, uint32_t firstPass, uint32_t count, uint32_t epoch,
                                  GenerateStats& stats, uint64_t& lo, uint64_t& hi) {
  if (!near_ || near_->plan.cell.empty()) return;
  NearCells& n = *near_;
  auto& q = cl_.queue;
  const uint32_t entries = uint32_t(n.plan.cell.size());
  const size_t workItems = RoundUpToGroup((entries + cl_.itemsPerWorkItem - 1) / cl_.itemsPerWorkItem);
  const size_t groups = workItems / kWorkGroupSize;
  const size_t statBytes = groups * kStatsPerGroup * sizeof(uint64_t);
  if (statBytes > n.statsBytes) {
    n.stats = cl::Buffer(cl_.context, CL_MEM_READ_WRITE, statBytes);
    n.statsBytes = statBytes;
  }
  q.enqueueFillBuffer(n.stats, static_cast<cl_ulong>(0), 0, statBytes);
  for (cl_uint a = 0; a < kGenerateBuffers; ++a) {
    const cl::Buffer* own = n.Arg(kGenerateBufferArgs[a].name);
    kernel_.setArg(a, own ? *own : this->*kGenerateBufferArgs[a].buffer);
  }
  device::GenerateParams p = BatchParams(spec, firstPass, count, epoch);
  p.nWork = entries;
  kernel_.setArg(kGenerateBuffers, p);
  q.enqueueNDRangeKernel(kernel_, cl::NullRange, cl::NDRange(workItems), cl::NDRange(kWorkGroupSize));
  std::vector<uint64_t> s(groups * kStatsPerGroup);
  q.enqueueReadBuffer(n.stats, CL_TRUE, 0, statBytes, s.data());
  for (size_t g = 0; g < groups; ++g) {
    const uint64_t* line = &s[g * kStatsPerGroup];
    stats.candidates += line[0];
    stats.particles += line[1];
    stats.visitsSkipped += line[5];
    if (line[1] == 0) continue;
    lo = std::min<uint64_t>(lo, 0xFFFFFFFFu - line[3]);
    hi = std::max<uint64_t>(hi, line[4] + 1);
  }
  stats.visits += entries;
}

ParticleRenderer::~ParticleRenderer() { Unmap(); }

void ParticleRenderer::Unmap() {
  if (!mapped_) return;
  cl_.queue.enqueueUnmapMemObject(zbuf_, mapped_);
  cl_.queue.finish();
  mapped_ = nullptr;
}

FragmentBatch ParticleRenderer::RenderPasses(const device::ViewParams& view, const RenderSpec& spec,
                                             uint32_t firstPass, uint32_t count, GenerateStats& stats,
                                             const TileGrid* tiles) {
  Unmap();
  const size_t pixels = static_cast<size_t>(view.width) * view.height;
  const size_t bytes = pixels * count * sizeof(uint64_t);
  if (bytes > zbufBytes_) {
    if (cpu_) {
      UseHostZbuffers(HugePageBuffer(bytes));
    } else {
      zbuf_ = cl::Buffer(cl_.context, CL_MEM_READ_WRITE | CL_MEM_ALLOC_HOST_PTR, bytes);
      zbufBytes_ = bytes;
    }
    zbufEmpty_ = false;
    nextEpoch_ = PBVR_FRAGMENT_EPOCHS;
  }
  const auto planStart = std::chrono::steady_clock::now();
  Plan(view, spec.count, spec.subdivide, spec.predictParticles);
  if (plan_.overflow || (near_ && (near_->refinement.overflow || near_->plan.overflow)))
    throw UsageError("work plan: the view needs more than " + std::to_string(kMaxPlanEntries) +
                     " work items or near-eye children (move the camera away from the cells)");
  const bool skipTiles = tiles && tiles->convergedCount > 0 && workCount_ > 0;
  if (skipTiles && keptVersion_ != tiles->version) {
    if (!tileBoxesValid_) tileBoxes_ = TileBoxesOf(plan_, mesh_, view, *tiles);
    tileBoxesValid_ = true;
    keptCell_ = keptFirst_ = keptLast_ = keptWMax_ = cl::Buffer();
    kept_ = KeepUnconvergedItems(plan_, tileBoxes_, *tiles);
    if (!kept_.cell.empty()) {
      keptCell_ = ReadOnly(cl_.context, kept_.cell, cpu_);
      keptFirst_ = ReadOnly(cl_.context, kept_.first, cpu_);
      keptLast_ = ReadOnly(cl_.context, kept_.last, cpu_);
      keptWMax_ = ReadOnly(cl_.context, kept_.wMax, cpu_);
    }
    keptVersion_ = tiles->version;
  }
  const uint32_t items = skipTiles ? uint32_t(kept_.cell.size()) : workCount_;
  stats.planSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - planStart).count();
  auto& q = cl_.queue;
  q.enqueueWriteBuffer(view_, CL_FALSE, 0, sizeof view, &view);
  // Emptied once in PBVR_FRAGMENT_EPOCHS batches; the batches between tag their fragments past the
  // older ones (FragmentPack.h), which costs less than a fill per batch. CPU devices: the host
  // fills its own memory (the queue is idle after Unmap), faster than PoCL's pattern fill. Which
  // batches fill, hence each batch's epoch, depends only on the batches' sizes, never on the
  // memory's size or on a pre-emptied buffer: every rank's batch of the same passes has the same
  // epoch (common/Image.h), whatever device each rank has.
  if (nextEpoch_ >= PBVR_FRAGMENT_EPOCHS || bytes > filledBytes_) {
    if (zbufEmpty_) {}  // already empty
    else if (cpu_) FillEmpty(hostZbuf_.data(), bytes);
    else q.enqueueFillBuffer(zbuf_, static_cast<cl_ulong>(PBVR_EMPTY_FRAGMENT), 0, bytes);
    nextEpoch_ = 0;
    filledBytes_ = bytes;
  }
  zbufEmpty_ = false;
  const uint32_t epoch = nextEpoch_++;
  // Counters: one cache line per work group (no contention between the threads running groups).
  const size_t workItems = RoundUpToGroup((std::max<uint32_t>(items, 1) + cl_.itemsPerWorkItem - 1) /
                                           cl_.itemsPerWorkItem);
  const size_t groups = workItems / kWorkGroupSize;
  const size_t statBytes = groups * kStatsPerGroup * sizeof(uint64_t);
  if (statBytes > statsBytes_) {
    stats_ = cl::Buffer(cl_.context, CL_MEM_READ_WRITE, statBytes);
    statsBytes_ = statBytes;
  }
  q.enqueueFillBuffer(stats_, static_cast<cl_ulong>(0), 0, statBytes);
  if (items > 0) {
    for (cl_uint a = 0; a < kGenerateBuffers; ++a) {
      cl::Buffer ParticleRenderer::*b = kGenerateBufferArgs[a].buffer;
      if (skipTiles)  // the kept items instead of the plan's
        b = b == &ParticleRenderer::workCell_    ? &ParticleRenderer::keptCell_
            : b == &ParticleRenderer::workFirst_ ? &ParticleRenderer::keptFirst_
            : b == &ParticleRenderer::workLast_  ? &ParticleRenderer::keptLast_
            : b == &ParticleRenderer::workWMax_  ? &ParticleRenderer::keptWMax_
                                                 : b;
      kernel_.setArg(a, this->*b);
    }
    device::GenerateParams params = BatchParams(spec, firstPass, count, epoch);
    params.nWork = items;
    kernel_.setArg(kGenerateBuffers, params);
    q.enqueueNDRangeKernel(kernel_, cl::NullRange, cl::NDRange(workItems), cl::NDRange(kWorkGroupSize));
  }
  std::vector<uint64_t> s(groups * kStatsPerGroup);
  q.enqueueReadBuffer(stats_, CL_FALSE, 0, statBytes, s.data());
  uint64_t lo = pixels, hi = 0;  // the kernel stores 2^32 - 1 - the lowest pixel index, and the highest
  LaunchNear(spec, firstPass, count, epoch, stats, lo, hi);
  mapped_ = q.enqueueMapBuffer(zbuf_, CL_TRUE, CL_MAP_READ | CL_MAP_WRITE, 0, bytes);  // merged in place
  FragmentBatch batch{int(view.width), int(view.height), int(count), static_cast<uint64_t*>(mapped_)};
  batch.epoch = epoch;
  for (size_t g = 0; g < groups; ++g) {
    const uint64_t* line = &s[g * kStatsPerGroup];
    stats.candidates += line[0];
    stats.particles += line[1];
    stats.childrenCulled += line[2];
    stats.visitsSkipped += line[5];
    if (line[1] == 0) continue;
    lo = std::min<uint64_t>(lo, 0xFFFFFFFFu - line[3]);
    hi = std::max<uint64_t>(hi, line[4] + 1);
  }
  batch.firstPixel = lo < hi ? size_t(lo) : 0;
  batch.endPixel = lo < hi ? size_t(hi) : 0;
  stats.cellsOutsideView = outsideView_;
  stats.visits += items;
  return batch;
}

}  // namespace pbvr
