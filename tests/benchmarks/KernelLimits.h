// What bounds generate+project on this CPU, measured apart from the kernel (docs/performance.md,
// "The kernel's limit"): one core's memory bandwidth (STREAM-like read and triad), random 64-bit
// depth tests into a batch-sized z-buffer with the kernel's one-batch-ahead prefetch, and the cost of
// one Philox4x32-10 block per candidate in the kernel's own lane code (CandidateLanes.h under PoCL).
// The kernel itself without its z-buffer traffic is BM_GenerateProjectDepthTests (bench_pbvr.cpp).
// Included once, by bench_pbvr.cpp.
#pragma once
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "node/device/ClDevice.h"

namespace pbvr::bench {

// Sum of a 256 MB array of doubles: read bandwidth of one thread.
inline void BM_StreamRead(benchmark::State& state) {
  std::vector<double> a(size_t(32) << 20, 1.0);
  for (auto _ : state) {
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    for (size_t i = 0; i < a.size(); i += 4) s0 += a[i], s1 += a[i + 1], s2 += a[i + 2], s3 += a[i + 3];
    benchmark::DoNotOptimize(s0 + s1 + s2 + s3);
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(a.size() * sizeof(double)));
}
BENCHMARK(BM_StreamRead)->Unit(benchmark::kMillisecond)->UseRealTime();

// STREAM triad a = b + q c over 3 x 128 MB: 24 bytes moved per element (write-allocate not counted).
inline void BM_StreamTriad(benchmark::State& state) {
  const size_t n = size_t(16) << 20;
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  for (auto _ : state) {
    const double q = 3.0;
    for (size_t i = 0; i < n; ++i) a[i] = b[i] + q * c[i];
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(3 * n * sizeof(double)));
}
BENCHMARK(BM_StreamTriad)->Unit(benchmark::kMillisecond)->UseRealTime();

// Depth tests (64-bit min) at uniformly random slots of a z-buffer of 512 x 512 pixels x `passes`
// (64: 128 MB, the batch of 49 passes' block), 16 at a time with the kernel's pattern: the slots
// of batch k are prefetched for writing while batch k - 1 is tested. Random slots are the worst
// case: the kernel's particles of one cell share pixels and lines. Items: depth tests.
inline void BM_RandomDepthTests(benchmark::State& state) {
  const size_t slots = size_t(512) * 512 * size_t(state.range(0));
  std::vector<uint64_t> z(slots, ~0ull);
  uint64_t x = 0x9E3779B97F4A7C15ull;
  auto next = [&x] {  // xorshift64*
    x ^= x >> 12, x ^= x << 25, x ^= x >> 27;
    return x * 0x2545F4914F6CDD1Dull;
  };
  constexpr int kBatch = 16, kBatches = 1 << 16;
  uint64_t pending[kBatch] = {}, frag[kBatch] = {};
  for (auto _ : state) {
    for (int b = 0; b < kBatches; ++b) {
      uint64_t idx[kBatch], f[kBatch];
      for (int k = 0; k < kBatch; ++k) {
        const uint64_t r = next();
        idx[k] = (r >> 20) % slots;
        f[k] = r & 0xFFFFFFFFFull;
        __builtin_prefetch(&z[idx[k]], 1);
      }
      for (int k = 0; k < kBatch; ++k) z[pending[k]] = std::min(z[pending[k]], frag[k]);
      std::copy(idx, idx + kBatch, pending);
      std::copy(f, f + kBatch, frag);
    }
    benchmark::DoNotOptimize(z.data());
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * kBatches * kBatch);
}
BENCHMARK(BM_RandomDepthTests)->Arg(64)->Unit(benchmark::kMillisecond)->UseRealTime();

// Philox4x32-10 blocks per second in the kernel's lane code (RngBlockLanes: uniforms and dithers
// of PBVR_LANES candidates), one work item per 2^k blocks, as the kernel's OpenCL program is built
// (PBVR_LANES 16 on this CPU). Items: blocks (one per candidate).
inline void BM_PhiloxLanes(benchmark::State& state) {
  ClDevice cl = OpenClDevice();
  // This header's folder; ccache's base_dir makes __FILE__ relative to the build folder, where
  // pbvr_bench lies.
  std::filesystem::path here(__FILE__);
  if (here.is_relative()) here = std::filesystem::read_symlink("/proc/self/exe").parent_path() / here;
  const std::string dir = (here.parent_path() / "../../node/device/kernels").string();
  const char* source = R"CL(
#include "CandidateLanes.h"
__kernel void Blocks(uint rounds, __global uint* out) {
  uint seed = get_global_id(0);
  uintL key[2] = {(uintL)(seed), (uintL)(7u)};
  uintL ctr[4] = {as_uintL(PBVR_LANE_INDEX), (uintL)(0u), (uintL)(0u), (uintL)(0u)};
  floatL acc = (floatL)(0.0f);
  for (uint r = 0; r < rounds; ++r) {
    ctr[1] = (uintL)(r);
    UniformBlockLanes u = RngBlockLanes(key, ctr);
    acc += u.u[0] + u.u[1] + u.u[2] + u.u[3] + u.dither[0] + u.dither[1] + u.dither[2];
  }
  float a[PBVR_LANES];
  vstoreL(acc, 0, a);
  float s = 0.0f;
  for (int k = 0; k < PBVR_LANES; ++k) s += a[k];
  out[get_global_id(0)] = as_uint(s);
}
)CL";
  cl::Program prog(cl.context, source);
  const std::string options = "-I " + dir + " -I " + RANDOM123_INC + " -cl-std=CL1.2 -DPBVR_CLANG_BUILTINS -DPBVR_LANES=" +
                              std::to_string(cl.lanes);
  try {
    prog.build({cl.device}, options.c_str());
  } catch (const cl::BuildError& e) {
    std::string log;
    for (auto& l : e.getBuildLog()) log += l.second;
    state.SkipWithError(("OpenCL build: " + log).c_str());
    return;
  }
  cl::Kernel k(prog, "Blocks");
  const uint32_t items = 64, rounds = 1u << 14;
  cl::Buffer out(cl.context, CL_MEM_WRITE_ONLY, items * sizeof(uint32_t));
  k.setArg(0, rounds);
  k.setArg(1, out);
  cl::CommandQueue q(cl.context, cl.device);
  q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(items), cl::NDRange(1));
  q.finish();
  for (auto _ : state) {
    q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(items), cl::NDRange(1));
    q.finish();
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * items * rounds * cl.lanes);
  state.counters["lanes"] = cl.lanes;
}
BENCHMARK(BM_PhiloxLanes)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace pbvr::bench
