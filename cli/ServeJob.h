// The request loop (`pbvr serve`): one pbvr::Renderer (mesh read, cell setup, OpenCL) renders many
// frames. Rank 0 reads one JSON request per line (docs/scene.md, "Requests") and broadcasts it;
// every rank parses it, so a bad request fails on all ranks alike. Rank 0 answers each frame with
// one JSON line on stdout. Ends at end of input. Collective over the communicator.
#pragma once
#include <cstddef>
#include <istream>
#include <string>

#include <mpi.h>

#include "cli/RenderJob.h"

namespace pbvr {

// The longest request line rank 0 buffers, in bytes (docs/scene.md, "Requests"); a longer one ends
// the server with a usage error.
inline constexpr size_t kMaxRequestBytes = size_t(1) << 20;

void RunServe(const std::string& scenePath, const RenderOptions& options, std::istream& requests, MPI_Comm comm);

}  // namespace pbvr
