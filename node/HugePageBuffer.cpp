#include "node/HugePageBuffer.h"

#include <sys/mman.h>

#include <cstdlib>
#include <new>
#include <utility>

namespace pbvr {

constexpr size_t kHugePage = size_t(2) << 20;

HugePageBuffer::HugePageBuffer(size_t bytes) : bytes_((bytes + kHugePage - 1) / kHugePage * kHugePage) {
  data_ = std::aligned_alloc(kHugePage, bytes_);
  if (!data_) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(data_, bytes_, MADV_HUGEPAGE);  // advice only: without THP the memory still works
#endif
}

HugePageBuffer::HugePageBuffer(HugePageBuffer&& o) noexcept
    : data_(std::exchange(o.data_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}

HugePageBuffer& HugePageBuffer::operator=(HugePageBuffer&& o) noexcept {
  std::swap(data_, o.data_);
  std::swap(bytes_, o.bytes_);
  return *this;
}

HugePageBuffer::~HugePageBuffer() { std::free(data_); }

}  // namespace pbvr
