#include "cli/ServeJob.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "cli/OverlappedWrite.h"
#include "common/SafeOutput.h"
#include "compositor/ImageWriter.h"
#include "mpi/CollectiveErrors.h"
#include "mpi/RenderSession.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

// Reads one line of `in` (without its '\n') into `line`, buffering at most kMaxRequestBytes:
// 1 a line, 0 end of input, -1 a line longer than the limit (the rest is left unread).
int ReadLine(std::istream& in, std::string& line) {
  line.clear();
  std::streambuf* buf = in.rdbuf();
  bool any = false;
  for (int c; (c = buf->sbumpc()) != std::char_traits<char>::eof(); any = true) {
    if (c == '\n') return 1;
    if (line.size() == kMaxRequestBytes) return -1;
    line.push_back(char(c));
  }
  return any ? 1 : 0;
}

// Rank 0's next non-blank line, on every rank; false at end of input. A line over the limit ends
// the server on every rank (UsageError naming request `n`).
bool NextRequest(std::istream& in, std::string& line, int n, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  long long length = -1;  // -1: end of input, -2: a line over the limit
  if (rank == 0) {
    for (int got; (got = ReadLine(in, line)) != 0;) {
      if (got < 0) {
        length = -2;
        break;
      }
      if (line.find_first_not_of(" \t\r") != std::string::npos) {
        length = (long long)line.size();
        break;
      }
    }
  }
  // One broadcast carries the length and a line of up to kInline bytes (a second one the rest).
  constexpr size_t kHead = 4096, kInline = kHead - sizeof length;
  char head[kHead] = {};
  std::memcpy(head, &length, sizeof length);
  if (rank == 0 && length > 0) std::memcpy(head + sizeof length, line.data(), std::min(size_t(length), kInline));
  MPI_Bcast(head, int(kHead), MPI_CHAR, 0, comm);
  std::memcpy(&length, head, sizeof length);
  if (length == -2)  // every rank has the broadcast length: all throw alike, no agreement needed
    throw UsageError("request " + std::to_string(n) + ": line longer than the request line limit of " +
                         std::to_string(kMaxRequestBytes) + " bytes",
                     true);
  if (length < 0) return false;
  line.resize(size_t(length));
  std::memcpy(line.data(), head + sizeof length, std::min(size_t(length), kInline));
  if (size_t(length) > kInline) MPI_Bcast(line.data() + kInline, int(size_t(length) - kInline), MPI_CHAR, 0, comm);
  return true;
}

void Answer(const nlohmann::json& j) {
  std::fputs((j.dump() + "\n").c_str(), stdout);
  std::fflush(stdout);
}

}  // namespace

void RunServe(const std::string& scenePath, const RenderOptions& opt, std::istream& requests, MPI_Comm comm) {
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::string text, dir;
  Scene scene;
  RunAgreed(comm, [&] {
    text = ReadSceneText(scenePath);
    dir = std::filesystem::path(scenePath).parent_path().string();
    if (dir.empty()) dir = ".";
    scene = ParseScene(text, dir, scenePath);
  });
  RendererOptions ro;
  ro.compositor = opt.compositor;
  ro.progress = opt.progress;
  ro.firstFrame = scene;
  Renderer renderer(comm, ro);
  renderer.ReadMesh(scene.meshPath, scene.field, scene);
  const nlohmann::json ready = nlohmann::json::parse(renderer.Prepare(scene).json);
  if (rank == 0) Answer({{"ready", true}, {"stages_seconds", ready["stages_seconds"]}, {"cells", ready["cells"]}});
  std::vector<std::string> inputs;
  RunAgreed(comm, [&] { inputs = SceneInputFiles(scene, scenePath); });
  std::string line;
  OverlappedWrite writer;
  for (int n = 1; NextRequest(requests, line, n, comm); ++n) {
    SceneRequest req;
    RunAgreed(comm, [&] {
      const std::string origin = "request " + std::to_string(n);
      req = ParseSceneRequest(text, line, dir, origin);
      try {
        CheckImagePath(req.output);
      } catch (const UsageError& e) {
        throw UsageError(origin + ": output: " + e.what());
      }
      RefuseInput(req.output, inputs, origin + ": output");
      if (!req.scene.presetPath.empty()) RefuseInput(req.output, {req.scene.presetPath}, origin + ": output");
    });
    const double t0 = StageClock::Now();
    FrameSettings frame = req.scene;
    frame.firstPass = req.firstPass;
    Frame f;
    try {
      f = renderer.Render(frame);
    } catch (const UsageError& e) {  // e.g. the work budget: a bad request, named as such
      if (e.EveryRank()) writer.Join(comm);  // the previous frame's image and answer come first
      throw UsageError("request " + std::to_string(n) + ": " + e.what(), e.EveryRank());
    }
    // The previous frame's image was written meanwhile (OverlappedWrite): this frame pays only
    // what is left of it, as its "write" stage; its own image is written during the next frame.
    // The write's outcome travels in the frame's own agreement (OverlappedWrite::Wait).
    const double wait = writer.Wait();
    double agreed[4] = {StageClock::Now() - t0, wait, -wait, writer.Failed() ? 1.0 : 0.0};  // only rank 0 writes
    MPI_Allreduce(MPI_IN_PLACE, agreed, 4, MPI_DOUBLE, MPI_MAX, comm);
    if (agreed[3] > 0) writer.Raise(comm);
    nlohmann::json t = nlohmann::json::parse(f.timings.json);
    t["stages_seconds"]["write"] = {{"min", -agreed[2]}, {"mean", agreed[1] / size}, {"max", agreed[1]}};
    t["request"] = n;
    t["output"] = req.output;
    t["frame_seconds"] = agreed[0];
    writer.Start(std::move(f), req.output, std::move(t), rank);
  }
  writer.Join(comm);
}

}  // namespace pbvr
