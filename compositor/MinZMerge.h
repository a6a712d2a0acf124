// The local step of min-z compositing: the element-wise minimum of received copies of (parts of) one
// tile of packed fragments (batch tag and depth in the high bits, so min is the z-test).
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace pbvr {

// out[i] = min(out[i], in[i]) for i < n.
inline void MinInto(const uint64_t* in, size_t n, uint64_t* out) {
  for (size_t i = 0; i < n; ++i) out[i] = std::min(out[i], in[i]);
}

}  // namespace pbvr
