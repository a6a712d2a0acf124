// httplib and nlohmann-json are slow to compile: they stay in this file (and ServiceRequest.cpp).
#include "cli/HttpServer.h"

#include <mutex>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "cli/ServiceRequest.h"
#include "cli/ViewerAssets.h"
#include "compositor/ImageWriter.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

constexpr int kHttpThreads = 32;  // blocked /render and /stream waiters; the queue bounds the work

const char* ContentType(const std::string& format) {
  return format == "png" ? "image/png" : format == "jpg" ? "image/jpeg" : "image/x-exr";
}

std::string Base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 | uint32_t(uint8_t(bytes[i + 1])) << 8 | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(k[(v >> s) & 63]);
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    out.push_back(k[(v >> 18) & 63]);
    out.push_back(k[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

void SendJson(httplib::Response& res, int status, const nlohmann::json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

void SendError(httplib::Response& res, int status, const std::string& error, const std::string& key = "") {
  SendJson(res, status, {{"error", error}, {"key", key}});
}

bool WantsJson(const httplib::Request& req) {
  return req.get_header_value("Accept").find("application/json") != std::string::npos;
}

// One server-sent event: `event: frame` with the frame's numbers and its image as a data URL.
std::string FrameEvent(const StreamFrame& f, const std::string& format) {
  nlohmann::json j = {{"passes", f.passes}, {"passes_asked", f.passesAsked}, {"estimated_error", f.estimatedError},
                      {"seconds", f.seconds}, {"final", f.final}, {"cancelled", f.cancelled}};
  if (!f.error.empty()) j["error"] = f.error;
  if (!f.timings.empty()) j["timings"] = nlohmann::json::parse(f.timings);
  if (!f.image.Empty()) {
    const std::string fmt = f.final ? "png" : format;  // the final image lossless
    j["format"] = fmt;
    j["image"] = std::string("data:") + ContentType(fmt) + ";base64," + Base64(EncodeImage(f.image, fmt));
  }
  return "event: frame\ndata: " + j.dump() + "\n\n";
}

}  // namespace

bool ConstantTimeEqual(const std::string& a, const std::string& b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i)
    diff |= (i < a.size() ? uint8_t(a[i]) : 0) ^ (i < b.size() ? uint8_t(b[i]) : 0);
  return diff == 0;
}

struct HttpServer::Impl {
  HttpServerConfig config;
  JobQueue& queue;
  httplib::Server server;
  std::thread thread;
  int port = 0;
  std::once_flag arraysOnce;
  std::string arrays;  // the mesh file's arrays ("" until the first /info)

  Impl(HttpServerConfig c, JobQueue& q) : config(std::move(c)), queue(q) {}

  bool Authorized(const httplib::Request& req) const {
    if (config.token.empty()) return true;
    return ConstantTimeEqual(req.get_header_value("Authorization"), "Bearer " + config.token);
  }

  std::string Info() {
    std::call_once(arraysOnce, [&] {
      try {
        arrays = config.arrays ? config.arrays() : "";
      } catch (const std::exception& e) {
        arrays = std::string("(cannot describe the mesh file: ") + e.what() + ")";
      }
    });
    nlohmann::json j = nlohmann::json::parse(config.info);
    nlohmann::json lines = nlohmann::json::array();
    for (size_t a = 0, b; a < arrays.size(); a = b + 1) {
      b = arrays.find('\n', a);
      if (b == std::string::npos) b = arrays.size();
      if (b > a) lines.push_back(arrays.substr(a, b - a));
    }
    j["mesh"]["file"] = lines;
    return j.dump();
  }

  // /render: waits for the render loop's answer.
  void Render(const httplib::Request& req, httplib::Response& res) {
    const ServiceRequest checked = CheckServiceRequest(req.body, config.sceneText, config.sceneDir);
    if (!checked.Ok()) return SendError(res, 400, checked.error, checked.key);
    auto job = std::make_shared<ServiceJob>();
    job->request = checked.request;
    job->format = checked.format;
    std::future<ServiceAnswer> answer = job->answer.get_future();
    if (!queue.Push(job)) return SendError(res, 503, "the render queue is full (or the service is stopping): retry later");
    ServiceAnswer a = answer.get();
    if (a.status != 200) {
      res.status = a.status;
      res.set_content(a.body, a.contentType);
      return;
    }
    if (WantsJson(req)) {
      nlohmann::json t = nlohmann::json::parse(a.timings);
      return SendJson(res, 200, {{"format", checked.format}, {"content_type", a.contentType},
                                 {"image", Base64(a.body)}, {"timings", t}});
    }
    res.set_header("X-Pbvr-Timings", a.timings);
    res.set_content(std::move(a.body), a.contentType);
  }

  // /stream: server-sent events of the running averages, then the final image.
  void Stream(const httplib::Request& req, httplib::Response& res) {
    const std::string body = req.method == "POST" ? req.body : req.get_param_value("request");
    const ServiceRequest checked = CheckServiceRequest(body, config.sceneText, config.sceneDir);
    if (!checked.Ok()) return SendError(res, 400, checked.error, checked.key);
    auto job = std::make_shared<ServiceJob>();
    job->request = checked.request;
    job->format = checked.formatGiven ? checked.format : "jpg";  // running averages: JPEG unless asked
    job->client = req.get_param_value("client");
    if (job->client.size() > 128) return SendError(res, 400, "request: client: at most 128 characters", "client");
    job->stream = std::make_shared<FrameChannel>();
    if (!queue.Push(job)) return SendError(res, 503, "the render queue is full (or the service is stopping): retry later");
    auto channel = job->stream;
    const std::string format = job->format;
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider(
        "text/event-stream",
        [channel, format](size_t, httplib::DataSink& sink) {
          if (!sink.is_writable()) {
            channel->abandoned = true;
            return false;
          }
          std::optional<StreamFrame> f = channel->Pop(std::chrono::milliseconds(100));
          if (!f) return true;
          std::string event;
          try {
            event = FrameEvent(*f, format);
          } catch (const std::exception& e) {
            StreamFrame failed;
            failed.final = true;
            failed.error = e.what();
            event = FrameEvent(failed, format);
            f->final = true;
          }
          if (!sink.write(event.data(), event.size())) {
            channel->abandoned = true;
            return false;
          }
          if (f->final) sink.done();
          return true;
        },
        [channel](bool success) {
          if (!success) channel->abandoned = true;
        });
  }

  void Routes() {
    server.set_payload_max_length(config.maxBodyBytes);
    server.new_task_queue = [] { return new httplib::ThreadPool(kHttpThreads); };
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      for (const ViewerAsset* a = kViewerAssets; a->path; ++a)
        if (req.path == a->path) return httplib::Server::HandlerResponse::Unhandled;
      if (Authorized(req)) return httplib::Server::HandlerResponse::Unhandled;
      res.set_header("WWW-Authenticate", "Bearer");
      SendError(res, 401, "authorization: a bearer token is required (Authorization: Bearer ...)", "Authorization");
      return httplib::Server::HandlerResponse::Handled;
    });
    for (const ViewerAsset* a = kViewerAssets; a->path; ++a)
      server.Get(a->path, [a](const httplib::Request&, httplib::Response& res) {
        res.set_content(a->data, a->size, a->contentType);
      });
    server.Get("/health", [](const httplib::Request&, httplib::Response& res) { SendJson(res, 200, {{"ok", true}}); });
    server.Get("/info", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(Info(), "application/json");
    });
    server.Get("/histogram", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content(config.histogram, "application/json");
    });
    server.Post("/render", [this](const httplib::Request& req, httplib::Response& res) { Render(req, res); });
    server.Get("/stream", [this](const httplib::Request& req, httplib::Response& res) { Stream(req, res); });
    server.Post("/stream", [this](const httplib::Request& req, httplib::Response& res) { Stream(req, res); });
    server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
      if (!res.body.empty()) return;
      const int s = res.status;
      SendError(res, s, s == 413 ? "request: body longer than the request limit of 1048576 bytes"
                        : s == 404 ? "no such endpoint (GET /, /health, /info, /histogram, /stream; POST /render, /stream)"
                                   : "HTTP error " + std::to_string(s));
      res.status = s;
    });
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "internal error";
      try {
        std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      SendError(res, 500, what);
    });
  }
};

HttpServer::HttpServer(HttpServerConfig config, JobQueue& queue) : impl_(std::make_unique<Impl>(std::move(config), queue)) {
  Impl& s = *impl_;
  s.Routes();
  const std::string& host = s.config.address;
  if (s.config.port == 0) s.port = s.server.bind_to_any_port(host);
  else s.port = s.server.bind_to_port(host, s.config.port) ? s.config.port : -1;
  if (s.port <= 0)
    throw UsageError("--http: cannot listen on " + host + ":" + std::to_string(s.config.port) +
                     " (address not local, or the port in use)");
  s.thread = std::thread([&s] { s.server.listen_after_bind(); });
}

HttpServer::~HttpServer() { Stop(); }

void HttpServer::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->server.stop();
  impl_->thread.join();
}

int HttpServer::Port() const { return impl_->port; }

}  // namespace pbvr
