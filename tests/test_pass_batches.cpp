// The cut of a frame's passes into batches (mpi/PassBatches.h).
#include <gtest/gtest.h>

#include <vector>

#include "mpi/PassBatches.h"
#include "node/scene/Scene.h"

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

// CutPasses: the same number of batches as PassesPerBatch's, covering the passes, none larger than
// the budget or PassesPerBatch's size, from any first pass.
TEST(PassBatches, CutPassesKeepsTheVisitsAndTheMemory) {
  for (uint32_t first : {0u, 10u, 63u, 64u, 100u})
    for (uint32_t n = 1; n <= 300; ++n)
      for (uint32_t b = 1; b <= 140; b += 3) {
        const std::vector<uint32_t> cut = CutPasses(first, n, b);
        const uint32_t even = PassesPerBatch(n, b), cap = std::max(even, std::min(b, n));
        ASSERT_EQ(cut.size(), Batches(n, even)) << first << " + " << n << " passes, budget " << b;
        uint32_t sum = 0;
        for (uint32_t k : cut) {
          ASSERT_GE(k, 1u);
          ASSERT_LE(k, cap) << first << " + " << n << " passes, budget " << b;
          sum += k;
        }
        ASSERT_EQ(sum, n);
      }
}

// Batch ends move to blocks of PBVR_PASS_BLOCK (64) passes where the budget or the batches left allow.
TEST(PassBatches, CutPassesEndsBatchesOnBlocks) {
  EXPECT_EQ(CutPasses(0, 100, 64), (std::vector<uint32_t>{64, 36}));  // not 50 + 50
  EXPECT_EQ(CutPasses(10, 100, 64), (std::vector<uint32_t>{54, 46}));  // passes 10-63, 64-109
  EXPECT_EQ(CutPasses(0, 300, 128), (std::vector<uint32_t>{128, 128, 44}));
  EXPECT_EQ(CutPasses(0, 1024, 128), std::vector<uint32_t>(8, 128));
  EXPECT_EQ(CutPasses(0, 49, 64), (std::vector<uint32_t>{49}));
  EXPECT_EQ(CutPasses(0, 49, 16), (std::vector<uint32_t>{17, 16, 16}));  // within block 0 anyway
  EXPECT_EQ(CutPasses(40, 60, 36), (std::vector<uint32_t>{24, 36}));    // back: passes 40-63, 64-99
  EXPECT_EQ(CutPasses(40, 60, 32), (std::vector<uint32_t>{30, 30}));    // ... unless the rest would not fit
  EXPECT_EQ(CutPasses(0, 200, 64), (std::vector<uint32_t>{67, 67, 66}));  // no room to move: 3 visits stay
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

// Where the visits are the work (many more cells than pixels): a frame whose passes' z-buffers fit
// the given cap (RenderSession: the 4 blocks one visit filters, at most 1 GB) in one batch, at least
// 128 MB; bigger frames, subdivision and a set value as before.
TEST(PassBatches, VisitBoundFramesTakeOneBatch) {
  RenderSpec r;
  const double perPass = 2.0, cap = 4 * 64 * perPass;  // 512 MB: 256 passes at 512^2
  EXPECT_EQ(r.BatchMemoryMB(49 * perPass, true, cap), 128.0);
  EXPECT_EQ(r.BatchMemoryMB(256 * perPass, true, cap), 512.0);  // one visit of each cell
  EXPECT_EQ(CutPasses(0, 256, uint32_t(r.BatchMemoryMB(256 * perPass, true, cap) / perPass)),
            std::vector<uint32_t>{256});
  EXPECT_EQ(r.BatchMemoryMB(256 * perPass, false, cap), 128.0);  // the default: 4 batches of 64
  EXPECT_EQ(r.BatchMemoryMB(1024 * perPass, true, cap), 256.0);  // past the cap: the default
  r.subdivide = 1;
  EXPECT_EQ(r.BatchMemoryMB(256 * perPass, true, cap), 256.0);
  r.batchMemoryMB = 10;
  EXPECT_EQ(r.BatchMemoryMB(256 * perPass, true, cap), 10.0);
}

}  // namespace
}  // namespace pbvr
