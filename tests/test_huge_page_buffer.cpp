// HugePageBuffer (common/HugePageBuffer.h): a 2 MiB aligned mapping of its own, move-only.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "common/HugePageBuffer.h"

namespace pbvr {
namespace {

TEST(HugePageBuffer, AlignedRoundedWritableAndMovable) {
  HugePageBuffer empty;
  EXPECT_EQ(empty.data(), nullptr);
  EXPECT_EQ(empty.size(), 0u);
  HugePageBuffer a(3 * 1000 * 1000);
  ASSERT_NE(a.data(), nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(a.data()) % HugePageBuffer::kHugePage, 0u);
  EXPECT_EQ(a.size(), 2 * HugePageBuffer::kHugePage);  // rounded up to whole huge pages
  std::memset(a.data(), 0xAB, a.size());                 // every byte is ours
  void* p = a.data();
  HugePageBuffer b(std::move(a));
  EXPECT_EQ(b.data(), p);
  EXPECT_EQ(static_cast<unsigned char*>(b.data())[3 * 1000 * 1000 - 1], 0xAB);
  b.Reserve(HugePageBuffer::kHugePage);  // smaller: kept
  EXPECT_EQ(b.data(), p);
  b.Reserve(5 * HugePageBuffer::kHugePage);  // larger: a new mapping
  EXPECT_EQ(b.size(), 5 * HugePageBuffer::kHugePage);
  std::memset(b.data(), 0, b.size());
}

}  // namespace
}  // namespace pbvr
