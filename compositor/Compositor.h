// IceT-style compositing interface: each rank's per-pass fragment images in, the averaged image
// out on rank 0, over a communicator. Strategies are swappable behind it.
#pragma once
#include <array>
#include <cmath>
#include <memory>
#include <optional>

#include <mpi.h>

#include "common/Image.h"
#include "common/TileGrid.h"
#include "compositor/VarianceTerms.h"

namespace pbvr {

struct CompositeStats {
  double compositeSeconds = 0, averageSeconds = 0, gatherSeconds = 0;
  uint64_t bytesSent = 0;
};

class Compositor {
 public:
  virtual ~Compositor() = default;
  // Min-z merges `local` with the other ranks' batches of the same passes and accumulates them.
  // Collective over the communicator.
  virtual void AddPasses(const FragmentBatch& local) = 0;
  // The averaged image on rank 0 (nullopt elsewhere). Collective.
  virtual std::optional<AveragedImage> Finish() = 0;
  virtual const CompositeStats& Stats() const = 0;
  // Starts a new image (the next frame): no passes, zero stats; buffers are kept. Local.
  virtual void Reset() = 0;
  // Expected eq. 17 error (0-255) of the current average against its converged image, from the
  // per-pixel variance over the passes so far. Collective (one MPI_Allreduce of the ranks'
  // VarianceTerms); the same value on every rank, for any rank count.
  virtual double EstimatedError() = 0;
  // This rank's terms of EstimatedError's sum over the ranks (local), so that a caller can carry
  // them in a collective of its own: EstimatedError() = ErrorOfVarianceSum((sum of the terms).Total(),
  // Pixels()).
  virtual VarianceTerms LocalVarianceTerms() const = 0;
  virtual size_t Pixels() const = 0;
  // Error-target tiles: adds, per tile of `grid`, the sum over this rank's pixels of Var(pixel
  // mean) (RGB, 0-1 scale) into perTile (grid.Tiles() entries), the pool that the last
  // EstimatedError summed over the ranks given to the pixels without a variance of their own
  // (VarianceTerms.h). Local: sum over ranks to get a tile's.
  virtual void AddTileVariance(const TileGrid& grid, std::vector<double>& perTile) const = 0;
  // The pixels of grid's converged tiles take no further passes (PassAverager::Stop). Local.
  virtual void StopTiles(const TileGrid& grid) = 0;
  // render.opacity "rays": the whole image's optical depth (OpticalDepthImage::sum, one per pixel,
  // the same on every rank, alive until Reset), so that the error estimates above are those of the
  // opacity-corrected image (PassAverager::UseOpticalDepth); nullptr: the passes' own. Local.
  virtual void UseOpticalDepth(const uint64_t* depth) = 0;
};

// The default: a reduce-scatter (direct send, local min) into per-rank tiles, tile averaging, MPI_Gatherv.
std::unique_ptr<Compositor> MakeReduceScatterCompositor(MPI_Comm comm, int width, int height,
                                                        std::array<double, 3> background);

// The naive strategy: MPI_Reduce(MPI_MIN) of whole fragment images to rank 0, which averages.
std::unique_ptr<Compositor> MakeReduceToRootCompositor(MPI_Comm comm, int width, int height,
                                                       std::array<double, 3> background);

}  // namespace pbvr
