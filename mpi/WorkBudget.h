// The work budget: before a frame generates anything, the ranks add up the candidates their plans
// predict (an allreduce, so every rank decides alike) and each checks its memory; a frame past the
// budget is refused on every rank with a UsageError that names what to change.
#pragma once
#include <mpi.h>

#include "node/device/ParticleRenderer.h"
#include "pbvr/Settings.hpp"

namespace pbvr {

// The default budget: about a minute of generate+project at kCandidatesPerRankSecond per rank
// (docs/performance.md § Work budget).
constexpr double kCandidatesPerRankSecond = 1e8;
constexpr double kDefaultBudgetSeconds = 60;

struct FrameWork {
  double candidates = 0;      // predicted over all ranks and passes
  double candidatesPerPass = 0;
  double budget = 0;          // the frame's budget in candidates
  double hostBytes = 0;       // the most any rank needs beyond what it holds (plan, near children, z-buffers)
  double availableBytes = 0;  // on that rank (where no rank is short of memory: this rank's need and memory)
  uint64_t nearParents = 0, nearChildren = 0, planEntries = 0;  // all ranks
  bool overflow = false;      // a rank's plan or refinement is past its cap
};

// This rank's available memory (MemAvailable of /proc/meminfo; +inf where unknown).
double AvailableBytes();

// The ranks' predictions together (collective). `zbufferBytes`: this rank's z-buffers for the
// frame's largest batch, if not yet held.
FrameWork AgreeOnFrameWork(const WorkPrediction& local, const FrameSettings& frame, double zbufferBytes, MPI_Comm comm);

// Throws UsageError when the frame is past its budget or memory (the same on every rank: `work`
// is agreed).
void CheckWorkBudget(const FrameWork& work, const FrameSettings& frame);

}  // namespace pbvr
