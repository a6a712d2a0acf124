// Images crossing the compositor's interface: per-pass packed fragments in, averaged float out.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

namespace pbvr {

// `passes` packed z-buffers (node/kernels/FragmentPack.h), pass-major, row 0 = top.
struct FragmentBatch {
  int width = 0, height = 0, passes = 0;
  std::vector<uint64_t> fragments;
};

// The averaged image: RGB composited over the background, A = fraction of passes with a particle.
struct AveragedImage {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 per pixel, row 0 = top
};

}  // namespace pbvr
