// `pbvr serve SCENE.json --http [ADDR:]PORT` (docs/service.md): the mesh read and set up once, then
// frames rendered on request over HTTP. Rank 0 runs the HTTP server (cli/HttpServer.h) and a render
// loop on its main thread that takes the queued requests one at a time and broadcasts each to the
// other ranks; all ranks render it collectively. A bad request is answered 400 and the service goes
// on; SIGTERM or SIGINT finish the current frame and end every rank with exit 0. Collective.
#pragma once
#include <string>

#include <mpi.h>

#include "cli/RenderJob.h"

namespace pbvr {

struct HttpOptions {
  std::string listen;     // [ADDR:]PORT (ADDR default 127.0.0.1; PORT 0: any free port)
  std::string tokenFile;  // required for an address other than loopback
  size_t queueCapacity = 16;
};

void RunHttpServe(const std::string& scenePath, const RenderOptions& options, const HttpOptions& http, MPI_Comm comm);

}  // namespace pbvr
