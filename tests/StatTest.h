// Statistical tests with a stated false-alarm rate: the z bound that a comparison passes with
// probability 1 - alpha under its null hypothesis, alpha split over a test's comparisons
// (Bonferroni), and seeds that $PBVR_TEST_SEED replaces (scripts/fresh-seeds.sh), defaulting to the
// fixed ones so that CI stays reproducible. tests/README.md lists each test's rate.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace pbvr::test {

// z with P(|Z| > z) = alpha for a standard normal Z (erfc inverted by bisection).
inline double TwoSidedZ(double alpha) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// The per-comparison bound of `comparisons` two-sided z tests with family-wise rate familyAlpha.
inline double BonferroniZ(double familyAlpha, int comparisons) { return TwoSidedZ(familyAlpha / comparisons); }

// The seed of a statistical test: `fixed` unless PBVR_TEST_SEED is set, then a mix of both (so one
// variable gives every test, and every stream of a test, a fresh seed of its own).
inline uint32_t TestSeed(uint32_t fixed) {
  const char* env = std::getenv("PBVR_TEST_SEED");
  if (!env || !*env) return fixed;
  uint64_t x = std::strtoull(env, nullptr, 10) * 0x9E3779B97F4A7C15ull + fixed;
  x ^= x >> 30; x *= 0xBF58476D1CE4E5B9ull; x ^= x >> 27; x *= 0x94D049BB133111EBull; x ^= x >> 31;  // splitmix64
  return uint32_t(x) | 1u;
}

}  // namespace pbvr::test
