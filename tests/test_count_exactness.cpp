// Unbiased counts at every mean: the count samplers of PassSampling.h (stratified and independent
// passes), PoissonTail.h and PoissonSample.h, compiled as C++ (node/device/DeviceMath.h): the code the
// kernels run.
// - Exact (no sampling, no false alarms): the measure of the 64-bit uniforms that give N > m, read
//   from the samplers' own thresholds, against Poisson's tail in long double, for means 1e-12 .. 9.99;
//   the stratified enumeration equals that inversion slot by slot, boundaries included.
// - Monte Carlo where feasible (means 1e-6 .. 1e6): mean and second moment (hence variance) of the
//   counts the kernels' streams give, against Poisson: every comparison of the test together at a
//   family-wise false-alarm rate of 1e-3 (Bonferroni); seeds from $PBVR_TEST_SEED (StatTest.h).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "node/device/DeviceMath.h"
#include "tests/StatTest.h"

namespace pbvr::device {
namespace {

constexpr int kB = PBVR_PASS_BLOCK;
constexpr long double kTwo64 = 18446744073709551616.0L;

std::vector<double> TinyToLargeMeans() {  // 1e-12 .. 9.99 per pass, three per decade
  std::vector<double> means;
  for (int e = -36; e <= 2; ++e) means.push_back(std::pow(10.0, e / 3.0));
  means.back() = 9.99;
  return means;
}

// Poisson's tail P(N > m), m = 0 .. 63, in long double.
std::vector<long double> PoissonTailExact(long double lambda) {
  std::vector<long double> Q;
  long double p = std::exp(-lambda), q = -std::expm1(-lambda);
  for (int m = 0; m < 64; ++m) {
    Q.push_back(q > 0 ? q : 0);
    p *= lambda / (m + 1);
    q -= p;
  }
  return Q;
}

// The samplers give N > m on exactly TailMeasure(Q(m)) of the 2^64 uniforms: the probability of
// N >= 1 is relatively exact, and so are the mean and the second moment, at every mean.
TEST(CountExactness, TailMeasureIsPoissonDownTo1e12) {
  for (double lambda : TinyToLargeMeans()) {
    const float lf = float(lambda);
    const std::vector<long double> Q = PoissonTailExact(lf);
    PoissonTail c = PoissonTailStart(lf);
    long double mean = 0, second = 0;
    for (int m = 0; m < 64; ++m, PoissonTailAdvance(&c)) {
      const long double measure = (long double)TailMeasure(c.Q) / kTwo64;
      if (m == 0) EXPECT_NEAR(double(measure / Q[0]), 1.0, 1e-6) << "P(N >= 1) at mean " << lambda;
      EXPECT_NEAR(double(measure), double(Q[size_t(m)]), 1e-6 * double(Q[0]) + 1e-300) << "P(N > " << m << ") at " << lambda;
      mean += measure;                 // E N = sum_m P(N > m)
      second += (2 * m + 1) * measure;  // E N^2 = sum_m (2m + 1) P(N > m)
    }
    // float rounding of the running tail, summed over the counts (a bias no run of fewer than ~1e12
    // counts could resolve)
    EXPECT_NEAR(double(mean / lf), 1.0, 2e-6) << "mean at " << lambda;
    EXPECT_NEAR(double(second / (lf + (long double)lf * lf)), 1.0, 4e-6) << "second moment at " << lambda;
  }
}

// Counts of the B passes of one block by the kernel's enumeration (StratifiedBlock's loop).
std::vector<int> StratifiedCounts(float lambda, uint64_t S) {
  std::vector<int> count(kB, 0);
  PoissonTail c = PoissonTailStart(lambda);
  for (; c.m < PBVR_MAX_SMALL_COUNT; PoissonTailAdvance(&c)) {
    PassRanges r = StratifiedPassesAbove(TailMeasure(c.Q), S);
    if (PassRangesEmpty(r)) break;
    for (int slot = r.lo0; slot < r.hi0; ++slot) ++count[size_t(PassSlot(slot))];
    for (int slot = r.lo1; slot < r.hi1; ++slot) ++count[size_t(PassSlot(slot))];
  }
  return count;
}

// Slot r's count is the tail inversion of its grid value U_r = S + r 2^58 (uniform on 2^64 values
// as S is): so each pass has the exact measure above. Checked at random S and at S placed on, just
// below and just above every threshold of every slot.
TEST(CountExactness, StratifiedEnumerationIsTheTailInversionOfEachSlot) {
  RngStream rng = RngStart(pbvr::test::TestSeed(11), 0, 3, 0, PBVR_TAG_COUNT);
  for (double lambda : TinyToLargeMeans()) {
    const float lf = float(lambda);
    std::vector<uint64_t> starts;
    for (int i = 0; i < 300; ++i) starts.push_back(RngUniform64(&rng));
    PoissonTail c = PoissonTailStart(lf);
    for (int m = 0; m < 4; ++m, PoissonTailAdvance(&c))
      for (int r = 0; r < kB; r += 9)
        for (int64_t delta : {-1, 0, 1}) starts.push_back((0 - TailMeasure(c.Q)) - (uint64_t(r) << 58) + uint64_t(delta));
    starts.push_back(0);
    starts.push_back(~uint64_t(0));
    for (uint64_t S : starts) {
      const std::vector<int> count = StratifiedCounts(lf, S);
      bool any = false;
      for (int r = 0; r < kB; ++r) {
        const uint64_t U = S + (uint64_t(r) << 58);
        ASSERT_EQ(count[size_t(PassSlot(r))], int(PoissonTailCount(lf, ~U))) << "mean " << lambda << " S " << S << " slot " << r;
        any = any || count[size_t(r)] > 0;
      }
      if (any) ASSERT_TRUE(StratifiedBlockMayEmit(lf, S)) << "a block with candidates would be skipped: mean " << lambda;
    }
  }
}

// StratifiedBlockMayEmit is sharp as well as conservative: at tiny means it lets through only the
// blocks whose top grid value lies within lambda (1 + 1e-6) of 1, a measure of B lambda.
TEST(CountExactness, StratifiedBlockMayEmitLetsThroughBLambda) {
  for (double lambda : {1e-12, 1e-9, 1e-6, 1e-3}) {
    const float lf = float(lambda);
    // the blocks let through: S mod 2^58 in the top lambda (1 + 1e-6) 2^64 + 1 values of [0, 2^58)
    const uint64_t bound = uint64_t(lf * 1.000001f * 0x1p64f);
    const long double share = ((long double)bound + 1) / 0x1p58L;
    EXPECT_NEAR(double(share / (kB * (long double)lf)), 1.0, 2e-6) << lambda;
    EXPECT_TRUE(StratifiedBlockMayEmit(lf, ~uint64_t(0) - bound));
    EXPECT_FALSE(StratifiedBlockMayEmit(lf, ~uint64_t(0) - bound - 1));
  }
}

// A subdivided child is skipped on its S's high word alone: never where some low word would emit.
TEST(CountExactness, StratifiedBlockMayEmitHighIsConservative) {
  RngStream rng = RngStart(pbvr::test::TestSeed(13), 0, 4, 0, PBVR_TAG_COUNT);
  for (double lambda : {1e-12, 1e-9, 1e-6, 1e-4, 0.01}) {
    const float lf = float(lambda);
    const uint64_t bound = uint64_t(lf * 1.000001f * 0x1p64f);
    std::vector<uint64_t> highs;
    for (int i = 0; i < 2000; ++i) highs.push_back(RngUniform64(&rng) & ~uint64_t(0xFFFFFFFFu));
    for (uint64_t k = 1; k < 64; k += 7)  // ranges at and around each 2^58 boundary and the emit threshold
      for (uint64_t off : {uint64_t(0), uint64_t(1) << 32, bound, bound + (uint64_t(1) << 32), bound + (uint64_t(3) << 32)})
        highs.push_back(((k << 58) - off) & ~uint64_t(0xFFFFFFFFu));
    int skipped = 0;
    for (uint64_t hi : highs) {
      const bool may = StratifiedBlockMayEmitHigh(lf, hi);
      skipped += !may;
      for (uint64_t lo : {uint64_t(0), uint64_t(1), uint64_t(0x7FFFFFFFu), uint64_t(0xFFFFFFFEu), uint64_t(0xFFFFFFFFu)})
        if (StratifiedBlockMayEmit(lf, hi | lo)) ASSERT_TRUE(may) << "mean " << lambda << " high " << hi << " low " << lo;
    }
    if (lambda < 1e-3) EXPECT_GT(skipped, 1900) << "mean " << lambda << ": the high word should decide most skips";
  }
}

// Independent passes: pass g has a candidate iff the geometric gap floor(-log u / lambda) says so; the
// measure of the 64-bit uniforms giving a gap below k, found by bisection on the sampler's own map
// (monotone in W), is 1 - exp(-k lambda).
TEST(CountExactness, IndependentGapMeasureIsGeometricDownTo1e12) {
  for (double lambda : TinyToLargeMeans()) {
    if (lambda >= 1.0 / kB) break;
    const float lf = float(lambda);
    for (int k : {1, 2, kB}) {
      uint64_t lo = 0, hi = ~uint64_t(0);  // the smallest W with gap < k (gaps fall as W grows)
      while (lo < hi) {
        const uint64_t mid = lo + (hi - lo) / 2;
        if (std::floor(NegLogUniform64(mid) / lf) < float(k)) hi = mid;
        else lo = mid + 1;
      }
      const long double measure = ((long double)(~lo) + 1) / kTwo64;
      const long double want = -std::expm1(-(long double)k * lf);
      EXPECT_NEAR(double(measure / want), 1.0, 2e-6) << "P(gap < " << k << ") at mean " << lambda;
    }
  }
}

// Mean and second moment of the counts, Monte Carlo, against Poisson; all comparisons of this test
// at a family-wise rate of 1e-3 (each block total or count is independent across cells).
struct Moments {
  double n = 0, x = 0, x2 = 0, y = 0, y2 = 0;  // x: a cell's sum of counts, y: its sum of squared counts
  void Add(const std::vector<int>& counts) {
    double sx = 0, sy = 0;
    for (int k : counts) { sx += k; sy += double(k) * k; }
    n += 1; x += sx; x2 += sx * sx; y += sy; y2 += sy * sy;
  }
  static double Z(double sum, double sum2, double n, double want) {  // empirical standard error
    const double mean = sum / n, var = std::max(sum2 / n - mean * mean, 1e-300);
    return (mean - want) / std::sqrt(var / n);
  }
};

TEST(CountExactness, MonteCarloMeanAndVarianceArePoisson) {
  const std::vector<double> blockMeans = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 5.0, 9.9};
  const std::vector<double> sampleMeans = {1e-3, 0.5, 9.99, 10.0, 37.0, 1e3, 1e6};
  const int comparisons = int(blockMeans.size()) * 2 * 2 + int(sampleMeans.size()) * 2;
  const double zMax = pbvr::test::BonferroniZ(1e-3, comparisons);
  const uint32_t seed = pbvr::test::TestSeed(5);
  for (double lambda : blockMeans) {
    const float lf = float(lambda);
    const double cells = std::min(1e7, std::max(4e4, 800.0 / (kB * lambda)));  // ~800 candidates at least
    Moments strat, ind;
    for (uint64_t cell = 0; cell < uint64_t(cells); ++cell) {
      RngStream rs = RngStart(seed, 0, cell, 0u, PBVR_TAG_BLOCK_COUNT);  // StratifiedBlock's draw
      strat.Add(StratifiedCounts(lf, RngUniform64(&rs)));
      std::vector<int> count(kB, 0);
      for (PassGaps it = PassGapsStart(seed, 1, cell, lf); it.g < kB; PassGapsNext(&it, it.g + 1)) count[size_t(it.g)] = int(it.count);
      ind.Add(count);
    }
    const double mean = kB * double(lf), second = kB * (double(lf) + double(lf) * lf);
    for (const Moments* mo : {&strat, &ind}) {
      const char* what = mo == &strat ? "stratified" : "independent";
      EXPECT_LT(std::fabs(Moments::Z(mo->x, mo->x2, mo->n, mean)), zMax) << what << " mean at " << lambda;
      EXPECT_LT(std::fabs(Moments::Z(mo->y, mo->y2, mo->n, second)), zMax) << what << " second moment at " << lambda;
    }
  }
  for (double lambda : sampleMeans) {  // SamplePoisson: inversion below 10, PTRS from 10
    const int n = lambda < 0.1 ? 2000000 : 200000;
    double s = 0, s2 = 0;
    for (int i = 0; i < n; ++i) {
      RngStream rng = RngStart(seed, 2, uint64_t(i), 0, PBVR_TAG_COUNT);
      const double k = SamplePoisson(lambda, &rng);
      s += k; s2 += k * k;
    }
    const double m = s / n, var = (s2 - n * m * m) / (n - 1);
    EXPECT_LT(std::fabs(m - lambda) / std::sqrt(lambda / n), zMax) << "mean at " << lambda;
    // the sample variance under Poisson: mean lambda, variance (mu4 - sigma^4) / n = (lambda + 2 lambda^2) / n
    EXPECT_LT(std::fabs(var - lambda) / std::sqrt((lambda + 2 * lambda * lambda) / n), zMax) << "variance at " << lambda;
  }
}

}  // namespace
}  // namespace pbvr::device
