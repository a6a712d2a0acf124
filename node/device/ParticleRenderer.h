// Host side of particle generation + projection: owns the device buffers of one partition and
// schedules GenerateProject over batches of passes. Output: one packed z-buffer per pass.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "node/model/CellSetup.h"
#include "node/device/ClDevice.h"
#include "common/HugePageBuffer.h"
#include "common/Image.h"
#include "node/device/DeviceMath.h"
#include "node/mesh/MeshPartition.h"
#include "node/scene/Scene.h"
#include "node/model/TransferFunction.h"
#include "node/device/WorkPlan.h"
#include "node/device/TileSkip.h"

namespace pbvr {

// What a view's plan predicts for one pass, before anything is rendered (the work budget's input).
struct WorkPrediction {
  double candidatesPerPass = 0;  // expected candidates (the generation work) per pass
  uint64_t planEntries = 0;      // work items, including those of the refined near cells
  uint64_t nearParents = 0, nearChildren = 0;  // cells refined near the eye, and their children
  double hostBytes = 0;          // the plan's and the near children's memory
  double nearBytes = 0;          // of which the near children's (mesh, cell tables, work items)
  double tileFilterBytes = 0;    // converged tiles: the items' tile boxes and the kept items
  // Expected particles per pass (ParticleExpectation.h) and sure bounds (hard core: lo 0, since the
  // clamp only removes particles).
  double particlesPerPass = 0, particlesLo = 0, particlesHi = 0;
  bool particlesPredicted = false;  // the three above were computed (RenderSpec::predictParticles)
  bool overflow = false;         // the plan or the refinement is past its cap (nothing stored)
};

struct GenerateStats {
  uint64_t candidates = 0;   // particles drawn before thinning / rejection attempts
  uint64_t particles = 0;    // particles written to a z-buffer
  uint64_t cellsOutsideView = 0;   // of the last plan (per frame, not per pass)
  uint64_t childrenCulled = 0;     // subdivided children culled by their own scalar range, summed over batches
  uint64_t visits = 0;             // plan entries visited, summed over batches
  uint64_t visitsSkipped = 0;      // of which found to have no candidate before loading the cell
  double planSeconds = 0;          // host seconds spent planning (PlanWork; 0 where the plan was kept)
};

class ParticleRenderer {
 public:
  // mesh, tf and cells must outlive the renderer and stay unchanged (CPU devices read them in place).
  // `emptyZbuffers` (CPU devices; ignored elsewhere): memory from EmptyHostZBuffers for the first
  // batches, which then neither first-touch fresh pages nor fill them.
  ParticleRenderer(ClDevice& cl, const MeshPartition& mesh, const TransferFunction& tf,
                   const CellSetup& cells, HugePageBuffer emptyZbuffers = {});
  // Z-buffer memory of at least `bytes`, every fragment empty: made ahead, while the mesh is read
  // (fresh pages are slow to touch in a VM).
  static HugePageBuffer EmptyHostZBuffers(size_t bytes);
  // One GenerateProject launch with no plan entries (every buffer a small one, nWork 0):
  // PoCL loads a kernel's compiled work-group function at its first launch, so a session does
  // this while the mesh is read rather than in its first frame. Never throws; false where the
  // device refused an argument or the launch.
  static bool WarmUp(const ClDevice& cl);
  // GenerateProject's arguments: kGenerateBuffers buffers, each named as the kernel's parameter and
  // in its order, then the GenerateParams by value (argument kGenerateBuffers).
  static constexpr cl_uint kGenerateBuffers = 25;
  // Bytes of the z-buffers held now (the next batch of at most this size allocates nothing).
  size_t ZBufferBytesHeld() const { return zbufBytes_; }
  struct BufferArg {
    const char* name;
    cl::Buffer ParticleRenderer::*buffer;
  };
  static const std::array<BufferArg, kGenerateBuffers> kGenerateBufferArgs;

  ~ParticleRenderer();
  // Renders passes [firstPass, firstPass + count): W * H * count fragments, pixel-major
  // (pass q of pixel i at [i * count + q]), row 0 = top; a slot holds a particle of this batch
  // where FragmentOfEpoch(f, batch.epoch) (common/Image.h), else none (empty, or left by one
  // of the 3 batches since the last fill); pixels outside the batch's [firstPixel, endPixel) got
  // none. The memory is the mapped device buffer (zero-copy on CPU devices), writable (the
  // compositor merges in place), valid until the next call.
  // `tiles` (error-target mode, may be null): work items whose cells lie only in its converged
  // tiles are not visited (TileSkip.h); their pixels' fragments are then incomplete, and unused.
  FragmentBatch RenderPasses(const device::ViewParams& view, const RenderSpec& spec, uint32_t firstPass,
                             uint32_t count, GenerateStats& stats, const TileGrid* tiles = nullptr);
  // Plans the view (kept for RenderPasses) and says what it predicts; the particles only where
  // spec.predictParticles asks (about half the plan's time: ParticleExpectation.h).
  WorkPrediction Predict(const device::ViewParams& view, const RenderSpec& spec);

 private:
  struct NearCells;  // cells near the eye refined for the planned view (NearRefinement.h)
  void LaunchNear(const RenderSpec& spec, uint32_t firstPass, uint32_t count, uint32_t epoch, GenerateStats& stats,
                  uint64_t& lo, uint64_t& hi);
  // `particles`: predict each cell's particles too (a plan that has them serves one that does not).
  void Plan(const device::ViewParams& view, CountMode mode, int subdivide, bool particles);
  void UseHostZbuffers(HugePageBuffer memory);
  // The launch's parameters: the mesh's and tables' (params_) with the batch's.
  device::GenerateParams BatchParams(const RenderSpec& spec, uint32_t firstPass, uint32_t count,
                                     uint32_t epoch) const;

  ClDevice& cl_;
  const MeshPartition& mesh_;
  const TransferFunction& tf_;
  std::unique_ptr<NearCells> near_;
  const CellSetup& cells_;
  device::ViewParams plannedView_{};
  int plannedMode_ = -1, plannedSubdivide_ = -1;
  bool plannedParticles_ = false;
  uint32_t workCount_ = 0;
  WorkPlan plan_;  // read in place by the kernel on CPU devices
  uint64_t outsideView_ = 0;
  cl::Buffer workCell_, workFirst_, workLast_, workWMax_;
  // Converged-tile filtering of plan_ (TileSkip.h): the tile boxes of plan_'s items (made at the
  // first filtered batch after a new plan), and the kept items for tiles version `keptVersion_`.
  std::vector<TileBox> tileBoxes_;
  bool tileBoxesValid_ = false;
  WorkPlan kept_;
  uint64_t keptVersion_ = UINT64_MAX;  // none
  cl::Buffer keptCell_, keptFirst_, keptLast_, keptWMax_;
  cl::Kernel kernel_;
  bool cpu_;  // CPU device: buffers alias host memory (mesh, cells, tables, plan, z-buffers)
  HugePageBuffer hostZbuf_;  // CPU devices: the z-buffers' memory (outlives zbuf_), in huge pages
  cl::Buffer points_, scalars_, offsets_, conn_, kinds_, globalIds_, majorant_, boundLine_, integral_, opaque_;
  cl::Buffer tauS_, tauV_, tauMax_, tauGrid_, colS_, colRGB_, colGrid_, view_, stats_, zbuf_;
  cl::Buffer colorScalars_;            // the colour field (ColourField.h); without one, scalars_ again
  std::vector<float> colRGBWithNan_;   // colour field: colRGB and NanColor after it (read in place)
  size_t zbufBytes_ = 0, statsBytes_ = 0;
  // The next batch's epoch (FragmentPack.h) if zbuf_ is not filled; PBVR_FRAGMENT_EPOCHS: it must be
  // (0 after a fill: every fragment empty).
  uint32_t nextEpoch_ = PBVR_FRAGMENT_EPOCHS;
  // Bytes emptied by the last fill: a larger batch (more passes) before the next fill would read
  // memory past them, left by older batches (of this frame or an earlier one) with any tag, so it
  // fills again first.
  size_t filledBytes_ = 0;
  // Every fragment of zbuf_ empty (EmptyHostZBuffers' memory, no batch yet): the next fill is skipped.
  bool zbufEmpty_ = false;
  static constexpr size_t kStatsPerGroup = 8;  // = PBVR_STATS_PER_GROUP: one 64-byte line
  void* mapped_ = nullptr;
  void Unmap();
  device::GenerateParams params_{};  // the fields fixed by mesh and tables (cellScalars, nTau .. colInvH)
};

}  // namespace pbvr
