#include "node/MortonOrder.h"

#include <algorithm>
#include <array>
#include <limits>
#include <numeric>
#include <utility>

namespace pbvr {
namespace {

constexpr int kMortonBits = 21;  // per axis: 63-bit codes

// Spreads the low 21 bits of v so that bit i lands on bit 3i.
uint64_t SpreadBits(uint64_t v) {
  v &= 0x1FFFFF;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

uint64_t MortonCode(const std::array<uint64_t, 3>& q) {
  return SpreadBits(q[0]) | SpreadBits(q[1]) << 1 | SpreadBits(q[2]) << 2;
}

}  // namespace

std::vector<size_t> MortonOrder(const std::vector<double>& xyz) {
  const size_t n = xyz.size() / 3;
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::max());
  hi.fill(std::numeric_limits<double>::lowest());
  for (size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], xyz[3 * i + d]);
      hi[d] = std::max(hi[d], xyz[3 * i + d]);
    }
  // One scale for all axes (cubic Morton cells): a long mesh is first cut across its length.
  const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  const double top = double((1u << kMortonBits) - 1);
  const double scale = extent > 0 ? top / extent : 0.0;
  std::vector<std::pair<uint64_t, size_t>> keyed(n);  // (code, index): ties keep their input order
  for (size_t i = 0; i < n; ++i) {
    std::array<uint64_t, 3> q;
    for (int d = 0; d < 3; ++d) q[d] = uint64_t(std::clamp((xyz[3 * i + d] - lo[d]) * scale, 0.0, top));
    keyed[i] = {MortonCode(q), i};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
  return order;
}

}  // namespace pbvr
