// GenerateParams (node/device/kernels/GenerateParams.h) as OpenCL C lays it out, field by field, and
// the host's C++ layout checked against it at compile time; tests/test_generate_params.cpp checks the
// device's. OpenCL C aligns a scalar to its size, and so does C++ on the hosts pbvr builds for, but
// nothing makes the two agree by itself (a vector type, a 32-bit host's 4-byte uint64_t, a reordered
// field): the kernel would read its parameters from the wrong bytes without an error.
#pragma once
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "node/device/DeviceMath.h"

// X(field, host type, offset as OpenCL C places it), in the struct's order. The types are OpenCL's
// ulong, uint, int and float (cl_ulong, cl_uint, cl_int, cl_float).
#define PBVR_GENERATE_PARAMS_FIELDS(X) \
  X(edgeSlots, uint64_t[2], 0)         \
  X(nWork, uint32_t, 16)               \
  X(seed, uint32_t, 20)                \
  X(firstPass, uint32_t, 24)           \
  X(passCount, uint32_t, 28)           \
  X(epoch, uint32_t, 32)               \
  X(countMode, int32_t, 36)            \
  X(stratified, int32_t, 40)           \
  X(hardCore, int32_t, 44)             \
  X(subdivide, int32_t, 48)            \
  X(cellScalars, int32_t, 52)          \
  X(nTau, int32_t, 56)                 \
  X(tauCells, int32_t, 60)             \
  X(tauLo, float, 64)                  \
  X(tauInvH, float, 68)                \
  X(nCol, int32_t, 72)                 \
  X(colCells, int32_t, 76)             \
  X(colLo, float, 80)                  \
  X(colInvH, float, 84)

namespace pbvr::device {

// sizeof(GenerateParams) in OpenCL C: where the last field ends, a multiple of the largest
// alignment (ulong's 8), so no tail padding.
inline constexpr size_t kGenerateParamsBytes = 88;

struct ParamsField {
  size_t offset, bytes, alignment;  // alignment: OpenCL C's for the field, its element's size
};

#define PBVR_PARAMS_FIELD(f, T, offset) ParamsField{offset, sizeof(T), sizeof(std::remove_extent_t<T>)},
inline constexpr ParamsField kGenerateParamsFields[] = {PBVR_GENERATE_PARAMS_FIELDS(PBVR_PARAMS_FIELD)};
#undef PBVR_PARAMS_FIELD

// The list is OpenCL C's layout of the whole struct: each field starts, aligned, where the one before
// ends (so OpenCL inserts no padding), and the last ends at kGenerateParamsBytes.
constexpr bool ListedLayoutIsOpenClLayout() {
  size_t end = 0;
  for (const ParamsField& f : kGenerateParamsFields) {
    if (f.offset != end || f.offset % f.alignment != 0) return false;
    end += f.bytes;
  }
  return end == kGenerateParamsBytes && kGenerateParamsBytes % 8 == 0;
}
static_assert(ListedLayoutIsOpenClLayout(), "PBVR_GENERATE_PARAMS_FIELDS: gaps, overlaps or misaligned fields");

// The host lays the struct out as listed: every field of the type and at the offset listed, and no
// field beyond the list (the sizes would differ).
static_assert(sizeof(float) == 4 && std::numeric_limits<float>::is_iec559, "float must be cl_float");
static_assert(std::is_standard_layout_v<GenerateParams> && std::is_trivially_copyable_v<GenerateParams>);
static_assert(sizeof(GenerateParams) == kGenerateParamsBytes, "GenerateParams: host size differs from OpenCL's");
static_assert(alignof(GenerateParams) == 8, "GenerateParams: host alignment differs from OpenCL's");
#define PBVR_CHECK_PARAMS_FIELD(f, T, offset)                                                   \
  static_assert(std::is_same_v<decltype(GenerateParams::f), T>, "GenerateParams::" #f ": type"); \
  static_assert(offsetof(GenerateParams, f) == (offset), "GenerateParams::" #f ": offset");
PBVR_GENERATE_PARAMS_FIELDS(PBVR_CHECK_PARAMS_FIELD)
#undef PBVR_CHECK_PARAMS_FIELD

}  // namespace pbvr::device
