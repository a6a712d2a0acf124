#include "node/WorkBalance.h"

#include <algorithm>
#include <vector>

#include "node/CellRanges.h"

namespace pbvr {

std::pair<int64_t, int64_t> CellRangeByWork(const MeshPartition& whole, const TransferFunction& tf, int subdivide,
                                            int rank, int ranks) {
  const int64_t n = whole.CellCount();
  const CellRanges ranges = ComputeCellRanges(whole);
  std::vector<double> prefix(size_t(n) + 1, 0.0);
  for (int64_t c = 0; c < n; ++c) {
    const float lo = ranges.lo[size_t(c)], hi = ranges.hi[size_t(c)];
    double work = kCulledCellWork;
    if (tf.MayBeVisible(lo, hi) && tf.MaxTau(lo, hi) > 0)
      work = whole.kinds[c] == kTetra ? double(int64_t(1) << (3 * subdivide)) : 1.0;
    prefix[size_t(c) + 1] = prefix[size_t(c)] + work;
  }
  auto cut = [&](int r) -> int64_t {
    if (r <= 0) return 0;
    if (r >= ranks) return n;
    const double target = prefix.back() * r / ranks;
    return int64_t(std::lower_bound(prefix.begin(), prefix.end(), target) - prefix.begin());
  };
  return {std::min(cut(rank), n), std::min(cut(rank + 1), n)};
}

}  // namespace pbvr
