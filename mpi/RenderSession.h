// What a render keeps from frame to frame (the request loop): this rank's partition and what the
// ranks agreed on, the per-cell scalar ranges, the transfer function's cell setup, the OpenCL device
// and renderer, and the compositor. A frame then costs its plan, particles, composite and write.
// Every method is collective over the communicator.
#pragma once
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <mpi.h>

#include "compositor/Compositor.h"
#include "node/CellRanges.h"
#include "node/CellSetup.h"
#include "node/ClDevice.h"
#include "node/MeshPartition.h"
#include "node/ParticleRenderer.h"
#include "node/Scene.h"
#include "node/TransferFunction.h"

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

struct FrameRequest {
  Scene scene;             // same mesh, field and image size as the session's
  std::string output;      // image path (.png .exr .tif)
  uint32_t firstPass = 0;
  bool progress = false;   // passes done on stderr (rank 0)
};

struct FrameReport {
  int passes = 0;            // rendered (fewer than asked when a target error was reached)
  double estimatedError = 0; // eq. 17, 0-255
  GenerateStats generate;
  CompositeStats composite;
  StageClock clock;          // this frame's stages on this rank
};

class RenderSession {
 public:
  // Reads the partition (or keeps this rank's range of `mesh`) and sets up `scene`'s transfer function.
  RenderSession(const Scene& scene, std::optional<MeshPartition> mesh, const std::string& compositor,
                MPI_Comm comm);
  ~RenderSession();
  FrameReport RenderFrame(const FrameRequest& request);

  const StageClock& SetupClock() const { return setupClock_; }  // read, setup
  const MeshPartition& Mesh() const { return mesh_; }
  const CellSetup& Cells() const { return cells_; }
  uint64_t GlobalCells() const { return globalCells_; }
  const std::string& DeviceName() const { return cl_->description; }
  bool KernelFromCache() const { return cl_->programFromCache; }

 private:
  void SetTransferFunction(const Scene& scene);

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  Scene scene_;  // the scene the session was opened with (mesh, field, image size)
  MeshPartition mesh_;
  std::array<double, 6> bounds_{};
  std::array<double, 2> scalarRange_{};
  uint64_t globalCells_ = 0;
  CellRanges ranges_;
  std::optional<TransferFunctionSpec> tfSpec_;
  bool withIntegral_ = false;
  std::optional<TransferFunction> tf_;
  CellSetup cells_;
  std::optional<ClDevice> cl_;
  std::optional<ParticleRenderer> renderer_;
  HugePageBuffer emptyZbuffers_;  // made during the read, for the first renderer (CPU devices)
  std::unique_ptr<Compositor> compositor_;
  StageClock setupClock_;
};

}  // namespace pbvr
