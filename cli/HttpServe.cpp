#include "cli/HttpServe.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli/HttpServer.h"
#include "cli/ServeJob.h"
#include "cli/ServiceQueue.h"
#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "mpi/RenderSession.h"
#include "node/mesh/MeshReader.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

// Set by SIGTERM/SIGINT (the one process-wide state a signal handler can reach).
std::atomic<bool> stopRequested{false};
extern "C" void OnStopSignal(int) { stopRequested = true; }

void CatchStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

enum Kind : int { kStop = 0, kRender = 1, kStream = 2 };

// Rank 0's message to the others: what to do next and the request's text. The other ranks wait
// for it without spinning (an idle service takes no CPU): a non-blocking broadcast polled every 0.2 ms.
void Broadcast(int& kind, std::string& text, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  long long header[2] = {kind, (long long)text.size()};
  MPI_Request r;
  MPI_Ibcast(header, 2, MPI_LONG_LONG, 0, comm, &r);
  for (int done = 0;;) {
    MPI_Test(&r, &done, MPI_STATUS_IGNORE);
    if (done) break;
    const timespec pause{0, 200000};
    nanosleep(&pause, nullptr);
  }
  kind = int(header[0]);
  text.resize(size_t(header[1]));
  if (header[1] > 0) MPI_Bcast(text.data(), int(header[1]), MPI_CHAR, 0, comm);
}

std::pair<std::string, int> ParseListen(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  const std::string host = colon == std::string::npos ? "127.0.0.1" : listen.substr(0, colon);
  const std::string port = colon == std::string::npos ? listen : listen.substr(colon + 1);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) > 65535)
    throw UsageError("--http: '" + listen + "': expected [ADDR:]PORT with PORT in [0, 65535]");
  if (host.empty()) throw UsageError("--http: '" + listen + "': empty address");
  return {host, std::stoi(port)};
}

bool Loopback(const std::string& host) { return host == "127.0.0.1" || host == "localhost" || host == "::1"; }

std::string ReadToken(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError("--token: " + path + ": cannot read the token file");
  std::stringstream s;
  s << in.rdbuf();
  std::string t = s.str();
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
  if (t.size() < 16) throw UsageError("--token: " + path + ": the token must have at least 16 characters");
  return t;
}

// The rank-0 answer to an agreed error: 400 for a usage error, 500 for the others.
ServiceAnswer ErrorAnswer(const Error& e) {
  ServiceAnswer a;
  a.status = ExitCodeOf(e) == kExitUsage ? 400 : 500;
  a.body = nlohmann::json({{"error", e.what()}, {"key", ""}}).dump();
  a.contentType = "application/json";
  return a;
}

// Renders one broadcast request on every rank; rank 0 answers `job`. Agreed errors (every rank
// raised them: the session is still sound) become the answer; others propagate.
void RenderOne(Renderer& renderer, const std::string& text, const std::string& dir, int kind, ServiceJob* job,
               JobQueue* queue, int frameNumber, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  StreamFrame failed;
  failed.final = true;
  try {
    SceneRequest req;
    RunAgreed(comm, [&] { req = ParseSceneRequest(text, job ? job->request : std::string(), dir, "request"); });
    FrameSettings frame = req.scene;
    frame.firstPass = req.firstPass;
    ProgressiveOptions progressive;
    if (kind == kStream) {
      progressive.onBatch = [&](const Image& average, const BatchProgress& p) {  // rank 0 only
        if (job->stream->abandoned || queue->Superseded(*job)) return false;  // a stop signal lets it finish
        StreamFrame f;
        f.image = average;
        f.passes = p.passes;
        f.passesAsked = p.passesAsked;
        f.estimatedError = p.estimatedError;
        f.seconds = p.seconds;
        job->stream->Push(std::move(f));
        return true;
      };
    }
    Frame f = renderer.Render(frame, progressive);
    if (rank != 0) return;
    nlohmann::json t = nlohmann::json::parse(f.timings.json);
    t["frame_seconds"] = f.timings.seconds;
    t["cancelled"] = f.timings.cancelled;
    t["frame"] = frameNumber;  // 1-based, over the session's rendered frames
    if (kind == kStream) {
      StreamFrame last;
      last.final = true;
      last.cancelled = f.timings.cancelled;
      last.passes = f.timings.passes;
      last.passesAsked = frame.render.passes;
      last.estimatedError = f.timings.estimatedError;
      last.seconds = f.timings.seconds;
      last.timings = t.dump();
      last.image = std::move(f.image);
      job->stream->Push(std::move(last));
      return;
    }
    ServiceAnswer a;
    const double t0 = StageClock::Now();
    try {
      a.body = EncodeImage(f.image, job->format);
      a.contentType = job->format == "png" ? "image/png" : job->format == "jpg" ? "image/jpeg" : "image/x-exr";
    } catch (const Error& e) {
      a = ErrorAnswer(e);
      a.status = 500;
    }
    t["encode_seconds"] = StageClock::Now() - t0;
    a.timings = t.dump();
    job->answer.set_value(std::move(a));
  } catch (const Error& e) {
    if (!e.EveryRank()) throw;
    if (rank != 0) return;
    if (kind == kStream) {
      failed.error = e.what();
      job->stream->Push(std::move(failed));
    } else {
      job->answer.set_value(ErrorAnswer(e));
    }
  }
}

// What GET /info says (collective: the device name and mesh summary are agreed).
std::string InfoJson(Renderer& renderer, const Scene& scene, const std::string& text, int ranks) {
  const MeshSummary m = renderer.Mesh();
  const std::string device = renderer.DeviceName();
  nlohmann::json j;
  j["mesh"] = {{"cells", m.cells}, {"bounds", m.bounds}, {"path", scene.meshPath},
               {"field", {{"name", scene.field.name}, {"component", scene.field.component}, {"range", m.fieldRange}}}};
  j["ranks"] = ranks;
  j["device"] = device;
  j["scene"] = nlohmann::json::parse(text);
  j["image"] = {{"width", scene.width}, {"height", scene.height}};
  return j.dump();
}

}  // namespace

void RunHttpServe(const std::string& scenePath, const RenderOptions& opt, const HttpOptions& http, MPI_Comm comm) {
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::string text, dir, token;
  Scene scene;
  std::pair<std::string, int> listen;
  RunAgreed(comm, [&] {
    listen = ParseListen(http.listen);
    if (!Loopback(listen.first) && http.tokenFile.empty())
      throw UsageError("--http: " + listen.first + " is not a loopback address: give --token FILE (a bearer token)");
    if (!http.tokenFile.empty()) token = ReadToken(http.tokenFile);
    text = ReadSceneText(scenePath);
    dir = std::filesystem::path(scenePath).parent_path().string();
    if (dir.empty()) dir = ".";
    scene = ParseScene(text, dir, scenePath);
  });
  CatchStopSignals();
  RendererOptions ro;
  ro.compositor = opt.compositor;
  ro.progress = opt.progress;
  ro.firstFrame = scene;
  Renderer renderer(comm, ro);
  renderer.ReadMesh(scene.meshPath, scene.field, scene);
  renderer.Prepare(scene);
  const std::string info = InfoJson(renderer, scene, text, size);
  const std::vector<uint64_t> counts = renderer.FieldHistogram(64);
  const MeshSummary mesh = renderer.Mesh();

  JobQueue queue(http.queueCapacity);
  std::unique_ptr<HttpServer> server;
  RunAgreed(comm, [&] {
    if (rank != 0) return;
    HttpServerConfig c;
    c.address = listen.first;
    c.port = listen.second;
    c.token = token;
    c.sceneText = text;
    c.sceneDir = dir;
    c.info = info;
    c.histogram = nlohmann::json({{"range", mesh.fieldRange}, {"counts", counts}}).dump();
    const std::string meshPath = scene.meshPath;
    c.arrays = [meshPath] { return DescribeMesh(meshPath); };
    c.maxBodyBytes = kMaxRequestBytes;
    server = std::make_unique<HttpServer>(c, queue);
  });
  if (rank == 0) {
    std::printf("%s\n", nlohmann::json({{"ready", true}, {"url", "http://" + listen.first + ":" +
                                         std::to_string(server->Port()) + "/"}}).dump().c_str());
    std::fflush(stdout);
  }
  for (int frames = 1;; ++frames) {
    int kind = kStop;
    std::string request;
    std::shared_ptr<ServiceJob> job;
    if (rank == 0) {
      while (!stopRequested && !job) {
        job = queue.Pop(std::chrono::milliseconds(50));
        if (job && job->stream && (job->stream->abandoned || queue.Superseded(*job))) {
          StreamFrame skipped;  // a newer request of its client came first: never started
          skipped.final = skipped.cancelled = true;
          job->stream->Push(std::move(skipped));
          job.reset();
        }
      }
      if (job) {
        kind = job->stream ? kStream : kRender;
        request = job->request;
      }
    }
    Broadcast(kind, request, comm);
    if (kind == kStop) break;
    if (rank != 0) {
      ServiceJob none;
      none.request = request;
      RenderOne(renderer, text, dir, kind, &none, nullptr, frames, comm);
    } else {
      RenderOne(renderer, text, dir, kind, job.get(), &queue, frames, comm);
    }
  }
  if (rank == 0) {
    queue.Close();
    for (auto& waiting : queue.Drain()) {
      if (waiting->stream) {
        StreamFrame f;
        f.final = f.cancelled = true;
        f.error = "the service is stopping";
        waiting->stream->Push(std::move(f));
      } else {
        ServiceAnswer a;
        a.status = 503;
        a.body = nlohmann::json({{"error", "the service is stopping"}, {"key", ""}}).dump();
        a.contentType = "application/json";
        waiting->answer.set_value(std::move(a));
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the answers leave before the server stops
    server->Stop();
  }
}

}  // namespace pbvr
