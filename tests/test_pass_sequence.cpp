// The pass sequence (node/device/kernels/PassSequence.h): Sobol' dimensions 2-5 as the kernel's
// table gives them, checked against the defining properties of a Sobol' sequence rather than
// against a copy of the table: every dimension is a (0, 1)-sequence in base 2, and each dimension
// paired with the van der Corput sequence (the pass's grid slot, PassSampling.h), and each pair of
// dimensions, is a (t, m, 2)-net with t no larger than a Sobol' sequence's bound (the sum of deg - 1
// over the pair's primitive polynomials, of degrees 1, 2, 3, 3 here), so the passes whose slots lie
// in a range carry evenly spread positions. Exact combinatorial checks: nothing here is statistical.
#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <vector>

#include "node/device/DeviceMath.h"

namespace pbvr::device {
namespace {

// The van der Corput radical inverse of G in 32 bits, from G's bits one by one.
uint32_t VanDerCorput(uint32_t G) {
  uint32_t r = 0;
  for (int i = 0; i < 32; ++i) r |= ((G >> i) & 1u) << (31 - i);
  return r;
}

// Whether the 2^m points (a[i], b[i]) are a (t, m, 2)-net in base 2: every box
// [x 2^-k, (x + 1) 2^-k) x [y 2^-l, (y + 1) 2^-l) with k + l = m - t holds exactly 2^t of them.
bool IsNet(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b, int m, int t) {
  for (int k = 0; k <= m - t; ++k) {
    const int l = m - t - k;
    std::map<std::pair<uint32_t, uint32_t>, int> boxes;
    for (size_t i = 0; i < a.size(); ++i)
      ++boxes[{k ? a[i] >> (32 - k) : 0u, l ? b[i] >> (32 - l) : 0u}];
    if (boxes.size() != (size_t(1) << (m - t))) return false;
    for (const auto& [box, n] : boxes)
      if (n != (1 << t)) return false;
  }
  return true;
}

TEST(PassSequence, EveryDimensionPutsEachAlignedRunOfPassesOnAGrid) {
  // A (0, 1)-sequence: for any k, the points of passes [a 2^k, (a + 1) 2^k) take each interval of
  // width 2^-k exactly once, so any power-of-two run of passes from 0 stratifies each uniform.
  for (int d = 0; d < 4; ++d)
    for (int k = 1; k <= 14; ++k)
      for (uint32_t a : {0u, 1u, 3u, 1000u}) {
        std::vector<int> hits(size_t(1) << k, 0);
        for (uint32_t G = a << k; G < (a + 1) << k; ++G) ++hits[SobolWord(G, d) >> (32 - k)];
        for (int h : hits) ASSERT_EQ(h, 1) << "dimension " << d + 2 << ", k " << k << ", run " << a;
      }
}

// Sobol' t bound of dimension d + 2 (deg - 1 of its primitive polynomial); the slot's is 0.
constexpr int kT[4] = {0, 1, 2, 2};

TEST(PassSequence, EachDimensionWithTheSlotIsANet) {
  // With the slot's van der Corput value, a (t, m, 2)-net: the first 2^m passes whose slot lies in
  // an interval of length 2^-j hold positions spread over every 2^(j + t - m) of each axis.
  for (int m = 4; m <= 12; ++m) {
    std::vector<uint32_t> slot, x;
    for (uint32_t G = 0; G < (1u << m); ++G) slot.push_back(VanDerCorput(G));
    for (int d = 0; d < 4; ++d) {
      x.clear();
      for (uint32_t G = 0; G < (1u << m); ++G) x.push_back(SobolWord(G, d));
      EXPECT_TRUE(IsNet(slot, x, m, kT[d])) << "dimension " << d + 2 << ", m " << m;
    }
  }
  // Dimension 2 with the slot is a (0, m, 2)-net, dimension 3 is not: the check can fail.
  std::vector<uint32_t> slot, x;
  for (uint32_t G = 0; G < 1024; ++G) slot.push_back(VanDerCorput(G)), x.push_back(SobolWord(G, 1));
  EXPECT_FALSE(IsNet(slot, x, 10, 0));
}

TEST(PassSequence, PositionDimensionsArePairwiseNets) {
  // The three position uniforms and the thinning uniform, pairwise, over the first 2^m passes.
  for (int m = 4; m <= 12; ++m) {
    std::vector<std::vector<uint32_t>> x(4);
    for (uint32_t G = 0; G < (1u << m); ++G)
      for (int d = 0; d < 4; ++d) x[d].push_back(SobolWord(G, d));
    for (int d = 0; d < 4; ++d)
      for (int e = d + 1; e < 4; ++e)
        EXPECT_TRUE(IsNet(x[d], x[e], m, kT[d] + kT[e])) << "dimensions " << d + 2 << ", " << e + 2 << ", m " << m;
  }
}

}  // namespace
}  // namespace pbvr::device
