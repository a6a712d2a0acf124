// render.opacity "rays": the pool of covered-pass variance that PassAverager gives its pixels with
// fewer than two covered passes, summed over the ranks' tiles, so that each tile's error estimate,
// and with it the passes an error-target frame takes, is the same for any number of ranks.
#pragma once
#include <mpi.h>

#include "compositor/PassAverager.h"

namespace pbvr {

// Collective (one MPI_Allreduce of 4 doubles) where the averagers use the optical depth, on every
// rank alike; `averager` is this rank's (nullptr or one without pixels: it adds nothing).
inline void PoolCoveredVariance(PassAverager* averager, bool usesOpticalDepth, MPI_Comm comm) {
  if (!usesOpticalDepth) return;
  PassAverager::CoveredSpread spread = averager ? averager->LocalCoveredSpread() : PassAverager::CoveredSpread{};
  double parts[4] = {spread.squares[0], spread.squares[1], spread.squares[2], spread.freedom};
  MPI_Allreduce(MPI_IN_PLACE, parts, 4, MPI_DOUBLE, MPI_SUM, comm);
  spread = {{parts[0], parts[1], parts[2]}, parts[3]};
  if (averager) averager->SetPooledVariance(spread);
}

}  // namespace pbvr
