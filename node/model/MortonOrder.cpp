#include "node/model/MortonOrder.h"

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

// Indices 0..n-1 ordered by key, ties in index order (what sorting (key, index) pairs gives): an LSD
// radix sort, 11 bits per pass, skipping digits that all keys share.
std::vector<size_t> OrderByKey(const std::vector<uint64_t>& key) {
  const size_t n = key.size();
  std::vector<size_t> order(n), next(n);
  std::iota(order.begin(), order.end(), size_t(0));
  constexpr int kDigitBits = 11;
  constexpr size_t kBuckets = size_t(1) << kDigitBits;
  std::vector<size_t> count(kBuckets);
  for (int shift = 0; shift < 3 * kMortonBits; shift += kDigitBits) {
    std::fill(count.begin(), count.end(), size_t(0));
    for (size_t i = 0; i < n; ++i) ++count[(key[i] >> shift) & (kBuckets - 1)];
    if (n == 0 || count[(key[0] >> shift) & (kBuckets - 1)] == n) continue;  // one digit value: order kept
    for (size_t b = 0, sum = 0; b < kBuckets; ++b) sum += std::exchange(count[b], sum);
    for (size_t i : order) next[count[(key[i] >> shift) & (kBuckets - 1)]++] = i;
    order.swap(next);
  }
  return order;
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
  std::vector<uint64_t> code(n);
  for (size_t i = 0; i < n; ++i) {
    std::array<uint64_t, 3> q;
    for (int d = 0; d < 3; ++d) q[d] = uint64_t(std::clamp((xyz[3 * i + d] - lo[d]) * scale, 0.0, top));
    code[i] = MortonCode(q);
  }
  return OrderByKey(code);
}

}  // namespace pbvr
