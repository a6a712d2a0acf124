// A fragment is 64 bits: a sortable depth key in the high word, 30-bit RGB (10 bits each, dithered)
// in the low word. Unsigned min is then the depth test, with deterministic ties.
#ifndef PBVR_FRAGMENT_PACK_H
#define PBVR_FRAGMENT_PACK_H
#include "Portable.h"

#define PBVR_EMPTY_FRAGMENT 0xFFFFFFFFFFFFFFFFul

// Float bits mapped so unsigned order equals numeric order (negative depths too).
PBVR_FN pbvr_u32 DepthKey(float z) {
  pbvr_u32 b = as_uint(z);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}

// floor(c * 1023 + u), u uniform in [0,1): an unbiased 10-bit quantization of c in [0,1].
PBVR_FN pbvr_u32 Quantize10(float c, float u) {
  float q = floor(c * 1023.0f + u);
  return (pbvr_u32)fmin(fmax(q, 0.0f), 1023.0f);
}

PBVR_FN pbvr_u64 PackFragment(float depth, pbvr_u32 r, pbvr_u32 g, pbvr_u32 b) {
  return ((pbvr_u64)DepthKey(depth) << 32) | (pbvr_u64)((r << 20) | (g << 10) | b);
}

PBVR_FN float FragmentChannel(pbvr_u64 f, int c) {
  return (float)((pbvr_u32)(f >> (20 - 10 * c)) & 1023u) * (1.0f / 1023.0f);
}

#endif
