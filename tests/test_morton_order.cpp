// MortonOrder (node/model/MortonOrder.h): the Z curve of a grid, ties in input order, and the order of
// sorted (code, index) pairs on random points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <utility>

#include "node/model/MortonOrder.h"

namespace pbvr {
namespace {

TEST(MortonOrder, VisitsA2x2x2GridAlongTheZCurve) {
  std::vector<double> xyz;
  for (int z = 1; z >= 0; --z)  // input order unlike the curve's
    for (int y = 1; y >= 0; --y)
      for (int x = 1; x >= 0; --x) xyz.insert(xyz.end(), {double(x), double(y), double(z)});
  const std::vector<size_t> order = MortonOrder(xyz);
  ASSERT_EQ(order.size(), 8u);
  for (size_t k = 0; k < 8; ++k) {  // curve position k: x = bit 0, y = bit 1, z = bit 2
    const size_t i = order[k];
    EXPECT_EQ(xyz[3 * i], double(k & 1)) << k;
    EXPECT_EQ(xyz[3 * i + 1], double((k >> 1) & 1)) << k;
    EXPECT_EQ(xyz[3 * i + 2], double((k >> 2) & 1)) << k;
  }
}

TEST(MortonOrder, TiesKeepTheirInputOrder) {
  std::vector<double> xyz;
  for (int i = 0; i < 50; ++i) xyz.insert(xyz.end(), {double(i % 2), 0.0, 0.0});  // two points, 25 copies each
  const std::vector<size_t> order = MortonOrder(xyz);
  ASSERT_EQ(order.size(), 50u);
  for (size_t k = 0; k < 25; ++k) {
    EXPECT_EQ(order[k], 2 * k);
    EXPECT_EQ(order[25 + k], 2 * k + 1);
  }
}

// Bit i of axis d at bit 3i + d, one bit at a time (the reference for the fast interleave).
uint64_t InterleavedBits(const uint64_t q[3]) {
  uint64_t code = 0;
  for (int i = 0; i < 21; ++i)
    for (int d = 0; d < 3; ++d) code |= ((q[d] >> i) & 1u) << (3 * i + d);
  return code;
}

// Points on the 2^21 grid, spanning it (quantisation is then exact), many sharing a code: the order
// must be that of sorting (code, index) pairs, for every digit of the 63-bit codes.
TEST(MortonOrder, MatchesSortedCodeIndexPairsOnTheFullGrid) {
  std::mt19937_64 rng(7);
  const uint64_t top = (1u << 21) - 1;
  std::vector<double> xyz = {0, 0, 0, double(top), double(top), double(top)};
  for (int i = 0; i < 20000; ++i) {
    const uint64_t mask = i % 3 == 0 ? 0x7 : top;  // a third in an 8-cell corner: many ties
    for (int d = 0; d < 3; ++d) xyz.push_back(double(rng() & mask));
  }
  const size_t n = xyz.size() / 3;
  std::vector<std::pair<uint64_t, size_t>> expected(n);
  for (size_t i = 0; i < n; ++i) {
    const uint64_t q[3] = {uint64_t(xyz[3 * i]), uint64_t(xyz[3 * i + 1]), uint64_t(xyz[3 * i + 2])};
    expected[i] = {InterleavedBits(q), i};
  }
  std::sort(expected.begin(), expected.end());
  const std::vector<size_t> order = MortonOrder(xyz);
  ASSERT_EQ(order.size(), n);
  for (size_t k = 0; k < n; ++k) ASSERT_EQ(order[k], expected[k].second) << k;
}

}  // namespace
}  // namespace pbvr
