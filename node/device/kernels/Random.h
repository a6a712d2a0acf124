// Counter-based random streams: Random123 Philox4x32-10 keyed by (seed, pass), counter
// (global cell id, particle index, purpose tag | block). Any thread order gives the same numbers.
#ifndef PBVR_RANDOM_H
#define PBVR_RANDOM_H
#include "Portable.h"
#include <Random123/philox.h>

#define PBVR_TAG_COUNT 1u
#define PBVR_TAG_PARTICLE 2u

typedef struct {
  philox4x32_key_t key;
  philox4x32_ctr_t ctr;
  philox4x32_ctr_t out;
  int used;
} RngStream;

PBVR_FN RngStream RngStart(pbvr_u32 seed, pbvr_u32 pass, pbvr_u64 cellId, pbvr_u32 index, pbvr_u32 tag) {
  RngStream s;
  s.key.v[0] = seed; s.key.v[1] = pass;
  s.ctr.v[0] = (pbvr_u32)(cellId & 0xFFFFFFFFu); s.ctr.v[1] = (pbvr_u32)(cellId >> 32);
  s.ctr.v[2] = index; s.ctr.v[3] = tag << 24;
  s.out = s.ctr;
  s.used = 4;
  return s;
}

// Uniform in the open interval (0, 1), 24 bits.
PBVR_FN float RngUniform(RngStream* s) {
  if (s->used == 4) { s->out = philox4x32(s->ctr, s->key); s->ctr.v[3] += 1u; s->used = 0; }
  pbvr_u32 x = s->out.v[s->used];
  s->used += 1;
  return ((float)(x >> 8) + 0.5f) * (1.0f / 16777216.0f);
}

// The next raw 32-bit word of the stream (RngUniform's source).
PBVR_FN pbvr_u32 RngWord(RngStream* s) {
  if (s->used == 4) { s->out = philox4x32(s->ctr, s->key); s->ctr.v[3] += 1u; s->used = 0; }
  pbvr_u32 x = s->out.v[s->used];
  s->used += 1;
  return x;
}

// A 64-bit fixed-point uniform W (the value (W + 1/2) / 2^64) from the next two words, high first:
// probabilities far below the 2^-24 grain of RngUniform (tiny Poisson means) compare exactly.
PBVR_FN pbvr_u64 RngUniform64(RngStream* s) {
  pbvr_u64 hi = RngWord(s);
  return (hi << 32) | (pbvr_u64)RngWord(s);
}

// One Philox block as four uniforms in (0,1) from the top 24 bits of each word; the low bytes of
// words 0-2 give three coarse uniforms (8 bits, for colour dithering) at no extra cost.
typedef struct {
  float u[4];
  float dither[3];
} UniformBlock;

PBVR_FN UniformBlock RngBlock(RngStream* s) {
  philox4x32_ctr_t r = philox4x32(s->ctr, s->key);
  s->ctr.v[3] += 1u;
  UniformBlock b;
  for (int i = 0; i < 4; ++i) b.u[i] = ((float)(r.v[i] >> 8) + 0.5f) * (1.0f / 16777216.0f);
  for (int i = 0; i < 3; ++i) b.dither[i] = ((float)(r.v[i] & 0xFFu) + 0.5f) * (1.0f / 256.0f);
  return b;
}

#endif
