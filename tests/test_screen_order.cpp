// ScreenOrder (node/device/ScreenOrder.h): the tile key is the Morton index of the tile (x in the even
// bits, y in the odd), clamped into the image; the counting sort is std::stable_sort's order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "node/device/ScreenOrder.h"

namespace pbvr {
namespace {

TEST(ScreenOrder, TileKeyIsTheTilesMortonIndexClampedIntoTheImage) {
  const int w = 512, h = 300, bits = ScreenTileBits(w, h);
  EXPECT_EQ(bits, 5);  // 32 x 19 tiles of 16 px
  const float t = float(kScreenTilePixels);
  EXPECT_EQ(ScreenTileKey(0.5f, 0.5f, w, h, bits), 0u);
  EXPECT_EQ(ScreenTileKey(t, 0.0f, w, h, bits), 1u);         // tile (1, 0)
  EXPECT_EQ(ScreenTileKey(0.0f, t, w, h, bits), 2u);         // tile (0, 1)
  EXPECT_EQ(ScreenTileKey(t, t, w, h, bits), 3u);            // tile (1, 1)
  EXPECT_EQ(ScreenTileKey(2 * t, 0.0f, w, h, bits), 4u);     // tile (2, 0)
  EXPECT_EQ(ScreenTileKey(3 * t + 5, 2 * t + 1, w, h, bits), 1u + 4u + 8u);  // (3, 2): x 0b11, y 0b10
  EXPECT_EQ(ScreenTileKey(-7.0f, NAN, w, h, bits), 0u);      // below the image and NaN: tile 0
  const uint32_t last = ScreenTileKey(float(w - 1), float(h - 1), w, h, bits);
  EXPECT_EQ(ScreenTileKey(1e9f, INFINITY, w, h, bits), last);  // past the image: its last tile
  EXPECT_LT(last, 1u << (2 * bits));
}

TEST(ScreenOrder, OrderByKeyIsTheStableSortByKey) {
  std::mt19937 rng(20261220);
  for (int bits : {0, 1, 3, 6}) {
    std::vector<uint32_t> key(5000);
    for (uint32_t& k : key) k = uint32_t(rng() % (1u << (2 * bits)));
    std::vector<uint32_t> want(key.size());
    for (size_t i = 0; i < want.size(); ++i) want[i] = uint32_t(i);
    std::stable_sort(want.begin(), want.end(), [&](uint32_t a, uint32_t b) { return key[a] < key[b]; });
    EXPECT_EQ(OrderByKey(key, bits), want) << "bits " << bits;
  }
  EXPECT_TRUE(OrderByKey({}, 4).empty());
}

}  // namespace
}  // namespace pbvr
