// The local step of min-z compositing: the element-wise minimum of P received copies of one tile of
// packed fragments (depth in the high bits, so min is the z-test).
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace pbvr {

// out[i] = min(out[i], in[i]) for i < n.
inline void MinInto(const uint64_t* in, size_t n, uint64_t* out) {
  for (size_t i = 0; i < n; ++i) out[i] = std::min(out[i], in[i]);
}

// out[i] = min over k < copies of in[k * n + i].
inline void MergeMinZ(const uint64_t* in, int copies, size_t n, uint64_t* out) {
  std::copy(in, in + n, out);
  for (int k = 1; k < copies; ++k) {
    const uint64_t* other = in + size_t(k) * n;
    for (size_t i = 0; i < n; ++i) out[i] = std::min(out[i], other[i]);
  }
}

}  // namespace pbvr
