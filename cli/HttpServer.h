// Rank 0's HTTP/1.1 server of `pbvr serve --http` (docs/service.md), over cpp-httplib: its threads
// check requests and queue them (cli/ServiceQueue.h) for the render loop (cli/HttpServe.cpp), and
// answer with what the loop gives back. It makes no MPI call and touches no file a request names.
#pragma once
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "cli/ServiceQueue.h"

namespace pbvr {

struct HttpServerConfig {
  std::string address = "127.0.0.1";
  int port = 0;             // 0: any free port (Port() says which)
  std::string token;        // "": no authorization (loopback only); else the bearer token
  std::string sceneText, sceneDir;  // the scene file, for checking requests
  std::string info;         // GET /info's JSON
  std::string histogram;    // GET /histogram's JSON
  std::function<std::string()> arrays;  // the mesh file's arrays and ranges, asked once, for /info
  size_t maxBodyBytes = 1 << 20;        // a longer body: 413
};

class HttpServer {
 public:
  // Binds the address (UsageError when it cannot) and serves from a thread of its own.
  HttpServer(HttpServerConfig config, JobQueue& queue);
  ~HttpServer();  // Stop()
  void Stop();
  int Port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Equal strings, in time that depends only on their lengths (bearer tokens).
bool ConstantTimeEqual(const std::string& a, const std::string& b);

}  // namespace pbvr
