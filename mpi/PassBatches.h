// How a frame's passes are cut into batches: each batch is one visit of every cell, and its
// z-buffers (one per pass) must fit the batch memory.
#pragma once
#include <algorithm>
#include <cstdint>

namespace pbvr {

// Passes per batch for `passes` passes when `budget` passes fit the batch memory: batches of equal
// size, and one batch fewer where that takes at most 1/8 more memory (49 passes at a budget of 16:
// 3 batches of 17, not 16 + 16 + 16 + 1), since a visit costs more than a few passes.
inline uint32_t PassesPerBatch(uint32_t passes, uint32_t budget) {
  passes = std::max<uint32_t>(passes, 1);
  budget = std::clamp<uint32_t>(budget, 1, passes);
  uint32_t batches = (passes + budget - 1) / budget;
  const uint32_t stretched = budget + budget / 8;
  if (batches > 1 && (passes + batches - 2) / (batches - 1) <= stretched) --batches;
  return (passes + batches - 1) / batches;
}

}  // namespace pbvr
