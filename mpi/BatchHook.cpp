#include "mpi/BatchHook.h"

#include <algorithm>
#include <cmath>

namespace pbvr {

BatchDecision AskAfterBatch(const BatchHook& hook, const std::function<std::optional<AveragedImage>()>& average,
                            double estimatedError, int passes, uint32_t lastPasses, double lastSeconds, MPI_Comm comm) {
  int rank;
  MPI_Comm_rank(comm, &rank);
  const std::optional<AveragedImage> image = average();  // collective
  uint32_t decision[2] = {0, 1};                         // stop, next batch's passes
  if (rank == 0) {
    bool goOn = true;
    try {
      goOn = !hook.onBatch || hook.onBatch(*image, passes, estimatedError);
    } catch (...) {
      goOn = false;  // a failing callback stops the frame (rank 0 alone may not throw: the others wait)
    }
    decision[0] = goOn ? 0 : 1;
    const double perPass = lastSeconds / std::max<uint32_t>(lastPasses, 1);
    // At least the passes done so far: every batch visits all cells, so batches grow geometrically
    // (a frame of P passes takes about log2(P) visits, however small the aimed time).
    const double next = std::max(perPass > 0 ? hook.batchSeconds / perPass : 2.0 * lastPasses, double(passes));
    decision[1] = uint32_t(std::clamp(std::isfinite(next) ? next : 1.0, 1.0, double(1u << 20)));
  }
  MPI_Bcast(decision, 2, MPI_UINT32_T, 0, comm);
  return {decision[0] != 0, decision[1]};
}

}  // namespace pbvr
