// Pass sampling (node/device/kernels/PassSampling.h): every pass's count is exactly Poisson(lambda) in both
// schemes; the stratified scheme's block totals vary far less; the enumeration matches direct inversion.
// Statistical checks at 5 SE each (about 700 of them: family-wise false-alarm rate below 5e-4 by
// Bonferroni, P(|Z| > 5) = 5.7e-7 each); variance ratios to 0.06 (6 SE); seeds from $PBVR_TEST_SEED.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "node/device/DeviceMath.h"
#include "tests/StatTest.h"

namespace pbvr::device {
namespace {

constexpr int kB = PBVR_PASS_BLOCK;

// Counts of the B passes of one block, by the kernel's enumeration (StratifiedBlock's loop).
std::vector<int> StratifiedCounts(float lambda, uint64_t s) {
  std::vector<int> count(kB, 0);
  PoissonTail c = PoissonTailStart(lambda);
  for (; c.m < PBVR_MAX_SMALL_COUNT; PoissonTailAdvance(&c)) {
    PassRanges r = StratifiedPassesAbove(TailMeasure(c.Q), s);
    if (PassRangesEmpty(r)) break;
    for (int slot = r.lo0; slot < r.hi0; ++slot) ++count[PassSlot(slot)];
    for (int slot = r.lo1; slot < r.hi1; ++slot) ++count[PassSlot(slot)];
  }
  return count;
}

std::vector<int> IndependentCounts(float lambda, uint64_t cell) {
  std::vector<int> count(kB, 0);
  for (PassGaps it = PassGapsStart(pbvr::test::TestSeed(9), 0, cell, lambda); it.g < kB; PassGapsNext(&it, it.g + 1))
    count[it.g] = int(it.count);
  return count;
}

// Poisson inverse CDF by direct summation in double.
int InversePoisson(double lambda, double u) {
  double p = std::exp(-lambda), F = p;
  int k = 0;
  while (u > F && k < 200) { ++k; p *= lambda / k; F += p; }
  return k;
}

double PoissonPmf(double lambda, int k) { return std::exp(-lambda + k * std::log(lambda) - std::lgamma(k + 1.0)); }

// Asserts the histogram of `samples` matches Poisson(lambda) within 5 standard errors per bin.
void ExpectPoisson(const std::vector<int>& samples, double lambda, const std::string& what) {
  const double n = double(samples.size());
  std::vector<double> hist(40, 0.0);
  double mean = 0;
  for (int k : samples) { hist[std::min(k, 39)] += 1; mean += k / n; }
  EXPECT_NEAR(mean, lambda, 5 * std::sqrt(lambda / n)) << what;
  for (int k = 0; k < 39; ++k) {
    const double p = PoissonPmf(lambda, k);
    EXPECT_NEAR(hist[k] / n, p, 5 * std::sqrt(p * (1 - p) / n) + 1e-4) << what << " k=" << k;
  }
}

TEST(PassSampling, StratifiedEnumerationIsInversionOfTheShiftedGrid) {
  RngStream rng = RngStart(pbvr::test::TestSeed(1), 0, 5, 0, PBVR_TAG_COUNT);
  for (float lambda : {0.01f, 0.3f, 1.0f, 4.5f, 9.9f})
    for (int trial = 0; trial < 200; ++trial) {
      const uint64_t s = RngUniform64(&rng);
      const std::vector<int> count = StratifiedCounts(lambda, s);
      int mismatches = 0;
      for (int g = 0; g < kB; ++g) {
        const double u = double(s + (uint64_t(PassSlot(g)) << 58)) * 0x1p-64;
        // float rounding may move a grid point across a threshold only when it is within 1e-5 of it
        const int direct = InversePoisson(lambda, u);
        const int near = std::abs(InversePoisson(lambda, u + 1e-5) - InversePoisson(lambda, u - 1e-5));
        if (count[g] != direct && near == 0) ++mismatches;
      }
      ASSERT_EQ(mismatches, 0) << "lambda " << lambda << " s " << s;
    }
}

// The kernel skips subdivided children for which this says no: it must never say no to a block with
// a candidate, and should say no to most blocks of tiny means (else it saves nothing).
TEST(PassSampling, StratifiedBlockMayEmitIsConservativeAndSharp) {
  RngStream rng = RngStart(pbvr::test::TestSeed(3), 0, 9, 0, PBVR_TAG_COUNT);
  for (float lambda : {1e-7f, 1e-5f, 1e-3f, 0.005f, 0.0155f, 0.0157f, 0.1f, 2.0f}) {
    int skipped = 0;
    const int n = 200000;
    for (int trial = 0; trial < n; ++trial) {
      const uint64_t s = RngUniform64(&rng);
      const std::vector<int> count = StratifiedCounts(lambda, s);
      const bool any = std::any_of(count.begin(), count.end(), [](int c) { return c > 0; });
      if (StratifiedBlockMayEmit(lambda, s)) continue;
      ++skipped;
      ASSERT_FALSE(any) << "lambda " << lambda << " s " << s << ": a block with candidates would be skipped";
    }
    // P(some pass of the block has a candidate) = min(1, B (1 - e^-lambda)): the rest may be skipped
    const double emptyShare = std::max(0.0, 1.0 - kB * -std::expm1(-double(lambda)));
    EXPECT_NEAR(double(skipped) / n, emptyShare, 0.01) << "lambda " << lambda;
  }
}

// The slot of pass g is g's 6-bit reversal: an involution, and the first 2^k passes take every
// 64/2^k-th slot (the stratification of any leading power of two of passes).
TEST(PassSampling, PassSlotIsTheBitReversal) {
  for (int g = 0; g < kB; ++g) {
    int reversed = 0;
    for (int bit = 0; bit < 6; ++bit)
      if (g & (1 << bit)) reversed |= 32 >> bit;
    EXPECT_EQ(PassSlot(g), reversed) << g;
    EXPECT_EQ(PassSlot(PassSlot(g)), g);
  }
  for (int k = 0; k <= 6; ++k) {
    std::vector<int> slots;
    for (int g = 0; g < (1 << k); ++g) slots.push_back(PassSlot(g));
    std::sort(slots.begin(), slots.end());
    for (int j = 0; j < (1 << k); ++j) EXPECT_EQ(slots[size_t(j)], j * (kB >> k));
  }
}

// A batch covering passes [w0, w1) of a block enumerates the slots in SlotBits(range) & PassSlotMask:
// exactly the slots of the range whose pass lies in [w0, w1), lowest first.
TEST(PassSampling, SlotMasksSelectTheBatchPasses) {
  EXPECT_EQ(PassSlotMask(0, kB), ~uint64_t(0));
  EXPECT_EQ(SlotBits(0, kB), ~uint64_t(0));
  EXPECT_EQ(SlotBits(5, 5), 0u);
  for (int w0 = 0; w0 < kB; w0 += 7)
    for (int w1 = w0; w1 <= kB; w1 += 5)
      for (int lo = 0; lo <= kB; lo += 9)
        for (int hi = lo; hi <= kB; hi += 11) {
          std::vector<int> expected, got;
          for (int slot = lo; slot < hi; ++slot)
            if (PassSlot(slot) >= w0 && PassSlot(slot) < w1) expected.push_back(slot);
          for (uint64_t bits = SlotBits(lo, hi) & PassSlotMask(w0, w1); bits; bits &= bits - 1) got.push_back(LowestBit(bits));
          ASSERT_EQ(got, expected) << "passes [" << w0 << ", " << w1 << ") slots [" << lo << ", " << hi << ")";
        }
}

TEST(PassSampling, EveryPassIsPoissonInBothSchemes) {
  RngStream rng = RngStart(pbvr::test::TestSeed(2), 0, 6, 0, PBVR_TAG_COUNT);
  for (float lambda : {0.05f, 0.7f, 3.0f, 9.5f}) {
    std::vector<int> strat0, strat37, ind0, ind37;
    for (int cell = 0; cell < 40000; ++cell) {
      const std::vector<int> s = StratifiedCounts(lambda, RngUniform64(&rng));
      const std::vector<int> i = IndependentCounts(lambda, uint64_t(cell));
      strat0.push_back(s[0]); strat37.push_back(s[37]);
      ind0.push_back(i[0]); ind37.push_back(i[37]);
    }
    ExpectPoisson(strat0, lambda, "stratified pass 0");
    ExpectPoisson(strat37, lambda, "stratified pass 37");
    ExpectPoisson(ind0, lambda, "independent pass 0");
    ExpectPoisson(ind37, lambda, "independent pass 37");
  }
}

// Totals over the first n passes of a block (what a frame of n passes sums): Poisson(n lambda) for
// independent passes; for stratified ones nearly n lambda whatever the prefix (bit-reversed slots).
TEST(PassSampling, PrefixTotalsIndependentArePoissonStratifiedAreNearlyExact) {
  RngStream rng = RngStart(pbvr::test::TestSeed(3), 0, 7, 0, PBVR_TAG_COUNT);
  for (float lambda : {0.2f, 2.0f})
    for (int prefix : {16, 32, 49, 64}) {
      const int n = 20000;
      double si = 0, si2 = 0, ss = 0, ss2 = 0, cross = 0;
      for (int cell = 0; cell < n; ++cell) {
        const std::vector<int> ind = IndependentCounts(lambda, uint64_t(cell) + 1000000);
        const std::vector<int> strat = StratifiedCounts(lambda, RngUniform64(&rng));
        double ti = 0, ts = 0;
        for (int g = 0; g < prefix; ++g) { ti += ind[g]; ts += strat[g]; }
        si += ti; si2 += ti * ti; ss += ts; ss2 += ts * ts;
        cross += double(ind[10]) * ind[11];
      }
      const double mean = prefix * lambda;
      const double mi = si / n, vi = si2 / n - mi * mi, ms = ss / n, vs = ss2 / n - ms * ms;
      EXPECT_NEAR(mi, mean, 5 * std::sqrt(mean / n)) << prefix;
      EXPECT_NEAR(vi / mean, 1.0, 0.06) << "independent total of " << prefix << " passes is Poisson";
      const double l2 = double(lambda) * lambda;
      EXPECT_NEAR(cross / n, l2, 5 * (lambda + l2) / std::sqrt(n)) << "independent neighbouring passes are uncorrelated";
      EXPECT_NEAR(ms, mean, 5 * std::sqrt(0.1 * mean / n) + 1e-3) << prefix;
      EXPECT_LT(vs, 0.2 * mean) << "stratified total of " << prefix << " passes varies far less than Poisson";
    }
}

}  // namespace
}  // namespace pbvr::device
