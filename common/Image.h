// Images crossing the compositor's interface: per-pass packed fragments in, averaged float out.
#pragma once
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pbvr/Image.hpp"

namespace pbvr {

// A pixel with no particle in a pass (= PBVR_EMPTY_FRAGMENT): the largest value, so min-z ignores it.
constexpr uint64_t kEmptyFragment = ~uint64_t(0);
constexpr uint32_t kFragmentEpochs = 4;  // = PBVR_FRAGMENT_EPOCHS

// Whether f is a particle of the batch of epoch e: tagged 3 - e on top (the kernel's EpochTag,
// node/device/kernels/FragmentPack.h), not by one of the earlier batches since the last fill, and its high
// word not all ones below the tag (the empty fragment; only a NaN depth has its key's top 30 bits
// set). One 32-bit subtraction and compare, so the averager's loop stays vectorised.
inline bool FragmentOfEpoch(uint64_t f, uint32_t e) {
  constexpr uint32_t kBelowTag = (uint32_t(1) << 30) - 1;
  return uint32_t(f >> 32) - ((kFragmentEpochs - 1 - e) << 30) < kBelowTag;
}

// A view of `passes` packed z-buffers (node/device/kernels/FragmentPack.h), pixel-major: pass p of pixel i
// is fragments[i * passes + p]; row 0 = top. A value is a particle of this batch where it carries
// the batch's epoch tag (FragmentOfEpoch), else no particle (empty, or older and larger: min-z keeps
// the batch's own). Pixels outside [firstPixel, endPixel) hold no particle of the batch (the
// compositor does not send them). Compositing may overwrite the fragments: the reduce-scatter
// merges the other ranks' passes into this rank's tile in place. Every rank's batch of the same
// passes has the same epoch.
struct FragmentBatch {
  int width = 0, height = 0, passes = 0;
  uint64_t* fragments = nullptr;  // width * height * passes values
  uint32_t epoch = 0;             // 0 to 3: batches since the z-buffers were last emptied
  size_t firstPixel = 0, endPixel = SIZE_MAX;  // clamped to the image; SIZE_MAX: up to the last pixel
  size_t size() const { return size_t(width) * height * passes; }
  size_t pixels() const { return size_t(width) * height; }
  size_t First() const { return std::min(firstPixel, pixels()); }
  size_t End() const { return std::max(First(), std::min(endPixel, pixels())); }
};

// The averaged image (pbvr/Image.hpp): RGB composited over the background, A = fraction of passes
// with a particle.
using AveragedImage = Image;

}  // namespace pbvr
