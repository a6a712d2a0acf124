// Lets the kernel headers compile both as OpenCL C (the kernels) and as C++ (host tests, setup).
#ifndef PBVR_PORTABLE_H
#define PBVR_PORTABLE_H
#ifdef __OPENCL_VERSION__
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL EXTENSION cl_khr_int64_base_atomics : enable
#pragma OPENCL EXTENSION cl_khr_int64_extended_atomics : enable
#define PBVR_GLOBAL __global
#define PBVR_CONSTANT __constant
#define PBVR_TABLE __constant  // a program-scope constant table
#define PBVR_FN inline __attribute__((always_inline))  // PoCL would otherwise keep small calls
#define PBVR_NOINLINE __attribute__((noinline))  // big, rarely hot or shared bodies: compiled once
typedef int pbvr_i32;
typedef uint pbvr_u32;
typedef ulong pbvr_u64;
typedef long pbvr_i64;
typedef uchar pbvr_u8;
#else
// Host: include inside a namespace after <cmath>/<cstdint>/<cstring> and `using std::sqrt;` etc.
// (node/device/DeviceMath.h does that).
#define PBVR_GLOBAL
#define PBVR_CONSTANT
#define PBVR_TABLE static const
#define PBVR_FN inline
#define PBVR_NOINLINE inline
typedef int32_t pbvr_i32;
typedef uint32_t pbvr_u32;
typedef uint64_t pbvr_u64;
typedef int64_t pbvr_i64;
typedef uint8_t pbvr_u8;
PBVR_FN pbvr_u32 as_uint(float f) { pbvr_u32 u; memcpy(&u, &f, sizeof u); return u; }
#endif
#endif
