#include "compositor/PassAverager.h"

#include <algorithm>
#include <cmath>

#include "compositor/Image.h"

namespace pbvr {
namespace {
inline double Channel(uint64_t f, int c) { return double((f >> (20 - 10 * c)) & 1023u) / 1023.0; }
}  // namespace

PassAverager::PassAverager(size_t pixels, std::array<double, 3> background)
    : background_(background), sum_(pixels * 3, 0.0), sumSq_(pixels * 3, 0.0), hits_(pixels, 0) {}

void PassAverager::Reset() {
  passes_ = 0;
  std::fill(sum_.begin(), sum_.end(), 0.0);
  std::fill(sumSq_.begin(), sumSq_.end(), 0.0);
  std::fill(hits_.begin(), hits_.end(), 0u);
}

void PassAverager::Add(const uint64_t* fragments, int passes) {
  const size_t pixels = hits_.size();
  for (size_t i = 0; i < pixels; ++i) {
    const uint64_t* f = fragments + i * size_t(passes);
    double s[3] = {0, 0, 0}, q[3] = {0, 0, 0};
    uint32_t hits = 0;
    for (int p = 0; p < passes; ++p) {
      if (f[p] == kEmptyFragment) continue;
      for (int c = 0; c < 3; ++c) {
        const double v = Channel(f[p], c);
        s[c] += v;
        q[c] += v * v;
      }
      ++hits;
    }
    for (int c = 0; c < 3; ++c) {
      sum_[3 * i + c] += s[c];
      sumSq_[3 * i + c] += q[c];
    }
    hits_[i] += hits;
  }
  passes_ += passes;
}

double PassAverager::SumOfMeanVariance() const {
  if (passes_ < 2) return INFINITY;
  const double n = passes_;
  double total = 0;
  for (size_t i = 0; i < hits_.size(); ++i) {
    const double miss = n - hits_[i];
    for (int c = 0; c < 3; ++c) {
      const double b = background_[c];
      const double mean = (sum_[3 * i + c] + miss * b) / n;
      const double sq = (sumSq_[3 * i + c] + miss * b * b) / n;
      total += std::max(0.0, sq - mean * mean) / (n - 1.0);  // unbiased sample variance / n
    }
  }
  return total;
}

std::vector<float> PassAverager::Finish() const {
  std::vector<float> rgba(4 * hits_.size());
  const double n = passes_ > 0 ? passes_ : 1;
  for (size_t i = 0; i < hits_.size(); ++i) {
    const double miss = double(passes_) - hits_[i];
    for (int c = 0; c < 3; ++c) rgba[4 * i + c] = float((sum_[3 * i + c] + miss * background_[c]) / n);
    rgba[4 * i + 3] = float(hits_[i] / n);
  }
  return rgba;
}

}  // namespace pbvr
