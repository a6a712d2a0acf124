// What passes between the HTTP threads of rank 0 (cli/HttpServer.cpp) and the render loop on its
// main thread (cli/HttpServe.cpp): a bounded queue of checked requests rendered one at a time, the
// answer of a /render request, and the frames of a /stream request (its progressive images).
#pragma once
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "pbvr/Image.hpp"

namespace pbvr {

// The answer to one request: HTTP status, the image bytes (or an error's JSON) and the frame's
// timings JSON.
struct ServiceAnswer {
  int status = 200;
  std::string body, contentType, timings;
};

// One image of a progressive frame: the running average after `passes` passes, or the final one.
struct StreamFrame {
  Image image;
  int passes = 0, passesAsked = 0;
  double estimatedError = 0, seconds = 0;
  bool final = false, cancelled = false;
  std::string timings;  // final: the frame's timings JSON
  std::string error;    // final: why the frame failed ("" when it did not)
};

// A stream's frames from the render loop to its HTTP thread. Only the newest running average
// waits (a slow client skips images rather than slowing the frame); the final frame always arrives.
class FrameChannel {
 public:
  void Push(StreamFrame frame) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!frames_.empty() && !frames_.back().final) frames_.pop_back();
    frames_.push_back(std::move(frame));
    ready_.notify_all();
  }
  // The next frame, waiting at most `wait`.
  std::optional<StreamFrame> Pop(std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!ready_.wait_for(lock, wait, [&] { return !frames_.empty(); })) return std::nullopt;
    StreamFrame f = std::move(frames_.front());
    frames_.pop_front();
    return f;
  }
  std::atomic<bool> abandoned{false};  // the client went away: the frame may stop

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<StreamFrame> frames_;
};

struct ServiceJob {
  std::string request;        // the stdin request's JSON (cli/ServiceRequest.h)
  std::string format = "png";
  std::string client;         // a stream's client id: its newer request cancels this one
  uint64_t generation = 0;    // this request's number among the client's
  std::shared_ptr<FrameChannel> stream;  // progressive (/stream); null for /render
  std::promise<ServiceAnswer> answer;    // /render
};

// Checked requests, rendered one at a time in arrival order; at most `capacity` wait.
class JobQueue {
 public:
  explicit JobQueue(size_t capacity) : capacity_(capacity) {}
  // False when `capacity` requests already wait (HTTP 503).
  bool Push(std::shared_ptr<ServiceJob> job) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || jobs_.size() >= capacity_) return false;
    if (!job->client.empty()) job->generation = ++latest_[job->client];
    jobs_.push_back(std::move(job));
    ready_.notify_one();
    return true;
  }
  // The next request, or null after `wait` without one or once closed.
  std::shared_ptr<ServiceJob> Pop(std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!ready_.wait_for(lock, wait, [&] { return closed_ || !jobs_.empty(); }) || jobs_.empty()) return nullptr;
    auto job = std::move(jobs_.front());
    jobs_.pop_front();
    return job;
  }
  // A newer request of the same client is queued or running.
  bool Superseded(const ServiceJob& job) {
    if (job.client.empty()) return false;
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_[job.client] != job.generation;
  }
  // Refuses new requests; what waits is answered by Drain.
  void Close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    ready_.notify_all();
  }
  std::deque<std::shared_ptr<ServiceJob>> Drain() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::move(jobs_);
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::shared_ptr<ServiceJob>> jobs_;
  std::map<std::string, uint64_t> latest_;
  size_t capacity_;
  bool closed_ = false;
};

}  // namespace pbvr
