// How a frame's passes are cut into batches: each batch is one visit of every cell, and its
// z-buffers (one per pass) must fit the batch memory.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

#include "node/device/DeviceMath.h"  // PBVR_PASS_BLOCK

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

// The batches of passes [first, first + passes) when `budget` passes fit the batch memory: as many
// as PassesPerBatch gives, each ending on a block of PBVR_PASS_BLOCK passes where it can (moved
// forward within the budget, else back if the batches left can still take the rest), since a batch
// within one block is enumerated once per cell and its cells without candidates are skipped before
// they load (100 passes: 64 + 36 rather than 50 + 50). Never more than max(budget, PassesPerBatch)
// passes per batch.
inline std::vector<uint32_t> CutPasses(uint32_t first, uint32_t passes, uint32_t budget) {
  passes = std::max<uint32_t>(passes, 1);
  const uint32_t even = PassesPerBatch(passes, budget);
  const uint32_t cap = std::max(even, std::clamp<uint32_t>(budget, 1, passes));
  const uint32_t block = PBVR_PASS_BLOCK;
  std::vector<uint32_t> batches;
  for (uint32_t left = (passes + even - 1) / even, rest = passes; left > 0; --left) {
    uint32_t n = (rest + left - 1) / left;  // the rest split evenly
    const uint64_t end = uint64_t(first) + n, up = (end + block - 1) / block * block, down = end / block * block;
    if (left > 1 && end % block != 0) {
      if (up - first <= cap && up - first < rest) n = uint32_t(up - first);
      else if (down > first && rest - (down - first) <= uint64_t(left - 1) * cap) n = uint32_t(down - first);
    }
    batches.push_back(n);
    first += n;
    rest -= n;
  }
  return batches;
}

}  // namespace pbvr
