// Error-target mode's converged tiles (render.converged_tiles; issue 21). The frame's estimate is
//   E^2 = 255^2 / M * sum over pixels i and RGB of s^2_i / n_i
// (M pixels, s^2_i the unbiased sample variance over pixel i's own n_i passes: Compositor::
// EstimatedError), and the frame stops once E <= target. Each pass costs about the same for every
// tile, so the passes that reach the target soonest are Neyman's allocation: tile t, whose pixels'
// per-pass variances sum to S_t, needs n_t = sqrt(S_t) * sum_u sqrt(S_u) / B passes, where B =
// M (target / 255)^2 less what the tiles already stopped contribute (sum over the open tiles u).
// A tile whose passes reach its n_t (estimated from its passes so far, after at least
// kMinTilePasses) stops as a whole: a tile of low variance after fewer passes than the frame, a
// tile of high variance never before the frame. Its pixels keep the mean of the passes they had
// (every pass an unbiased PBVR image, so each such mean is too for its pass count), they add their
// fixed s^2_i / n_i to the frame's estimate, and its cells take no more visits
// (node/device/TileSkip.h). With equal S_t every n_t is the frame's own pass count: nothing stops early.
#pragma once
#include <cstddef>

#include <mpi.h>

#include "common/TileGrid.h"
#include "compositor/Compositor.h"

namespace pbvr {

// Fewer passes give a tile's variance estimate too much spread to stop on.
constexpr int kMinTilePasses = 32;

// After `passes` passes of the open tiles: marks (and stops in `compositor`) the open tiles whose
// passes reached their share n_t of the allocation for `target`. Collective (one MPI_Allreduce of
// the per-tile sums); the same tiles on every rank. Returns how many it marked; `nextNeeded`: the
// smallest n_t of the tiles left open (infinity where none or where the target is out of reach),
// so that the next batch can end where the next tile stops.
size_t MarkConvergedTiles(Compositor& compositor, TileGrid& grid, double target, int passes, MPI_Comm comm,
                          double& nextNeeded);

}  // namespace pbvr
