// A request to the HTTP service (`pbvr serve --http`, docs/service.md) checked before it is queued:
// the stdin request's keys without `output`, plus `format`. What the ranks then render is the
// stdin request it maps to (cli/ServeJob.h), so both services make the same frame of it.
#pragma once
#include <string>

namespace pbvr {

struct ServiceRequest {
  std::string request;  // the stdin request's JSON (with a placeholder `output` that is never written)
  std::string format = "png";  // png, exr, jpg
  bool formatGiven = false;    // the request named it
  std::string error, key;      // why it is refused (HTTP 400) and the key at fault ("" for the whole body)
  bool Ok() const { return error.empty(); }
};

// Checks `body` (a JSON object) against the scene file's text `sceneText` (its directory
// `sceneDir`): every key as the stdin serve checks it, and refused here: `output` (images are
// returned, never written), `mesh`, `field`, `component`, `image` (fixed for the session) and a
// transfer function's `preset` (a path: no request touches the file system).
ServiceRequest CheckServiceRequest(const std::string& body, const std::string& sceneText, const std::string& sceneDir);

// The placeholder output of the checked request (never opened).
inline constexpr const char* kServiceOutput = "http-response.png";

}  // namespace pbvr
