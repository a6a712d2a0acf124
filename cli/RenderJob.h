// `pbvr render` and `pbvr demo`: one frame through the library (pbvr::Renderer), written by rank 0,
// plus the --timings JSON. Collective over the communicator.
#pragma once
#include <string>
#include <vector>

#include <mpi.h>
#include <nlohmann/json.hpp>

#include "node/scene/Scene.h"
#include "pbvr/pbvr.hpp"

namespace pbvr {

struct RenderOptions {
  std::string output;           // image path (.png .exr .tif)
  std::string timingsPath;      // optional JSON of stage times
  uint32_t firstPass = 0;
  bool progress = false;
  std::string compositor = "reduce-scatter";  // or "reduce" (naive reduce to rank 0)
  std::vector<std::string> inputs;  // the files the job reads (SceneInputFiles): no output may be one
};

// Renders `scene` from its mesh file.
void RunRender(const Scene& scene, const RenderOptions& options, MPI_Comm comm);
// Renders the built-in demo scene (node/scene/DemoScene.h) through a mesh view of its arrays.
void RunDemo(const Scene& scene, const RenderOptions& options, MPI_Comm comm);

// Writes `frame`'s image on rank 0 and returns its timings JSON with the write's stage added
// (min/mean/max over ranks). Collective.
nlohmann::json WriteFrame(const Frame& frame, const std::string& output, MPI_Comm comm);

}  // namespace pbvr
