// The naive min-z strategy: packed (tag, depth, colour) fragments reduced with MPI_MIN on rank 0.
#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>

#include "compositor/Compositor.h"
#include "compositor/PassAverager.h"
#include "compositor/VarianceOverRanks.h"

namespace pbvr {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class ReduceToRootCompositor final : public Compositor {
 public:
  ReduceToRootCompositor(MPI_Comm comm, int width, int height, std::array<double, 3> background)
      : comm_(comm), width_(width), height_(height), pixels_(size_t(width) * height),
        averager_(pixels_, background) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }

  void AddPasses(const FragmentBatch& local) override {
    double t0 = Now();
    const uint64_t* merged = local.fragments;
    if (size_ > 1) {
      const size_t n = local.size();
      if (rank_ == 0) buffer_.resize(n);
      for (size_t off = 0; off < n; off += size_t(INT_MAX)) {
        int chunk = int(std::min(n - off, size_t(INT_MAX)));
        MPI_Reduce(local.fragments + off, rank_ == 0 ? buffer_.data() + off : nullptr, chunk,
                   MPI_UINT64_T, MPI_MIN, 0, comm_);
      }
      if (rank_ != 0) stats_.bytesSent += n * sizeof(uint64_t);
      merged = buffer_.data();
    }
    double t1 = Now();
    stats_.compositeSeconds += t1 - t0;
    if (rank_ == 0) averager_.Add(merged, local.passes, local.epoch);
    stats_.averageSeconds += Now() - t1;
  }

  std::optional<AveragedImage> Finish() override {
    if (rank_ != 0) return std::nullopt;
    AveragedImage img;
    img.width = width_;
    img.height = height_;
    img.rgba = averager_.Finish();
    return img;
  }

  const CompositeStats& Stats() const override { return stats_; }

  void Reset() override {
    averager_.Reset();
    stats_ = CompositeStats{};
  }

  double EstimatedError() override {
    return EstimatedErrorOverRanks(LocalVarianceTerms(), rank_ == 0 ? &averager_ : nullptr, pixels_, comm_);
  }
  VarianceTerms LocalVarianceTerms() const override {
    return rank_ == 0 ? averager_.LocalVarianceTerms() : VarianceTerms{};
  }
  size_t Pixels() const override { return pixels_; }

  void AddTileVariance(const TileGrid& grid, std::vector<double>& perTile) const override {
    if (rank_ == 0) averager_.AddMeanVarianceByTile(grid.TilesOf(0, pixels_), perTile);
  }

  void StopTiles(const TileGrid& grid) override {
    if (rank_ == 0) averager_.Stop(grid.StoppedPixels(0, pixels_));
  }

  void UseOpticalDepth(const uint64_t* depth) override {
    averager_.UseOpticalDepth(depth);
  }

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1, width_, height_;
  size_t pixels_;
  PassAverager averager_;
  std::vector<uint64_t> buffer_;
  CompositeStats stats_;
};

}  // namespace

std::unique_ptr<Compositor> MakeReduceToRootCompositor(MPI_Comm comm, int width, int height,
                                                       std::array<double, 3> background) {
  return std::make_unique<ReduceToRootCompositor>(comm, width, height, background);
}

}  // namespace pbvr
