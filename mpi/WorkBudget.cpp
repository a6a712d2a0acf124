#include "mpi/WorkBudget.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

std::string Sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

}  // namespace

double AvailableBytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024.0;
  return std::numeric_limits<double>::infinity();
}

FrameWork AgreeOnFrameWork(const WorkPrediction& local, const FrameSettings& frame, double zbufferBytes,
                           MPI_Comm comm) {
  int size;
  MPI_Comm_size(comm, &size);
  FrameWork w;
  double sums[4] = {local.candidatesPerPass, double(local.nearParents), double(local.nearChildren),
                    double(local.planEntries)};
  MPI_Allreduce(MPI_IN_PLACE, sums, 4, MPI_DOUBLE, MPI_SUM, comm);
  const double need = local.hostBytes + zbufferBytes, available = AvailableBytes();
  // the rank short of memory by the most (or nearest to it), its need and what it has
  double worst[2] = {need - available, local.overflow ? 1.0 : 0.0};
  MPI_Allreduce(MPI_IN_PLACE, worst, 2, MPI_DOUBLE, MPI_MAX, comm);
  double mine[2] = {need, available};  // no rank short of memory: this rank's (every rank decides alike)
  if (!(worst[0] <= 0)) {  // the short rank's, named in the error (the same test on every rank)
    mine[0] = need - available == worst[0] ? need : -1.0;
    mine[1] = need - available == worst[0] ? available : -1.0;
    MPI_Allreduce(MPI_IN_PLACE, mine, 2, MPI_DOUBLE, MPI_MAX, comm);
  }
  w.candidatesPerPass = sums[0];
  w.candidates = sums[0] * double(std::max(frame.render.passes, 1));
  w.nearParents = uint64_t(sums[1]);
  w.nearChildren = uint64_t(sums[2]);
  w.planEntries = uint64_t(sums[3]);
  w.hostBytes = mine[0];
  w.availableBytes = mine[1];
  w.overflow = worst[1] > 0;
  w.budget = frame.render.workBudget > 0 ? frame.render.workBudget
                                         : kDefaultBudgetSeconds * kCandidatesPerRankSecond * size;
  return w;
}

void CheckWorkBudget(const FrameWork& w, const FrameSettings& frame) {
  const std::string change =
      "fewer render.passes, a smaller image, the camera farther from the cells, or a larger "
      "transfer_function.unit_distance";
  if (w.overflow || !(w.candidates <= w.budget))
    throw UsageError("work budget: the frame would draw about " + Sci(w.candidates) + " particle candidates (" +
                     Sci(w.candidatesPerPass) + " per pass x " + std::to_string(frame.render.passes) +
                     " passes; particles are at most that), more than the budget of " + Sci(w.budget) +
                     (w.overflow ? " (the view's plan is past its cap)" : "") +
                     ": choose " + change + ", or raise render.work_budget / --work-budget");
  if (!(w.hostBytes <= w.availableBytes))
    throw UsageError("work budget: the frame needs about " + Sci(w.hostBytes / 1048576.0) +
                     " MB on a rank beyond its mesh, where " + Sci(w.availableBytes / 1048576.0) +
                     " MB are available: choose a smaller image, fewer passes per batch (render.batch_memory_mb), "
                     "or the camera farther from the cells");
}

}  // namespace pbvr
