#include "compositor/PassAverager.h"

#include <algorithm>
#include <cmath>

#include "common/Image.h"

#if defined(__GNUC__) && defined(__x86_64__) && defined(__linux__)
#define PBVR_AVX2_CLONE __attribute__((target_clones("avx2", "default")))
#else
#define PBVR_AVX2_CLONE
#endif

namespace pbvr {
namespace {
constexpr double kCode = 1.0 / 1023.0;  // a channel code's colour
}  // namespace

PassAverager::PassAverager(size_t pixels, std::array<double, 3> background)
    : background_(background), sum_(pixels * 3, 0), sumSq_(pixels * 3, 0), hits_(pixels, 0) {}

void PassAverager::Reset() {
  passes_ = 0;
  std::fill(sum_.begin(), sum_.end(), 0);
  std::fill(sumSq_.begin(), sumSq_.end(), 0);
  std::fill(hits_.begin(), hits_.end(), 0u);
  stoppedAt_.clear();
}

void PassAverager::Stop(const std::vector<uint8_t>& stop) {
  if (stoppedAt_.empty()) stoppedAt_.assign(hits_.size(), 0u);
  for (size_t i = 0; i < hits_.size(); ++i)
    if (stop[i] && stoppedAt_[i] == 0) stoppedAt_[i] = uint32_t(passes_);
}

// Branch-free: a slot without a particle of the batch adds nothing (its mask is 0). A pixel's sums
// over at most kChunk passes fit 32 bits (1023^2 * 4096 < 2^32). An AVX2 clone, chosen at load time
// where the CPU has it, vectorises the pass loop (BM_PassAveraging; the batch-tag test costs a
// little of that, the fills it saves several times more: docs/performance.md).
PBVR_AVX2_CLONE void PassAverager::Add(const uint64_t* fragments, int passes, uint32_t epoch) {
  constexpr int kChunk = 4096;
  const size_t pixels = hits_.size();
  const uint32_t* stopped = stoppedAt_.empty() ? nullptr : stoppedAt_.data();
  for (size_t i = 0; i < pixels; ++i) {
    if (stopped && stopped[i]) continue;  // a converged tile's pixel: its average is over its own passes
    const uint64_t* f = fragments + i * size_t(passes);
    for (int p0 = 0; p0 < passes; p0 += kChunk) {
      uint32_t s[3] = {0, 0, 0}, q[3] = {0, 0, 0}, hits = 0;
      for (int p = p0; p < std::min(passes, p0 + kChunk); ++p) {
        const uint32_t hit = FragmentOfEpoch(f[p], epoch);
        const uint32_t bits = uint32_t(f[p]) & (0u - hit);
        for (int c = 0; c < 3; ++c) {
          const uint32_t k = (bits >> (20 - 10 * c)) & 1023u;
          s[c] += k;
          q[c] += k * k;
        }
        hits += hit;
      }
      for (int c = 0; c < 3; ++c) {
        sum_[3 * i + c] += s[c];
        sumSq_[3 * i + c] += q[c];
      }
      hits_[i] += hits;
    }
  }
  passes_ += passes;
}

// Var(pixel mean) = unbiased sample variance over the pixel's own n passes / n (0-1 scale, summed over RGB).
double PassAverager::MeanVarianceOf(size_t i) const {
  const double n = PassesOf(i);
  if (n < 2) return INFINITY;
  const double perPass = 1.0 / n, miss = n - hits_[i];
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    const double b = background_[c];
    const double mean = (double(sum_[3 * i + c]) * kCode + miss * b) * perPass;
    const double sq = (double(sumSq_[3 * i + c]) * (kCode * kCode) + miss * b * b) * perPass;
    total += std::max(0.0, sq - mean * mean);
  }
  return total / (n - 1.0);
}

double PassAverager::SumOfMeanVariance() const {
  if (passes_ < 2) return INFINITY;
  double total = 0;
  if (!stoppedAt_.empty()) {  // each pixel over its own passes
    for (size_t i = 0; i < hits_.size(); ++i) total += MeanVarianceOf(i);
    return total;
  }
  const double n = passes_, perPass = 1.0 / n;
  for (size_t i = 0; i < hits_.size(); ++i) {
    const double miss = n - hits_[i];
    for (int c = 0; c < 3; ++c) {
      const double b = background_[c];
      const double mean = (double(sum_[3 * i + c]) * kCode + miss * b) * perPass;
      const double sq = (double(sumSq_[3 * i + c]) * (kCode * kCode) + miss * b * b) * perPass;
      total += std::max(0.0, sq - mean * mean);
    }
  }
  return total / (n - 1.0);  // unbiased sample variances / n
}

void PassAverager::AddMeanVarianceByTile(const std::vector<uint32_t>& tileOf, std::vector<double>& perTile) const {
  for (size_t i = 0; i < hits_.size(); ++i) perTile[tileOf[i]] += MeanVarianceOf(i);
}

std::vector<float> PassAverager::Finish() const {
  std::vector<float> rgba(4 * hits_.size());
  for (size_t i = 0; i < hits_.size(); ++i) {
    const uint32_t n = PassesOf(i);
    const double perPass = 1.0 / (n > 0 ? n : 1), miss = double(n) - hits_[i];
    for (int c = 0; c < 3; ++c)
      rgba[4 * i + c] = float((double(sum_[3 * i + c]) * kCode + miss * background_[c]) * perPass);
    rgba[4 * i + 3] = float(hits_[i] * perPass);
  }
  return rgba;
}

}  // namespace pbvr
