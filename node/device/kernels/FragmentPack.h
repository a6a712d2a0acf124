// A fragment is 64 bits: a 2-bit batch tag on top, a sortable 32-bit depth key below it, 30-bit RGB
// (10 bits each, dithered) at the bottom. Unsigned min is then the depth test, with deterministic
// ties. The tag lets reused z-buffers skip their emptying for 3 of 4 batches: the batch of epoch e
// (0-3 since the last fill) tags its fragments 3 - e, so they beat every older batch's and the
// averager counts only its own (FragmentOfEpoch, common/Image.h).
#ifndef PBVR_FRAGMENT_PACK_H
#define PBVR_FRAGMENT_PACK_H
#include "Portable.h"

#define PBVR_EMPTY_FRAGMENT 0xFFFFFFFFFFFFFFFFul
#define PBVR_FRAGMENT_EPOCHS 4  // batches between fills of a reused z-buffer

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

// The tag bits of epoch e (0 <= e < PBVR_FRAGMENT_EPOCHS).
PBVR_FN pbvr_u64 EpochTag(pbvr_u32 e) { return (pbvr_u64)(PBVR_FRAGMENT_EPOCHS - 1u - e) << 62; }

PBVR_FN pbvr_u64 PackFragment(pbvr_u32 epoch, float depth, pbvr_u32 r, pbvr_u32 g, pbvr_u32 b) {
  return EpochTag(epoch) | ((pbvr_u64)DepthKey(depth) << 30) | (pbvr_u64)((r << 20) | (g << 10) | b);
}

PBVR_FN float FragmentChannel(pbvr_u64 f, int c) {
  return (float)((pbvr_u32)(f >> (20 - 10 * c)) & 1023u) * (1.0f / 1023.0f);
}

#endif
