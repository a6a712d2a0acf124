#include "compositor/PassAverager.h"

#include <algorithm>
#include <cmath>

#include "common/Image.h"
#include "common/OpticalDepthImage.h"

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
  const auto [a, b] = Covered();  // outside it the sums are zero already
  std::fill(sum_.begin() + 3 * a, sum_.begin() + 3 * b, 0);
  std::fill(sumSq_.begin() + 3 * a, sumSq_.begin() + 3 * b, 0);
  std::fill(hits_.begin() + a, hits_.begin() + b, 0u);
  coveredFirst_ = SIZE_MAX;
  coveredEnd_ = 0;
  stoppedAt_.clear();
  depth_ = nullptr;
  pool_ = NAN;
}

std::array<float, 4> PassAverager::NoParticle(uint32_t n, const std::array<double, 3>& background) {
  const double perPass = 1.0 / (n > 0 ? n : 1), miss = double(n);
  std::array<float, 4> rgba{};
  for (int c = 0; c < 3; ++c) rgba[c] = float((double(uint64_t(0)) * kCode + miss * background[c]) * perPass);
  rgba[3] = float(0u * perPass);
  return rgba;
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
PBVR_AVX2_CLONE void PassAverager::Add(const uint64_t* fragments, int passes, uint32_t epoch, size_t first,
                                        size_t end) {
  constexpr int kChunk = 4096;
  end = std::min(end, hits_.size());
  if (first < end) coveredFirst_ = std::min(coveredFirst_, first), coveredEnd_ = std::max(coveredEnd_, end);
  const uint32_t* stopped = stoppedAt_.empty() ? nullptr : stoppedAt_.data();
  for (size_t i = first; i < end; ++i) {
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

// Var(pixel mean) = unbiased sample variance over the pixel's own n passes / n (0-1 scale, summed
// over RGB); with the optical depth, that of alpha C^ (UseOpticalDepth).
void PassAverager::AddPixelTerms(size_t i, VarianceTerms& terms) const {
  const double n = PassesOf(i);
  if (n < 2) {
    terms.known = INFINITY;
    return;
  }
  const double lambda = depth_ ? OpticalDepthImage::LambdaOf(depth_[i]) : 0.0;
  if (lambda > 0) {  // as CorrectOpacity shows the pixel
    const double alpha = OpticalDepthImage::OpacityOf(lambda), h = hits_[i];
    if (h < 2) {  // no variance of its own: the pool's
      terms.unpooled += alpha * alpha / std::max(h, 1.0);
      return;
    }
    double squares = 0;
    for (int c = 0; c < 3; ++c) {
      const double s = double(sum_[3 * i + c]) * kCode, q = double(sumSq_[3 * i + c]) * (kCode * kCode);
      squares += std::max(0.0, q - s * s / h);
    }
    terms.known += alpha * alpha * squares / ((h - 1.0) * h);
    terms.squares += squares;
    terms.freedom += h - 1.0;
    return;
  }
  const double perPass = 1.0 / n, miss = n - hits_[i];
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    const double b = background_[c];
    const double mean = (double(sum_[3 * i + c]) * kCode + miss * b) * perPass;
    const double sq = (double(sumSq_[3 * i + c]) * (kCode * kCode) + miss * b * b) * perPass;
    total += std::max(0.0, sq - mean * mean);
  }
  terms.known += total / (n - 1.0);
}

VarianceTerms PassAverager::LocalVarianceTerms() const {
  VarianceTerms terms;
  if (passes_ < 2) {
    terms.known = INFINITY;
    return terms;
  }
  if (!stoppedAt_.empty() || depth_) {  // each pixel over its own passes, or with its optical depth
    for (size_t i = 0; i < hits_.size(); ++i) AddPixelTerms(i, terms);
    return terms;
  }
  double total = 0;
  const double n = passes_, perPass = 1.0 / n;
  const auto pixel = [&](size_t i) {
    const double miss = n - hits_[i];
    for (int c = 0; c < 3; ++c) {
      const double b = background_[c];
      const double mean = (double(sum_[3 * i + c]) * kCode + miss * b) * perPass;
      const double sq = (double(sumSq_[3 * i + c]) * (kCode * kCode) + miss * b * b) * perPass;
      total += std::max(0.0, sq - mean * mean);
    }
  };
  // A pixel no pass reached adds the background's rounding residue, the same for each: exactly 0
  // for a black background (and any whose n * b / n rounds back to b), and adding 0 leaves the
  // sum's bits as they were, so only the covered run is visited then; otherwise every pixel, in
  // order, as before.
  bool residue = false;
  for (int c = 0; c < 3; ++c) {
    const double b = background_[c], mean = (0.0 * kCode + n * b) * perPass, sq = (0.0 * (kCode * kCode) + n * b * b) * perPass;
    residue = residue || std::max(0.0, sq - mean * mean) != 0.0;
  }
  const auto [a, e] = Covered();
  for (size_t i = residue ? 0 : a, end = residue ? hits_.size() : e; i < end; ++i) pixel(i);
  terms.known = total / (n - 1.0);  // unbiased sample variances / n
  return terms;
}

void PassAverager::AddMeanVarianceByTile(const std::vector<uint32_t>& tileOf, std::vector<double>& perTile) const {
  const double pool = std::isnan(pool_) ? LocalVarianceTerms().Pool() : pool_;
  for (size_t i = 0; i < hits_.size(); ++i) {
    VarianceTerms terms;
    AddPixelTerms(i, terms);
    perTile[tileOf[i]] += terms.known + (terms.unpooled > 0 ? terms.unpooled * pool : 0.0);
  }
}

void PassAverager::FinishInto(size_t first, size_t end, float* rgba) const {
  for (size_t i = first; i < end; ++i, rgba += 4) {
    const uint32_t n = PassesOf(i);
    const double perPass = 1.0 / (n > 0 ? n : 1), miss = double(n) - hits_[i];
    for (int c = 0; c < 3; ++c)
      rgba[c] = float((double(sum_[3 * i + c]) * kCode + miss * background_[c]) * perPass);
    rgba[3] = float(hits_[i] * perPass);
  }
}

// The covered run from the sums, the rest the background of each pixel's pass count.
std::vector<float> PassAverager::Finish() const {
  const size_t pixels = hits_.size();
  std::vector<float> rgba(4 * pixels);
  const auto [a, b] = Covered();
  FinishInto(a, b, rgba.data() + 4 * a);
  const std::array<float, 4> none = NoParticle(uint32_t(passes_), background_);
  const auto fill = [&](size_t from, size_t to) {
    for (size_t i = from; i < to; ++i) {
      const std::array<float, 4> v = stoppedAt_.empty() ? none : NoParticle(PassesOf(i), background_);
      std::copy(v.begin(), v.end(), rgba.begin() + 4 * i);
    }
  };
  fill(0, a);
  fill(b, pixels);
  return rgba;
}

}  // namespace pbvr
