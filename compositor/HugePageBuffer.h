// Host memory for fragment batches (z-buffers, compositing buffers): aligned to 2 MiB and advised for
// transparent huge pages (Linux), left uninitialised, so that a 100 MB batch costs a few hundred
// page faults instead of 25,000 (measured: 0.35 s of page faults per 100 MB in a VM). Header-only:
// node/ (z-buffers) and compositor/ (receive buffers) both use it. Move-only.
#pragma once
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>

namespace pbvr {

class HugePageBuffer {
 public:
  static constexpr size_t kHugePage = size_t(2) << 20;

  HugePageBuffer() = default;
  explicit HugePageBuffer(size_t bytes) : bytes_((bytes + kHugePage - 1) / kHugePage * kHugePage) {
    if (bytes_ == 0) return;
    data_ = std::aligned_alloc(kHugePage, bytes_);
    if (!data_) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    madvise(data_, bytes_, MADV_HUGEPAGE);  // advice only: without THP the memory still works
#endif
  }
  HugePageBuffer(HugePageBuffer&& o) noexcept
      : data_(std::exchange(o.data_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  HugePageBuffer& operator=(HugePageBuffer&& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(bytes_, o.bytes_);
    return *this;
  }
  HugePageBuffer(const HugePageBuffer&) = delete;
  HugePageBuffer& operator=(const HugePageBuffer&) = delete;
  ~HugePageBuffer() { std::free(data_); }

  void* data() const { return data_; }
  size_t size() const { return bytes_; }
  // Grows (contents lost) to at least `bytes`.
  void Reserve(size_t bytes) {
    if (bytes > bytes_) *this = HugePageBuffer(bytes);
  }

 private:
  void* data_ = nullptr;
  size_t bytes_ = 0;
};

}  // namespace pbvr
