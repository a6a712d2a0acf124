// The default min-z strategy: a reduce-scatter of packed pixel-major fragments (direct send with
// MPI_Alltoallv, then a local min), so each rank receives the merged passes of one image tile (a
// contiguous pixel range), averages them, and MPI_Gatherv brings the averaged tiles to rank 0. A rank
// sends only the part of its non-empty pixel range (FragmentBatch) inside each other rank's tile, so
// empty image regions cost nothing; no rank receives whole images.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "compositor/Compositor.h"
#include "compositor/HugePageBuffer.h"
#include "compositor/MinZMerge.h"
#include "compositor/PassAverager.h"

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
  }

  void AddPasses(const FragmentBatch& local) override {
    const double t0 = Now();
    const size_t passes = size_t(local.passes);
    if (size_ == 1) {  // one rank owns the whole image: nothing to merge
      averager_->Add(local.fragments, local.passes);
      stats_.averageSeconds += Now() - t0;
      return;
    }
    // Pixel-major fragments: tile r is one contiguous range, so the batch is sent as it is.
    stats_.bytesSent += ReduceScatter(local, passes);
    const double t1 = Now();
    stats_.compositeSeconds += t1 - t0;
    averager_->Add(Recv(), int(passes));
    stats_.averageSeconds += Now() - t1;
  }

  std::optional<AveragedImage> Finish() override {
    const double t0 = Now();
    std::vector<float> tile = averager_->Finish();
    std::vector<int> counts(size_), displs(size_);
    for (int r = 0; r < size_; ++r) {
      const size_t first = std::min(pixels_, tile_ * size_t(r));
      counts[r] = int(4 * (std::min(pixels_, first + tile_) - first));
      displs[r] = int(4 * first);
    }
    AveragedImage img;
    if (rank_ == 0) {
      img.width = width_;
      img.height = height_;
      img.rgba.resize(4 * pixels_);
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
  }

  double EstimatedError() override {
    double local = mine_ > 0 ? averager_->SumOfMeanVariance() : 0.0, total = 0;
    MPI_Allreduce(&local, &total, 1, MPI_DOUBLE, MPI_SUM, comm_);
    return 255.0 * std::sqrt(total / double(pixels_));
  }

 private:
  size_t TileFirst(int r) const { return std::min(pixels_, tile_ * size_t(r)); }
  size_t TileSize(int r) const { return std::min(pixels_, TileFirst(r) + tile_) - TileFirst(r); }

  // Direct send: every rank sends each owner the part of its non-empty pixel range [First, End) in
  // that owner's tile (MPI_Alltoallv, counted in pixels of `passes` fragments); the ranges are agreed
  // first (MPI_Allgather). The first other rank with a part sends it straight to its place in the
  // merged tile, the rest land past the tile; the owner fills the tile's other pixels with empty
  // fragments and takes the minimum with its own part and the rest (with 2 ranks: no extra buffer,
  // one fresh buffer less per process, whose first touch costs more than the merge here).
  // Open MPI's own MPI_Reduce_scatter(MPI_MIN) measured 20x slower here (0.7 s vs 0.03 s for 2 x 100 MB).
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
    MPI_Datatype pixel;
    MPI_Type_contiguous(int(passes), MPI_UINT64_T, &pixel);
    MPI_Type_commit(&pixel);
    std::vector<int> sendCount(size_), sendAt(size_), recvCount(size_), recvAt(size_);
    const size_t first = TileFirst(rank_);
    size_t sent = 0, past = mine_;  // pixels: received parts after the first go past the tile
    int direct = -1;                 // the rank whose part is received in place
    for (int r = 0; r < size_; ++r) {  // this rank's own part is merged from where it lies, not sent
      if (r == rank_) continue;
      const auto [a, b] = part(rank_, r);
      sendCount[r] = int(b - a);
      sendAt[r] = int(a);
      sent += b - a;
      const auto [c, d] = part(r, rank_);
      recvCount[r] = int(d - c);
      if (d > c && direct < 0) {
        direct = r;
        recvAt[r] = int(c - first);
      } else {
        recvAt[r] = int(past);
        past += d - c;
      }
    }
    recv_.Reserve(past * passes * sizeof(uint64_t));
    uint64_t* out = Recv();
    MPI_Alltoallv(local.fragments, sendCount.data(), sendAt.data(), pixel, out, recvCount.data(), recvAt.data(), pixel,
                  comm_);
    MPI_Type_free(&pixel);
    const size_t c0 = direct < 0 ? 0 : size_t(recvAt[direct]), c1 = direct < 0 ? 0 : c0 + size_t(recvCount[direct]);
    std::fill(out, out + c0 * passes, kEmptyFragment);
    std::fill(out + c1 * passes, out + mine_ * passes, kEmptyFragment);
    for (int r = 0; r < size_; ++r) {
      if (r == direct) continue;
      const auto [c, d] = part(r, rank_);
      const uint64_t* from = r == rank_ ? local.fragments + c * passes : out + size_t(recvAt[r]) * passes;
      MinInto(from, (d - c) * passes, out + (c - first) * passes);
    }
    return sent * passes * sizeof(uint64_t);
  }

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1, width_, height_;
  size_t pixels_, tile_ = 0, mine_ = 0;
  std::unique_ptr<PassAverager> averager_;
  uint64_t* Recv() const { return static_cast<uint64_t*>(recv_.data()); }
  HugePageBuffer recv_;  // this rank's merged tile, then the other ranks' parts of it but the first
  CompositeStats stats_;
};

}  // namespace

std::unique_ptr<Compositor> MakeReduceScatterCompositor(MPI_Comm comm, int width, int height,
                                                        std::array<double, 3> background) {
  return std::make_unique<ReduceScatterCompositor>(comm, width, height, background);
}

}  // namespace pbvr
