// Host-side data parallelism for per-cell setup loops: [0, n) split into contiguous chunks over
// HostThreads() std::threads (POCL_MAX_PTHREAD_COUNT when set, as pbvr sets it per rank, else the
// hardware concurrency), each of at least `grain` items (a thread costs about what 4096 cells'
// cheap setup do). fn(begin, end) must be safe to run concurrently on disjoint ranges.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <thread>
#include <vector>

namespace pbvr {

inline int HostThreads() {
  if (const char* env = std::getenv("POCL_MAX_PTHREAD_COUNT")) {
    const int n = std::atoi(env);
    if (n > 0) return n;
  }
  return std::max(1, int(std::thread::hardware_concurrency()));
}

template <typename Fn>
void ParallelFor(int64_t n, Fn fn, int64_t grain = 4096) {
  const int threads = int(std::min<int64_t>(HostThreads(), std::max<int64_t>(1, n / std::max<int64_t>(grain, 1))));
  if (threads <= 1) { fn(int64_t(0), n); return; }
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] { fn(n * t / threads, n * (t + 1) / threads); });
  for (auto& th : pool) th.join();
}

}  // namespace pbvr
