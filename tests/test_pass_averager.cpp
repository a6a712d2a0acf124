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

// A batch's covered run (FragmentBatch's range): fragments only in pixels [first, end), the rest
// empty. Averaging only the run must give the dense average bit for bit, and the background
// outside it, for a black background (whose residue in the variance sum is exactly 0, so only the
// run is summed) and a coloured one (whose residue is summed pixel by pixel, as before).
TEST(PassAverager, CoveredRunOnlyGivesTheDenseImageBitForBit) {
  const size_t pixels = 211, first = 67, end = 150;
  const int passes = 12;
  for (const std::array<double, 3> bg : {std::array<double, 3>{0, 0, 0}, std::array<double, 3>{0.1, 0.5, 0.9}}) {
    std::vector<uint64_t> f = RandomFragments(pixels, passes, 0.5, 11);
    for (size_t i = 0; i < pixels; ++i)
      if (i < first || i >= end) std::fill_n(f.begin() + i * passes, passes, kEmptyFragment);
    PassAverager dense(pixels, bg), sparse(pixels, bg);
    dense.Add(f.data(), passes, 0);
    sparse.Add(f.data(), passes, 0, first, end);
    EXPECT_EQ(sparse.Covered(), (std::pair<size_t, size_t>{first, end}));
    EXPECT_EQ(dense.Finish(), sparse.Finish());
    EXPECT_EQ(dense.SumOfMeanVariance(), sparse.SumOfMeanVariance());
    const Reference ref = Average(f, pixels, passes, bg);  // the plain double-precision average
    const std::vector<float> rgba = sparse.Finish();
    for (size_t i = 0; i < pixels; ++i)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgba[4 * i + size_t(c)], ref.rgb[3 * i + size_t(c)], 1e-6) << i;
    EXPECT_NEAR(sparse.SumOfMeanVariance(), ref.sumOfMeanVariance, 1e-9 * ref.sumOfMeanVariance);
  }
}

// Closed form on a 3-pixel image of 2 passes: one particle, codes (1023, 0, 511), in pass 0 of
// pixel 1; background (0.5, 0.25, 0). Pixel 1 = (particle + background) / 2, alpha 1/2; pixels 0
// and 2 the background, alpha 0.
TEST(PassAverager, OneParticleClosedForm) {
  const std::array<double, 3> bg{0.5, 0.25, 0.0};
  std::vector<uint64_t> f(3 * 2, kEmptyFragment);
  f[1 * 2 + 0] = Fragment(0, 12345, 1023, 0, 511);
  PassAverager avg(3, bg);
  avg.Add(f.data(), 2, 0, 1, 2);
  const std::vector<float> rgba = avg.Finish();
  const float expected[12] = {0.5f, 0.25f, 0.0f, 0.0f, 0.75f, 0.125f, float(511.0 / 1023.0 / 2.0), 0.5f,
                              0.5f, 0.25f, 0.0f, 0.0f};
  for (int k = 0; k < 12; ++k) EXPECT_FLOAT_EQ(rgba[size_t(k)], expected[k]) << k;
  // Var(pixel mean) of pixel 1 per channel: two samples x, b: (x - b)^2 / 2 / 2 (unbiased / n).
  const double r = 1.0 - 0.5, g = 0.0 - 0.25, b = 511.0 / 1023.0;
  EXPECT_NEAR(avg.SumOfMeanVariance(), (r * r + g * g + b * b) / 4.0, 1e-12);
}

// Reset clears only the run the frame covered: a second frame over another run, after a first
// that covered a different one, equals the same frame in a fresh averager.
TEST(PassAverager, ResetAfterACoveredRunForgetsIt) {
  const size_t pixels = 120;
  const int passes = 5;
  const std::array<double, 3> bg{0.3, 0.3, 0.3};
  const std::vector<uint64_t> a = RandomFragments(pixels, passes, 0.3, 21);
  const std::vector<uint64_t> b = RandomFragments(pixels, passes, 0.3, 22, 0, 1);  // the next batch's epoch
  PassAverager reused(pixels, bg), fresh(pixels, bg);
  reused.Add(a.data(), passes, 0, 10, 70);
  reused.Reset();
  EXPECT_EQ(reused.Covered(), (std::pair<size_t, size_t>{0, 0}));
  reused.Add(b.data(), passes, 1, 50, 110);
  fresh.Add(b.data(), passes, 1, 50, 110);
  EXPECT_EQ(reused.Finish(), fresh.Finish());
  EXPECT_EQ(reused.SumOfMeanVariance(), fresh.SumOfMeanVariance());
}

// With the optical depth (render.opacity "rays"), closed form on 4 pixels of 4 passes, background
// (0.5, 0.5, 0.5): pixel 0 has Lambda = 0 and one particle (the passes' own variance); pixel 1
// Lambda = ln 2 (alpha 1/2) and 3 covered passes of red codes 0, 1023, 1023 (green, blue 0): its
// variance is alpha^2 s^2 / 3 with s^2 = 1/3 in red; pixel 2 Lambda = ln 4 (alpha 3/4) and one
// covered pass, pixel 3 alpha 3/4 and none: each alpha^2 times the pooled s^2 (pixel 1's alone,
// or what SetPool gives the tiles).
TEST(PassAverager, OpticalDepthGivesTheCorrectedPixelsVariance) {
  const std::array<double, 3> bg{0.5, 0.5, 0.5};
  const int n = 4;
  std::vector<uint64_t> f(4 * n, kEmptyFragment);
  f[0 * n + 2] = Fragment(0, 7, 1023, 1023, 1023);
  f[1 * n + 0] = Fragment(0, 7, 0, 0, 0);
  f[1 * n + 1] = Fragment(0, 7, 1023, 0, 0);
  f[1 * n + 3] = Fragment(0, 7, 1023, 0, 0);
  f[2 * n + 1] = Fragment(0, 7, 1023, 1023, 0);
  const auto fixed = [](double lambda) { return uint64_t(std::llround(lambda * 4294967296.0)); };
  const std::vector<uint64_t> depth{0, fixed(std::log(2.0)), fixed(std::log(4.0)), fixed(std::log(4.0))};
  PassAverager avg(4, bg);
  avg.Add(f.data(), n, 0);
  const double plain = avg.SumOfMeanVariance();
  avg.UseOpticalDepth(depth.data());
  const double pixel0 = 3 * 0.0625 / 4;  // per channel, values 1, b, b, b: s^2 = 0.0625, over 4 passes
  const double s2 = 1.0 / 3.0;                        // red of pixel 1: 0, 1, 1
  const double pixel1 = 0.25 * s2 / 3, pixel23 = 2 * 0.5625 * s2;
  EXPECT_NEAR(avg.SumOfMeanVariance(), pixel0 + pixel1 + pixel23, 1e-6);
  EXPECT_NE(avg.SumOfMeanVariance(), plain);
  std::vector<double> perTile(2, 0.0);
  avg.AddMeanVarianceByTile({0, 0, 1, 1}, perTile);
  EXPECT_NEAR(perTile[0], pixel0 + pixel1, 1e-6);
  EXPECT_NEAR(perTile[1], pixel23, 1e-6);
  // The parts: pixel 0's and 1's own terms, pixels 2 and 3 with alpha^2 / 1 each for the pool, made
  // of pixel 1's squared deviations (2/3 in red) over its 2 degrees of freedom.
  const VarianceTerms terms = avg.LocalVarianceTerms();
  EXPECT_NEAR(terms.known, pixel0 + pixel1, 1e-6);
  EXPECT_NEAR(terms.unpooled, 2 * 0.5625, 1e-6);
  EXPECT_NEAR(terms.squares, 2.0 / 3.0, 1e-9);
  EXPECT_EQ(terms.freedom, 2.0);
  EXPECT_EQ(VarianceTerms{}.Pool(), 0.75);  // no pixel anywhere with two covered passes: 1/4 per channel
  avg.SetPool(0.15);                         // the other ranks' tiles' pool, for the tiles
  perTile.assign(2, 0.0);
  avg.AddMeanVarianceByTile({0, 0, 1, 1}, perTile);
  EXPECT_NEAR(perTile[1], 2 * 0.5625 * 0.15, 1e-6);
  avg.Reset();  // forgets the optical depth with the passes
  avg.Add(f.data(), n, 0);
  EXPECT_EQ(avg.SumOfMeanVariance(), plain);
}

// NoParticle is what Finish gives a pixel no pass reached, bit for bit, for any pass count.
TEST(PassAverager, NoParticleIsFinishOfAnEmptyPixel) {
  const std::array<double, 3> bg{0.1, 1.0 / 3.0, 0.7};
  for (int n : {1, 3, 49, 1000, 4097}) {
    std::vector<uint64_t> f(size_t(n), kEmptyFragment);
    PassAverager avg(1, bg);
    avg.Add(f.data(), n, 0);
    const std::vector<float> rgba = avg.Finish();
    const std::array<float, 4> none = PassAverager::NoParticle(uint32_t(n), bg);
    EXPECT_EQ(std::vector<float>(none.begin(), none.end()), rgba) << n;
  }
}

}  // namespace
}  // namespace pbvr
