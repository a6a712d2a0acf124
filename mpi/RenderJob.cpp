#include "mpi/RenderJob.h"

#include <algorithm>
#include <cstdio>
#include <fstream>


namespace pbvr {
namespace {

nlohmann::json MinMeanMax(double v, MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  double mn, mx, sum;
  MPI_Allreduce(&v, &mn, 1, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(&v, &mx, 1, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(&v, &sum, 1, MPI_DOUBLE, MPI_SUM, comm);
  return {{"min", mn}, {"mean", sum / size}, {"max", mx}};
}

uint64_t CountTetrahedra(const MeshPartition& mesh) {
  return uint64_t(std::count(mesh.kinds.begin(), mesh.kinds.end(), uint8_t(PBVR_KIND_TETRA)));
}

}  // namespace

nlohmann::json FrameSummary(const RenderSession& session, const FrameReport& frame, const Scene& scene,
                            const StageClock* setup, MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  StageClock clock;
  if (setup) clock.stages = setup->stages;
  for (auto& [name, sec] : frame.clock.stages) clock.Add(name, sec);
  nlohmann::json stages = nlohmann::json::object();
  for (auto& [name, sec] : clock.stages) stages[name] = MinMeanMax(sec, comm);
  const CompositeStats& cs = frame.composite;
  stages["composite"] = MinMeanMax(cs.compositeSeconds, comm);
  stages["average"] = MinMeanMax(cs.averageSeconds, comm);
  const GenerateStats& gen = frame.generate;
  const uint64_t tets = SumOverRanks(CountTetrahedra(session.Mesh()), comm);
  const uint64_t cells = session.GlobalCells() + tets * ((uint64_t(1) << (3 * scene.render.subdivide)) - 1);
  return {{"ranks", size}, {"passes", frame.passes}, {"width", scene.width}, {"height", scene.height},
          {"device", session.DeviceName()}, {"kernel_binary_cached", session.KernelFromCache()},
          {"stages_seconds", stages}, {"cells", cells},
          {"cells_culled_transfer_function", SumOverRanks(uint64_t(session.Cells().culledByTransferFunction), comm)},
          {"cells_degenerate", SumOverRanks(uint64_t(session.Cells().degenerate), comm)},
          {"cells_outside_view", SumOverRanks(gen.cellsOutsideView, comm)},
          {"candidates", SumOverRanks(gen.candidates, comm)}, {"subdivide", scene.render.subdivide},
          {"mesh_cells", session.GlobalCells()},
          {"subdivided_children_culled", SumOverRanks(gen.childrenCulled, comm)},
          {"cell_visits", SumOverRanks(gen.visits, comm)},
          {"cell_visits_skipped", SumOverRanks(gen.visitsSkipped, comm)},
          {"particles", SumOverRanks(gen.particles, comm)}, {"bytes_sent", SumOverRanks(cs.bytesSent, comm)},
          {"target_error", scene.render.targetError}, {"estimated_error", frame.estimatedError}};
}

void RunRender(const Scene& scene, std::optional<MeshPartition> mesh, const RenderOptions& opt, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  const double start = StageClock::Now();
  RenderSession session(scene, std::move(mesh), opt.compositor, comm);
  const FrameReport frame = session.RenderFrame({scene, opt.output, opt.firstPass, opt.progress});
  // Wall seconds from the end of the read to the written file, on the slowest rank.
  double seconds = StageClock::Now() - start - session.SetupClock().Seconds("read");
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, comm);
  nlohmann::json t = FrameSummary(session, frame, scene, &session.SetupClock(), comm);
  t["compositor"] = opt.compositor;
  t["frame_seconds"] = seconds;
  if (rank != 0) return;
  const double gp = t["stages_seconds"]["generate+project"]["max"].get<double>();
  const uint64_t particles = t["particles"];
  std::fprintf(stderr, "pbvr: %s %dx%d, %d passes, %llu cells (%llu culled by transfer function, %llu outside view), "
               "%llu particles, generate+project %.3f s (%.1f M particles/s)\n",
               opt.output.c_str(), scene.width, scene.height, frame.passes, (unsigned long long)t["cells"].get<uint64_t>(),
               (unsigned long long)t["cells_culled_transfer_function"].get<uint64_t>(),
               (unsigned long long)t["cells_outside_view"].get<uint64_t>(), (unsigned long long)particles, gp,
               gp > 0 ? particles / gp * 1e-6 : 0.0);
  if (!opt.timingsPath.empty()) std::ofstream(opt.timingsPath) << t.dump(2) << "\n";
}

}  // namespace pbvr
