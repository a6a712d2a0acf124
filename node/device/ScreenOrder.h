// The order in which a view's plan visits its cells: by the screen tile of each cell's projected
// centre, tiles along a 2D Morton curve (cells in one tile keep their Morton order in 3D). The cells
// behind one another along the rays of a tile then run one after another, so the z-buffer lines of
// the tile's pixels (all passes of a batch; the z-buffers are pixel-major) are still cached when
// the next cell's particles test them. Depth tests are a min, so the order never changes an image.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

namespace pbvr {

constexpr int kScreenTilePixels = 16;  // the side of a tile

// Bits per axis of the tile coordinates of a width x height image.
inline int ScreenTileBits(int width, int height) {
  const int tiles = std::max((width + kScreenTilePixels - 1) / kScreenTilePixels,
                             (height + kScreenTilePixels - 1) / kScreenTilePixels);
  int bits = 0;
  while ((1 << bits) < tiles) ++bits;
  return bits;
}

// The Morton index of the tile holding screen point (sx, sy), clamped into the image (a cell
// crossing the near plane has no meaningful centre: any tile will do).
inline uint32_t ScreenTileKey(float sx, float sy, int width, int height, int bits) {
  const float x = sx >= 0.0f ? std::min(sx, float(width - 1)) : 0.0f;  // NaN: 0
  const float y = sy >= 0.0f ? std::min(sy, float(height - 1)) : 0.0f;
  const uint32_t tx = uint32_t(x) / kScreenTilePixels, ty = uint32_t(y) / kScreenTilePixels;
  uint32_t key = 0;
  for (int b = 0; b < bits; ++b) key |= ((tx >> b) & 1u) << (2 * b) | ((ty >> b) & 1u) << (2 * b + 1);
  return key;
}

// The indices 0 .. key.size() - 1 sorted by key, stably (counting sort; keys < 4^bits).
inline std::vector<uint32_t> OrderByKey(const std::vector<uint32_t>& key, int bits) {
  std::vector<uint32_t> start((size_t(1) << (2 * bits)) + 1, 0);
  for (uint32_t k : key) ++start[k + 1];
  for (size_t i = 1; i < start.size(); ++i) start[i] += start[i - 1];
  std::vector<uint32_t> order(key.size());
  for (size_t i = 0; i < key.size(); ++i) order[start[key[i]]++] = uint32_t(i);
  return order;
}

}  // namespace pbvr
