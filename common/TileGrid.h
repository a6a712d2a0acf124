// Error-target mode's square image tiles (render.converged_tiles; issue 21): which tiles have
// converged, i.e. take no further passes. Row-major over the fine image; edge tiles are smaller.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

struct TileGrid {
  int width = 0, height = 0, tile = 0, tilesX = 0, tilesY = 0;
  std::vector<uint8_t> converged;  // per tile: 1 = takes no further passes
  uint64_t version = 0;            // bumped whenever `converged` changes; unique over a session's
                                   // frames (the session starts each frame's grid at frame << 32)
  size_t convergedCount = 0;

  TileGrid() = default;
  TileGrid(int w, int h, int t)
      : width(w), height(h), tile(t), tilesX((w + t - 1) / t), tilesY((h + t - 1) / t),
        converged(size_t(tilesX) * tilesY, 0) {}
  size_t Tiles() const { return converged.size(); }
  uint32_t TileOf(size_t pixel) const {
    return uint32_t((pixel / size_t(width)) / size_t(tile) * size_t(tilesX) + (pixel % size_t(width)) / size_t(tile));
  }
  size_t PixelsIn(size_t t) const {
    const int tx = int(t % size_t(tilesX)), ty = int(t / size_t(tilesX));
    return size_t(std::min(tile, width - tx * tile)) * size_t(std::min(tile, height - ty * tile));
  }
  // Tile of each pixel in [first, first + count).
  std::vector<uint32_t> TilesOf(size_t first, size_t count) const {
    std::vector<uint32_t> t(count);
    for (size_t i = 0; i < count; ++i) t[i] = TileOf(first + i);
    return t;
  }
  // 1 for each pixel in [first, first + count) of a converged tile.
  std::vector<uint8_t> StoppedPixels(size_t first, size_t count) const {
    std::vector<uint8_t> s(count);
    for (size_t i = 0; i < count; ++i) s[i] = converged[TileOf(first + i)];
    return s;
  }
};

}  // namespace pbvr
