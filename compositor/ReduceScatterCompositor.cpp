// The default min-z strategy: a reduce-scatter of packed pixel-major fragments (direct sends, each
// owner merging into its own tile of its batch in place), so each rank holds the merged passes of one
// image tile (a contiguous pixel range), averages them, and MPI_Gatherv brings the averaged tiles to
// rank 0. A rank sends only the part of its non-empty pixel range (FragmentBatch) inside each other
// rank's tile, so empty image regions cost nothing; no rank receives whole images. Every rank knows
// every rank's ranges, so each tile's averaging and its part of the gather cover only the pixels
// some batch reached (the hull of the ranges inside the tile); rank 0 fills the rest with the
// background, as the averager would have (PassAverager::NoParticle).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "compositor/Compositor.h"
#include "common/HugePageBuffer.h"
#include "compositor/MinZMerge.h"
#include "compositor/PassAverager.h"
#include "compositor/VarianceOverRanks.h"

namespace pbvr {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class ReduceScatterCompositor final : public Compositor {
 public:
  ReduceScatterCompositor(MPI_Comm comm, int width, int height, std::array<double, 3> background)
      : comm_(comm), width_(width), height_(height), pixels_(size_t(width) * height) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    tile_ = (pixels_ + size_t(size_) - 1) / size_t(size_);
    mine_ = TileSize(rank_);
    averager_ = std::make_unique<PassAverager>(mine_, background);
    background_ = background;
    hulls_.assign(size_t(size_), {0, 0});
  }

  void AddPasses(const FragmentBatch& local) override {
    const double t0 = Now();
    const size_t passes = size_t(local.passes);
    if (size_ == 1) {  // one rank owns the whole image: nothing to merge
      averager_->Add(local.fragments, local.passes, local.epoch, local.First(), local.End());
      stats_.averageSeconds += Now() - t0;
      return;
    }
    // Pixel-major fragments: tile r is one contiguous range, so the batch is sent as it is.
    stats_.bytesSent += ReduceScatter(local, passes);
    const double t1 = Now();
    stats_.compositeSeconds += t1 - t0;
    const auto [a, b] = batchHull_;  // this tile's pixels that any rank's batch reached
    averager_->Add(local.fragments + TileFirst(rank_) * passes, int(passes), local.epoch, a - TileFirst(rank_),
                   b - TileFirst(rank_));
    stats_.averageSeconds += Now() - t1;
  }

  std::optional<AveragedImage> Finish() override {
    const double t0 = Now();
    AveragedImage img;
    img.width = width_;
    img.height = height_;
    if (size_ == 1) {  // the one tile is the image: no copy into fresh memory
      img.rgba = averager_->Finish();
      stats_.gatherSeconds += Now() - t0;
      return img;
    }
    // Each tile's covered hull; the whole tile where pixels differ in their pass counts (stopped
    // tiles), since rank 0 could not make another rank's background then.
    std::vector<int> counts(size_), displs(size_);
    for (int r = 0; r < size_; ++r) {
      const auto [a, b] = stopped_ ? std::pair<size_t, size_t>{TileFirst(r), TileFirst(r) + TileSize(r)} : hulls_[r];
      counts[r] = int(4 * (b - a));
      displs[r] = int(4 * a);
    }
    const auto [a, b] = std::pair<size_t, size_t>{size_t(displs[rank_]) / 4, size_t(displs[rank_] + counts[rank_]) / 4};
    std::vector<float> tile(4 * (b - a));
    averager_->FinishInto(a - TileFirst(rank_), b - TileFirst(rank_), tile.data());
    if (rank_ == 0) {
      img.rgba.resize(4 * pixels_);
      const std::array<float, 4> none = PassAverager::NoParticle(uint32_t(averager_->passes()), background_);
      const auto fill = [&](size_t from, size_t to) {  // pixels no rank's batch reached
        for (size_t i = from; i < to; ++i) std::copy(none.begin(), none.end(), img.rgba.begin() + 4 * i);
      };
      size_t next = 0;
      for (int r = 0; r < size_; ++r)
        if (counts[r] > 0) fill(next, size_t(displs[r]) / 4), next = size_t(displs[r] + counts[r]) / 4;
      fill(next, pixels_);
    }
    MPI_Gatherv(tile.data(), int(tile.size()), MPI_FLOAT, img.rgba.data(), counts.data(), displs.data(),
                MPI_FLOAT, 0, comm_);
    if (rank_ != 0) stats_.bytesSent += tile.size() * sizeof(float);
    stats_.gatherSeconds += Now() - t0;
    if (rank_ != 0) return std::nullopt;
    return img;
  }

  const CompositeStats& Stats() const override { return stats_; }

  void Reset() override {
    averager_->Reset();
    stats_ = CompositeStats{};
    hulls_.assign(size_t(size_), {0, 0});
    stopped_ = false;
  }

  double EstimatedError() override {
    return EstimatedErrorOverRanks(LocalVarianceTerms(), averager_.get(), pixels_, comm_);
  }
  VarianceTerms LocalVarianceTerms() const override {
    return mine_ > 0 ? averager_->LocalVarianceTerms() : VarianceTerms{};
  }
  size_t Pixels() const override { return pixels_; }

  void AddTileVariance(const TileGrid& grid, std::vector<double>& perTile) const override {
    if (mine_ > 0) averager_->AddMeanVarianceByTile(grid.TilesOf(TileFirst(rank_), mine_), perTile);
  }

  void StopTiles(const TileGrid& grid) override {
    stopped_ = stopped_ || grid.convergedCount > 0;  // the same grid on every rank
    if (mine_ > 0) averager_->Stop(grid.StoppedPixels(TileFirst(rank_), mine_));
  }

  void UseOpticalDepth(const uint64_t* depth) override {
    averager_->UseOpticalDepth(depth ? depth + TileFirst(rank_) : nullptr);
  }

 private:
  size_t TileFirst(int r) const { return std::min(pixels_, tile_ * size_t(r)); }
  size_t TileSize(int r) const { return std::min(pixels_, TileFirst(r) + tile_) - TileFirst(r); }

  // Pairwise rounds (round k: send to rank + k, receive from rank - k) of direct sends: each rank
  // sends each owner the part of its non-empty pixel range [First, End) in that owner's tile, the
  // ranges agreed first (MPI_Allgather). A part travels in chunks of at most kChunkBytes; the owner
  // receives them into two reused staging halves (one fills while the other is merged) and takes the
  // minimum into its own tile of `local`, in place. No buffer the size of a tile is touched fresh per
  // frame: in a VM, fresh memory costs a host page fault per page. Open MPI's own
  // MPI_Reduce_scatter(MPI_MIN) was much slower (docs/performance.md, Compositing).
  // Returns the bytes this rank sent to others.
  size_t ReduceScatter(const FragmentBatch& local, size_t passes) {
    uint64_t mineRange[2] = {local.First(), local.End()};
    std::vector<uint64_t> ranges(2 * size_t(size_));
    MPI_Allgather(mineRange, 2, MPI_UINT64_T, ranges.data(), 2, MPI_UINT64_T, comm_);
    auto part = [&](int from, int to) {  // pixels of rank `from`'s range inside tile `to`: [first, end)
      const size_t a = std::max<size_t>(ranges[2 * from], TileFirst(to));
      const size_t b = std::min<size_t>(ranges[2 * from + 1], TileFirst(to) + TileSize(to));
      return std::pair<size_t, size_t>{a, std::max(a, b)};
    };
    for (int t = 0; t < size_; ++t) {  // each tile's hull of the ranks' parts, and of the frame's batches
      std::pair<size_t, size_t> hull{SIZE_MAX, 0};
      for (int from = 0; from < size_; ++from)
        if (const auto [a, b] = part(from, t); a < b) hull = {std::min(hull.first, a), std::max(hull.second, b)};
      if (hull.first >= hull.second) hull = {TileFirst(t), TileFirst(t)};
      if (t == rank_) batchHull_ = hull;
      auto& frame = hulls_[size_t(t)];
      if (frame.first >= frame.second) frame = hull;
      else if (hull.first < hull.second) frame = {std::min(frame.first, hull.first), std::max(frame.second, hull.second)};
    }
    const size_t chunk = std::max<size_t>(1, kChunkBytes / (passes * sizeof(uint64_t)));  // pixels
    staging_.Reserve(2 * chunk * passes * sizeof(uint64_t));
    size_t sent = 0;
    std::vector<MPI_Request> sends;
    for (int k = 1; k < size_; ++k) {
      const int to = (rank_ + k) % size_, from = (rank_ + size_ - k) % size_;
      const auto [a, b] = part(rank_, to);
      sends.clear();
      for (size_t p = a; p < b; p += chunk)
        MPI_Isend(local.fragments + p * passes, int(std::min(chunk, b - p) * passes), MPI_UINT64_T, to, 0, comm_,
                  &sends.emplace_back());
      sent += b - a;
      MergeFrom(from, part(from, rank_), chunk, local.fragments, passes);
      MPI_Waitall(int(sends.size()), sends.data(), MPI_STATUSES_IGNORE);
    }
    return sent * passes * sizeof(uint64_t);
  }

  // Receives rank `from`'s part [c, d) of this tile chunk by chunk, merging each into `fragments`.
  void MergeFrom(int from, std::pair<size_t, size_t> cd, size_t chunk, uint64_t* fragments, size_t passes) {
    const auto [c, d] = cd;
    uint64_t* half[2] = {Staging(), Staging() + chunk * passes};
    MPI_Request pending = MPI_REQUEST_NULL;
    auto post = [&](size_t p, int h) {
      MPI_Irecv(half[h], int(std::min(chunk, d - p) * passes), MPI_UINT64_T, from, 0, comm_, &pending);
    };
    if (c < d) post(c, 0);
    for (size_t p = c, i = 0; p < d; p += chunk, ++i) {
      MPI_Wait(&pending, MPI_STATUS_IGNORE);
      if (p + chunk < d) post(p + chunk, int((i + 1) % 2));
      MinInto(half[i % 2], std::min(chunk, d - p) * passes, fragments + p * passes);
    }
  }

  static constexpr size_t kChunkBytes = size_t(1) << 20;
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1, width_, height_;
  size_t pixels_, tile_ = 0, mine_ = 0;
  std::unique_ptr<PassAverager> averager_;
  std::array<double, 3> background_{};
  // Pixels [first, end) of tile r that some batch of the frame reached (first = end: none), on every
  // rank; this tile's part of the last batch; whether any tile stopped (error-target tiles).
  std::vector<std::pair<size_t, size_t>> hulls_;
  std::pair<size_t, size_t> batchHull_{0, 0};
  bool stopped_ = false;
  uint64_t* Staging() const { return static_cast<uint64_t*>(staging_.data()); }
  HugePageBuffer staging_;  // two chunks of received fragments
  CompositeStats stats_;
};

}  // namespace

std::unique_ptr<Compositor> MakeReduceScatterCompositor(MPI_Comm comm, int width, int height,
                                                        std::array<double, 3> background) {
  return std::make_unique<ReduceScatterCompositor>(comm, width, height, background);
}

}  // namespace pbvr
