// Pixel superimposing (compositor/PassAverager): the averaged colours, coverage and variance against a
// plain double-precision reference, and independence from how the passes are split into batches.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "common/Image.h"
#include "compositor/PassAverager.h"
#include "tests/StatTest.h"

namespace pbvr {
namespace {

// A fragment of epoch e's batch (node/device/kernels/FragmentPack.h): tag 3 - e, 32-bit depth key, RGB codes.
uint64_t Fragment(uint32_t epoch, uint32_t depthKey, uint32_t r, uint32_t g, uint32_t b) {
  return (uint64_t(kFragmentEpochs - 1 - epoch) << 62) | (uint64_t(depthKey) << 30) | (r << 20) | (g << 10) | b;
}

// Pixel-major fragments (pixel i, pass p at i * passes + p) of the batch of epoch `epoch`, with
// `emptyShare` of them empty, and `staleShare` left by the batches of earlier epochs.
std::vector<uint64_t> RandomFragments(size_t pixels, int passes, double emptyShare, uint32_t seed,
                                      uint32_t minCode = 0, uint32_t epoch = 0, double staleShare = 0) {
  std::mt19937 gen(pbvr::test::TestSeed(seed));  // $PBVR_TEST_SEED
  std::uniform_int_distribution<uint32_t> code(minCode, 1023), depth, older(0, epoch > 0 ? epoch - 1 : 0);
  std::bernoulli_distribution empty(emptyShare), stale(staleShare);
  std::vector<uint64_t> f(pixels * size_t(passes));
  for (uint64_t& x : f) {
    const uint32_t e = epoch > 0 && stale(gen) ? older(gen) : epoch;
    x = empty(gen) ? kEmptyFragment : Fragment(e, depth(gen), code(gen), code(gen), code(gen));
  }
  return f;
}

// Whether x is a particle of epoch e's batch, decoded bit by bit.
bool Hit(uint64_t x, uint32_t e) { return x != kEmptyFragment && 3 - (x >> 62) == e; }

struct Reference {
  std::vector<double> rgb, alpha;
  double sumOfMeanVariance = 0;
};

Reference Average(const std::vector<uint64_t>& f, size_t pixels, int passes, const std::array<double, 3>& bg,
                  uint32_t epoch = 0) {
  Reference r{std::vector<double>(3 * pixels), std::vector<double>(pixels)};
  for (size_t i = 0; i < pixels; ++i) {
    int hits = 0;
    for (int c = 0; c < 3; ++c) {
      double sum = 0, sq = 0;
      for (int p = 0; p < passes; ++p) {
        const uint64_t x = f[i * size_t(passes) + size_t(p)];
        const double v = !Hit(x, epoch) ? bg[size_t(c)] : double((x >> (20 - 10 * c)) & 1023u) / 1023.0;
        sum += v;
        sq += v * v;
        if (c == 0) hits += Hit(x, epoch);
      }
      const double mean = sum / passes;
      r.rgb[3 * i + size_t(c)] = mean;
      r.sumOfMeanVariance += std::max(0.0, sq / passes - mean * mean) / (passes - 1.0);
    }
    r.alpha[i] = double(hits) / passes;
  }
  return r;
}

void ExpectMatchesReference(int passes, double emptyShare, uint32_t minCode = 0, uint32_t epoch = 0,
                            double staleShare = 0) {
  const size_t pixels = 37;
  const std::array<double, 3> bg{0.1, 0.5, 0.9};
  const std::vector<uint64_t> f = RandomFragments(pixels, passes, emptyShare, uint32_t(passes), minCode, epoch, staleShare);
  PassAverager avg(pixels, bg);
  avg.Add(f.data(), passes, epoch);
  const std::vector<float> rgba = avg.Finish();
  const Reference ref = Average(f, pixels, passes, bg, epoch);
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

// Reused z-buffers are emptied once in 4 batches: slots left by the earlier batches count as no
// particle, only the batch's own epoch as hits.
TEST(PassAverager, CountsOnlyTheBatchsEpoch) {
  for (uint32_t e = 1; e < kFragmentEpochs; ++e) {
    SCOPED_TRACE(e);
    ExpectMatchesReference(49, 0.2, 0, e, 0.5);
    ExpectMatchesReference(9, 0.0, 0, e, 0.9);
  }
}

TEST(PassAverager, AnySplitIntoBatchesGivesTheSameImage) {
  const size_t pixels = 101;
  const int passes = 50;
  const std::vector<uint64_t> f = RandomFragments(pixels, passes, 0.4, 7);
  PassAverager whole(pixels, {0, 0, 0}), split(pixels, {0, 0, 0});
  whole.Add(f.data(), passes, 0);
  for (int first = 0, size = 1; first < passes; first += size, size = 2 * size + 1) {  // 1, 3, 7, 15, 24
    const int n = std::min(size, passes - first);
    std::vector<uint64_t> part(pixels * size_t(n));  // passes [first, first + n), pixel-major
    for (size_t i = 0; i < pixels; ++i)
      for (int p = 0; p < n; ++p) part[i * size_t(n) + size_t(p)] = f[i * size_t(passes) + size_t(first + p)];
    split.Add(part.data(), n, 0);
  }
  ASSERT_EQ(split.passes(), passes);
  EXPECT_EQ(whole.Finish(), split.Finish());
  EXPECT_EQ(whole.SumOfMeanVariance(), split.SumOfMeanVariance());
}

}  // namespace
}  // namespace pbvr
