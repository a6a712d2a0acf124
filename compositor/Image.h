// Images crossing the compositor's interface: per-pass packed fragments in, averaged float out.
#pragma once
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

// A pixel with no particle in a pass (= PBVR_EMPTY_FRAGMENT): the largest value, so min-z ignores it.
constexpr uint64_t kEmptyFragment = ~uint64_t(0);

// A view of `passes` packed z-buffers (node/kernels/FragmentPack.h), pixel-major: pass p of pixel i
// is fragments[i * passes + p]; row 0 = top. Pixels outside [firstPixel, endPixel) hold only empty
// fragments (the compositor does not send them). Compositing may overwrite the fragments: the
// reduce-scatter merges the other ranks' passes into this rank's tile in place.
struct FragmentBatch {
  int width = 0, height = 0, passes = 0;
  uint64_t* fragments = nullptr;  // width * height * passes values
  size_t firstPixel = 0, endPixel = SIZE_MAX;  // clamped to the image; SIZE_MAX: up to the last pixel
  size_t size() const { return size_t(width) * height * passes; }
  size_t pixels() const { return size_t(width) * height; }
  size_t First() const { return std::min(firstPixel, pixels()); }
  size_t End() const { return std::max(First(), std::min(endPixel, pixels())); }
};

// The averaged image: RGB composited over the background, A = fraction of passes with a particle.
struct AveragedImage {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 per pixel, row 0 = top
};

}  // namespace pbvr
