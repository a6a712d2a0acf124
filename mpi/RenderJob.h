// One render, end to end on this rank: partition -> cell setup -> particles per pass batch ->
// composite -> average -> file (rank 0). Collective over the communicator.
#pragma once
#include <optional>
#include <string>

#include <mpi.h>
#include <nlohmann/json.hpp>

#include "node/MeshPartition.h"
#include "mpi/RenderSession.h"
#include "node/Scene.h"

namespace pbvr {

struct RenderOptions {
  std::string output;           // image path (.png .exr .tif)
  std::string timingsPath;      // optional JSON of stage times
  uint32_t firstPass = 0;
  bool progress = false;
  std::string compositor = "reduce-scatter";  // or "reduce" (naive reduce to rank 0)
};

// Renders `scene`; `mesh` is the already-read partition (nullopt: read scene.meshPath).
void RunRender(const Scene& scene, std::optional<MeshPartition> mesh, const RenderOptions& options,
               MPI_Comm comm);

// The --timings JSON of one frame: per-stage seconds (min/mean/max over ranks; `setup`'s stages, if
// given, first), particles, cells, culled cells, bytes sent. Collective; the same on every rank.
nlohmann::json FrameSummary(const RenderSession& session, const FrameReport& frame, const Scene& scene,
                            const StageClock* setup, MPI_Comm comm);

}  // namespace pbvr
