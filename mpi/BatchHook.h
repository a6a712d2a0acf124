// Progressive refinement inside RenderSession::RenderFrame: between batches of passes, rank 0 gets
// the running average, decides whether the frame goes on and how many passes the next batch has
// (from the rate of the batches so far, aiming at a wall time per batch), and broadcasts the
// decision, so that every rank stops, or goes on, at the same batch boundary. Each batch has at
// least as many passes as the batches before it together (every batch visits all cells).
#pragma once
#include <cstdint>
#include <functional>
#include <optional>

#include <mpi.h>

#include "common/Image.h"

namespace pbvr {

struct BatchHook {
  // Rank 0: the running average of `passes` passes and its eq. 17 estimate; false stops the frame.
  std::function<bool(const AveragedImage& average, int passes, double estimatedError)> onBatch;
  double batchSeconds = 0.075;  // aimed wall time of one batch
  uint32_t firstBatchPasses = 2;
};

struct BatchDecision {
  bool stop = false;
  uint32_t nextPasses = 1;  // of the next batch (before the frame's caps)
};

// After a batch of `lastPasses` passes that took `lastSeconds` on this rank (rank 0's count):
// `average` (collective: the compositor's running average, on rank 0) and `estimatedError`
// (the same on every rank) go to rank 0's hook. Collective over `comm`.
BatchDecision AskAfterBatch(const BatchHook& hook, const std::function<std::optional<AveragedImage>()>& average,
                            double estimatedError, int passes, uint32_t lastPasses, double lastSeconds, MPI_Comm comm);

}  // namespace pbvr
