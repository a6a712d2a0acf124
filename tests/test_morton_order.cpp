// MortonOrder (node/MortonOrder.h): the Z curve of a grid, and ties in input order.
#include <gtest/gtest.h>

#include <algorithm>

#include "node/MortonOrder.h"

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

}  // namespace
}  // namespace pbvr
