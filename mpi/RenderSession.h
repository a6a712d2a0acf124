// The engine behind pbvr::Renderer: what a render keeps from frame to frame. This rank's
// partition and what the ranks agreed on about it, the per-cell scalar ranges, the transfer
// function's cell setup, the OpenCL device and renderer, and the compositor. A frame then costs
// its plan, particles, composite and average. Every method is collective over the communicator
// and raises the typed errors of pbvr/Error.hpp on every rank alike (RunAgreed).
#pragma once
#include <cmath>
#include <exception>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <mpi.h>

#include "common/HugePageBuffer.h"
#include "mpi/BatchHook.h"
#include "common/Image.h"
#include "compositor/Compositor.h"
#include "mpi/WorkBudget.h"
#include "node/device/ClDevice.h"
#include "node/device/ParticleRenderer.h"
#include "node/mesh/MeshPartition.h"
#include "node/mesh/StepReader.h"
#include "node/mesh/TimeSeries.h"
#include "node/model/CellRanges.h"
#include "node/model/CellSetup.h"
#include "node/opacity/ProjectedOpacity.h"
#include "node/model/TransferFunction.h"
#include "pbvr/Settings.hpp"

namespace pbvr {

// Wall seconds per stage on this rank, in pipeline order (a repeated stage adds up).
struct StageClock {
  std::vector<std::pair<std::string, double>> stages;
  double mark = Now();
  void Lap(const std::string& name);
  void Add(const std::string& name, double seconds);  // to the stage, appended if new
  double Seconds(const std::string& name) const;      // 0 for a stage not timed
  static double Now();
};

// Sum of v over the ranks of comm. Collective.
uint64_t SumOverRanks(uint64_t v, MPI_Comm comm);

struct SessionOptions {
  DeviceSelection device;
  std::string compositor = "reduce-scatter";  // or "reduce"
  double batchMemoryMB = 0;                   // for frames whose render.batchMemoryMB is 0
  bool progress = false;                      // passes done on stderr (rank 0)
  // The first frame, when known: its first batch's z-buffers are made while the mesh is read.
  std::optional<FrameSettings> firstFrame;
};

struct FrameReport {
  int passes = 0;             // rendered (fewer than asked when a target error was reached)
  double estimatedError = 0;  // eq. 17, 0-255 (where varianceTerms is set: made by FrameSummaryJson)
  // A frame without a target error: this rank's terms of the estimate's sum, which FrameSummaryJson
  // adds up in its own collective (Compositor::LocalVarianceTerms); empty where estimatedError is final.
  std::optional<VarianceTerms> varianceTerms;
  size_t pixels = 0;
  uint64_t tiles = 0, tilesConverged = 0;  // render.converged_tiles: tiles, and those that stopped early
  GenerateStats generate;
  FrameWork work;             // predicted before generating, agreed over the ranks
  CompositeStats composite;
  StageClock clock;           // this frame's stages on this rank
  std::optional<AveragedImage> image;  // rank 0
  bool cancelled = false;     // stopped by the batch hook
};

class RenderSession {
 public:
  RenderSession(MPI_Comm comm, SessionOptions options);
  ~RenderSession();

  // Reads `path`: a .pvtu by pieces across the ranks, a single file whole on every rank and cut
  // into ranges of equal estimated work for `balanceFor`.
  void ReadMesh(const std::string& path, const FieldRequest& field, const FrameSettings& balanceFor);
  // Reads time step `step` of a series (`label` names it in messages), as ReadMesh reads a file.
  // Where every rank held the last step's geometry (StepReader: same fingerprints, or the same
  // Exodus file), only the field was read, the partition is kept (a single file keeps its cut)
  // and only the field's setup is redone, as SetScalars; returns true then.
  bool ReadStep(const SeriesStep& step, const std::string& label, const FieldRequest& field,
                const FrameSettings& balanceFor);
  // This rank's partition (already converted); `name` names it in messages.
  void SetMesh(MeshPartition mesh, const std::string& name);
  // New scalars of the same partition (mesh.scalars' layout) and their range on this rank; or,
  // with `borrowed`, the caller's array of that layout, read in place until the next call.
  // (`scalars` in the field's own units: the session normalises them, node/model/LocalUnits.h.)
  void SetScalars(std::vector<double> scalars, std::array<double, 2> range, const float* borrowed = nullptr);
  // The frame's setup (transfer function, compositor) without rendering.
  void Prepare(const FrameSettings& frame);
  // With `hook`, progressively: the hook sees the running average between batches and may stop.
  FrameReport RenderFrame(const FrameSettings& frame, const BatchHook* hook = nullptr);

  // Stages of the mesh read and setup since the last TakeSetupClock (read, setup).
  StageClock TakeSetupClock();
  bool HasMesh() const { return hasMesh_; }
  const MeshPartition& Mesh() const { return mesh_; }
  const CellSetup& Cells() const { return cells_; }
  uint64_t GlobalCells() const { return globalCells_; }
  const std::array<double, 6>& Bounds() const { return bounds_; }
  const std::array<double, 2>& ScalarRange() const { return scalarRange_; }
  std::string DeviceName();
  bool KernelFromCache();
  MPI_Comm Comm() const { return comm_; }

 private:
  struct DeviceStart {
    ClDevice cl;
    HugePageBuffer emptyZbuffers;
  };
  void AwaitDevice();
  void AfterMesh(const std::string& name);
  void SetTransferFunction(const FrameSettings& frame);
  void SetCompositor(const FrameSettings& frame);
  void UpdateOpacity(const device::ViewParams& view, const FrameSettings& scene, std::exception_ptr& failure);
  void SumOpacity();
  int OpacityThreads() const;
  // This rank's bytes of the frame's buffers that the session allocates (WorkBudget.h's FrameBuffer).
  FrameMemory SessionFrameMemory(const FrameSettings& frame, const std::vector<uint32_t>& batches) const;
  FrameSettings WithSessionDefaults(const FrameSettings& frame) const;

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  int nodeRanks_ = 1;  // ranks of comm_ on this rank's node (shared memory), which share its cores
  SessionOptions options_;
  bool hasMesh_ = false;
  std::string meshName_;
  MeshPartition mesh_;
  std::array<double, 6> bounds_{};
  std::array<double, 2> scalarRange_{};
  std::optional<std::array<double, 2>> colourRange_;  // the colour field's, when the mesh has one
  uint64_t globalCells_ = 0;
  CellRanges ranges_;
  std::optional<TransferFunctionSpec> tfSpec_;
  bool withIntegral_ = false;
  std::optional<TransferFunction> tf_;
  uint64_t tfVersion_ = 0;     // counts the transfer functions (and fields) tf_ was made for
  // render.opacity "rays": the last view's summed optical depth (every rank: its tile's error estimate needs it).
  struct OpacityCache {
    device::ViewParams view;
    uint64_t tfVersion;
    int rays;
    OpticalDepthImage depth;
  };
  std::optional<OpacityCache> opacity_;       // the frame's: every rank's optical depths summed
  std::optional<OpacityCache> localOpacity_;  // this rank's, until SumOpacity
  CellSetup cells_;
  // The caller's own context and device, retained here before the device start (a thread) does.
  cl::Context callerContext_;
  cl::Device callerDevice_;
  std::future<DeviceStart> deviceStart_;
  std::optional<ClDevice> cl_;
  bool deviceAgreed_ = false;  // every rank's device started (agreed once; later queries are local)
  std::optional<ParticleRenderer> renderer_;
  HugePageBuffer emptyZbuffers_;  // made during the read, for the first renderer (CPU devices)
  std::unique_ptr<Compositor> compositor_;
  std::array<double, 5> compositorShape_{};  // fine width, height, background of compositor_
  StageClock setupClock_;
  StepReader steps_;                              // the last time step's geometry (ReadStep)
  std::pair<int64_t, int64_t> stepRange_{0, 0};  // a single-file step's cut on this rank
  uint64_t tiledFrames_ = 0;  // frames with converged tiles so far (their TileGrid versions)
};

// The --timings JSON of one frame: per-stage seconds (min/mean/max over ranks; `setup`'s stages, if
// given, first), particles, cells, culled cells, bytes sent. Collective; the same on every rank.
// `totals` (may be null): the frame's particles, candidates and cell visits over all ranks.
struct FrameTotals {
  uint64_t particles = 0, candidates = 0, visits = 0;
  double estimatedError = 0;  // the frame's (FrameReport::varianceTerms)
};
std::string FrameSummaryJson(RenderSession& session, const FrameReport& frame, const FrameSettings& settings,
                             const StageClock* setup, FrameTotals* totals = nullptr);

}  // namespace pbvr
