// Pixel superimposing (compositor/PassAverager): the averaged colours, coverage and variance against a
// plain double-precision reference, and independence from how the passes are split into batches.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "compositor/Image.h"
#include "compositor/PassAverager.h"

namespace pbvr {
namespace {

// Pixel-major fragments (pixel i, pass p at i * passes + p) with `emptyShare` of them empty.
std::vector<uint64_t> RandomFragments(size_t pixels, int passes, double emptyShare, uint32_t seed,
                                      uint32_t minCode = 0) {
  std::mt19937 gen(seed);
  std::uniform_int_distribution<uint32_t> code(minCode, 1023), depth;
  std::bernoulli_distribution empty(emptyShare);
  std::vector<uint64_t> f(pixels * size_t(passes));
  for (uint64_t& x : f)
    x = empty(gen) ? kEmptyFragment
                   : (uint64_t(depth(gen) & 0x7FFFFFFF) << 32) | (code(gen) << 20) | (code(gen) << 10) | code(gen);
  return f;
}

struct Reference {
  std::vector<double> rgb, alpha;
  double sumOfMeanVariance = 0;
};

Reference Average(const std::vector<uint64_t>& f, size_t pixels, int passes, const std::array<double, 3>& bg) {
  Reference r{std::vector<double>(3 * pixels), std::vector<double>(pixels)};
  for (size_t i = 0; i < pixels; ++i) {
    int hits = 0;
    for (int c = 0; c < 3; ++c) {
      double sum = 0, sq = 0;
      for (int p = 0; p < passes; ++p) {
        const uint64_t x = f[i * size_t(passes) + size_t(p)];
        const double v = x == kEmptyFragment ? bg[size_t(c)] : double((x >> (20 - 10 * c)) & 1023u) / 1023.0;
        sum += v;
        sq += v * v;
        if (c == 0) hits += x != kEmptyFragment;
      }
      const double mean = sum / passes;
      r.rgb[3 * i + size_t(c)] = mean;
      r.sumOfMeanVariance += std::max(0.0, sq / passes - mean * mean) / (passes - 1.0);
    }
    r.alpha[i] = double(hits) / passes;
  }
  return r;
}

void ExpectMatchesReference(int passes, double emptyShare, uint32_t minCode = 0) {
  const size_t pixels = 37;
  const std::array<double, 3> bg{0.1, 0.5, 0.9};
  const std::vector<uint64_t> f = RandomFragments(pixels, passes, emptyShare, uint32_t(passes), minCode);
  PassAverager avg(pixels, bg);
  avg.Add(f.data(), passes);
  const std::vector<float> rgba = avg.Finish();
  const Reference ref = Average(f, pixels, passes, bg);
  for (size_t i = 0; i < pixels; ++i) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgba[4 * i + size_t(c)], ref.rgb[3 * i + size_t(c)], 1e-6) << i;
    EXPECT_NEAR(rgba[4 * i + 3], ref.alpha[i], 1e-6) << i;
  }
  EXPECT_NEAR(avg.SumOfMeanVariance(), ref.sumOfMeanVariance, 1e-9 * ref.sumOfMeanVariance);
}

TEST(PassAverager, MatchesThePlainAverage) {
  ExpectMatchesReference(49, 0.3);
  ExpectMatchesReference(7, 0.0);
  ExpectMatchesReference(64, 0.9);
}

// More passes in one batch, near-white, than a 32-bit per-pixel sum of squared codes holds
// (5000 x 1000^2 > 2^32).
TEST(PassAverager, LongBatchesDoNotOverflow) { ExpectMatchesReference(5000, 0.0, 1000); }

TEST(PassAverager, AnySplitIntoBatchesGivesTheSameImage) {
  const size_t pixels = 101;
  const int passes = 50;
  const std::vector<uint64_t> f = RandomFragments(pixels, passes, 0.4, 7);
  PassAverager whole(pixels, {0, 0, 0}), split(pixels, {0, 0, 0});
  whole.Add(f.data(), passes);
  for (int first = 0, size = 1; first < passes; first += size, size = 2 * size + 1) {  // 1, 3, 7, 15, 24
    const int n = std::min(size, passes - first);
    std::vector<uint64_t> part(pixels * size_t(n));  // passes [first, first + n), pixel-major
    for (size_t i = 0; i < pixels; ++i)
      for (int p = 0; p < n; ++p) part[i * size_t(n) + size_t(p)] = f[i * size_t(passes) + size_t(first + p)];
    split.Add(part.data(), n);
  }
  ASSERT_EQ(split.passes(), passes);
  EXPECT_EQ(whole.Finish(), split.Finish());
  EXPECT_EQ(whole.SumOfMeanVariance(), split.SumOfMeanVariance());
}

}  // namespace
}  // namespace pbvr
