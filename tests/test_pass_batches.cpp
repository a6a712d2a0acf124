// The cut of a frame's passes into batches (mpi/PassBatches.h).
#include <gtest/gtest.h>

#include "mpi/PassBatches.h"
#include "node/Scene.h"

namespace pbvr {
namespace {

uint32_t Batches(uint32_t passes, uint32_t perBatch) { return (passes + perBatch - 1) / perBatch; }

TEST(PassBatches, EqualBatchesWithinTheStretchedBudget) {
  for (uint32_t n = 1; n <= 300; ++n)
    for (uint32_t b = 1; b <= 80; ++b) {
      const uint32_t r = PassesPerBatch(n, b), k = Batches(n, r), fit = std::min(b, n);
      ASSERT_GE(r, 1u);
      ASSERT_LE(r, fit + fit / 8) << n << " passes, budget " << b;
      ASSERT_LE(k, Batches(n, fit)) << "never more visits than batches of the budget";
      ASSERT_LT(uint64_t(r) * (k - 1), n) << "no empty batch";
      ASSERT_LT(uint64_t(r) * k - n, k) << "batch sizes differ by at most one";
    }
}

TEST(PassBatches, ATailBatchIsFoldedIntoTheOthers) {
  EXPECT_EQ(PassesPerBatch(49, 16), 17u);    // 3 visits, not 16 + 16 + 16 + 1
  EXPECT_EQ(PassesPerBatch(100, 16), 17u);   // 6 visits, not 7
  EXPECT_EQ(PassesPerBatch(48, 16), 16u);    // already even
  EXPECT_EQ(PassesPerBatch(40, 16), 14u);    // 3 visits either way: less memory
  EXPECT_EQ(PassesPerBatch(15, 7), 5u);      // a budget under 8 is never stretched
  EXPECT_EQ(PassesPerBatch(49, 64), 49u);
  EXPECT_EQ(PassesPerBatch(49, 0), 1u);      // at least one pass per batch
  EXPECT_EQ(PassesPerBatch(0, 16), 1u);
}

// The default batch memory (RenderSpec::BatchMemoryMB): 1/8 of all passes' z-buffers within 128-256 MB,
// 256 with subdivision; a set value always wins.
TEST(PassBatches, DefaultBatchMemoryGrowsWithTheFrame) {
  RenderSpec r;
  const double perPass = 2.0;  // MB: 512 x 512 x 8 bytes
  EXPECT_EQ(r.BatchMemoryMB(49 * perPass), 128.0);     // the paper's 49 passes at 512^2 in one batch
  EXPECT_EQ(PassesPerBatch(49, uint32_t(r.BatchMemoryMB(49 * perPass) / perPass)), 49u);
  EXPECT_EQ(r.BatchMemoryMB(100 * perPass), 128.0);    // 2 batches of 50
  EXPECT_EQ(r.BatchMemoryMB(512 * perPass), 128.0);    // 8 batches of 64
  EXPECT_EQ(r.BatchMemoryMB(1024 * perPass), 256.0);   // 8 batches of 128
  EXPECT_EQ(r.BatchMemoryMB(4096 * perPass), 256.0);   // capped
  r.subdivide = 2;
  EXPECT_EQ(r.BatchMemoryMB(49 * perPass), 256.0);
  r.batchMemoryMB = 10;
  EXPECT_EQ(r.BatchMemoryMB(1024 * perPass), 10.0);
}

}  // namespace
}  // namespace pbvr
