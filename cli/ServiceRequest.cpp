#include "cli/ServiceRequest.h"

#include <nlohmann/json.hpp>

#include "node/scene/Scene.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

constexpr const char* kOrigin = "request";

// "request: render.passes: must be ..." -> key "render.passes"; messages without a key -> "".
std::string KeyOf(const std::string& message) {
  const std::string prefix = std::string(kOrigin) + ": ";
  if (message.compare(0, prefix.size(), prefix) != 0) return "";
  const size_t end = message.find(": ", prefix.size());
  if (end == std::string::npos) return "";
  const std::string key = message.substr(prefix.size(), end - prefix.size());
  if (key.find(' ') != std::string::npos) return "";  // "invalid JSON", "must be a JSON object"
  return key;
}

ServiceRequest Refuse(const std::string& key, const std::string& why) {
  ServiceRequest r;
  r.key = key;
  r.error = std::string(kOrigin) + ": " + (key.empty() ? "" : key + ": ") + why;
  return r;
}

}  // namespace

ServiceRequest CheckServiceRequest(const std::string& body, const std::string& sceneText, const std::string& sceneDir) {
  nlohmann::json req;
  try {
    req = nlohmann::json::parse(body.empty() ? "{}" : body);
  } catch (const nlohmann::json::exception& e) {
    const std::string msg = e.what();
    return Refuse("", "invalid JSON: " + msg.substr(msg.find(']') + 2));
  }
  if (!req.is_object()) return Refuse("", "must be a JSON object");
  for (const char* fixed : {"mesh", "field", "component", "image"})
    if (req.contains(fixed)) return Refuse(fixed, "fixed for the session: a request cannot change it");
  if (req.contains("output")) return Refuse("output", "not allowed over HTTP: the image is returned in the response");
  ServiceRequest r;
  if (req.contains("format")) {
    if (!req["format"].is_string()) return Refuse("format", "must be one of \"png\", \"exr\", \"jpg\"");
    r.format = req["format"].get<std::string>();
    r.formatGiven = true;
    if (r.format != "png" && r.format != "exr" && r.format != "jpg")
      return Refuse("format", "'" + r.format + "' is not one of png, exr, jpg");
    req.erase("format");
  }
  if (req.contains("transfer_function") && req["transfer_function"].is_object() &&
      req["transfer_function"].contains("preset"))
    return Refuse("transfer_function.preset", "not allowed over HTTP (a file path): give RGBPoints and Points");
  req["output"] = kServiceOutput;
  r.request = req.dump();
  try {
    ParseSceneRequest(sceneText, r.request, sceneDir, kOrigin);
  } catch (const std::exception& e) {
    ServiceRequest bad;
    bad.error = e.what();
    bad.key = KeyOf(bad.error);
    return bad;
  }
  return r;
}

}  // namespace pbvr
