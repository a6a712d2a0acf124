// Images crossing the compositor's interface: per-pass packed fragments in, averaged float out.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pbvr {

// A view of `passes` packed z-buffers (node/kernels/FragmentPack.h), pixel-major: pass p of pixel i
// is fragments[i * passes + p]; row 0 = top.
struct FragmentBatch {
  int width = 0, height = 0, passes = 0;
  const uint64_t* fragments = nullptr;  // width * height * passes values
  size_t size() const { return size_t(width) * height * passes; }
};

// The averaged image: RGB composited over the background, A = fraction of passes with a particle.
struct AveragedImage {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 per pixel, row 0 = top
};

}  // namespace pbvr
