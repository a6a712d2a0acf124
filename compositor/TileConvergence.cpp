#include "compositor/TileConvergence.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace pbvr {

size_t MarkConvergedTiles(Compositor& compositor, TileGrid& grid, double target, int passes, MPI_Comm comm,
                          double& nextNeeded) {
  nextNeeded = INFINITY;
  std::vector<double> meanVariance(grid.Tiles(), 0.0);  // per tile: sum over its pixels of s^2_i / n_i
  compositor.AddTileVariance(grid, meanVariance);
  MPI_Allreduce(MPI_IN_PLACE, meanVariance.data(), int(meanVariance.size()), MPI_DOUBLE, MPI_SUM, comm);
  const double pixels = double(grid.width) * grid.height, e = target / 255.0;
  double open = pixels * e * e, rootSum = 0;  // B, then the sum of sqrt(S_u) over the open tiles
  for (size_t t = 0; t < grid.Tiles(); ++t) {
    if (grid.converged[t]) open -= meanVariance[t];
    else rootSum += std::sqrt(meanVariance[t] * passes);  // S_t = n s^2 / n summed: per-pass variance
  }
  if (!(open > 0) || !std::isfinite(rootSum)) return 0;  // the stopped tiles alone exceed the target
  size_t marked = 0;
  for (size_t t = 0; t < grid.Tiles(); ++t) {
    if (grid.converged[t]) continue;
    const double needed = std::sqrt(meanVariance[t] * passes) * rootSum / open;  // n_t
    if (passes >= needed) grid.converged[t] = 1, ++marked;
    else nextNeeded = std::min(nextNeeded, needed);
  }
  if (marked > 0) {
    grid.convergedCount += marked;
    ++grid.version;
    compositor.StopTiles(grid);
  }
  return marked;
}

}  // namespace pbvr
