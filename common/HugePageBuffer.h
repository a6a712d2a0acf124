// Host memory for fragment batches (z-buffers, compositing buffers): aligned to 2 MiB and advised for
// transparent huge pages (Linux), left uninitialised, so that a batch takes far fewer page faults
// than in small pages, which are slow to touch fresh in a VM (docs/performance.md). Header-only:
// node/ (z-buffers) and compositor/ (receive buffers) both use it. Move-only.
#pragma once
#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <new>
#include <utility>

namespace pbvr {

class HugePageBuffer {
 public:
  static constexpr size_t kHugePage = size_t(2) << 20;

  HugePageBuffer() = default;
  // A mapping of its own (never heap memory already touched in small pages), 2 MiB aligned.
  explicit HugePageBuffer(size_t bytes) : bytes_((bytes + kHugePage - 1) / kHugePage * kHugePage) {
    if (bytes_ == 0) return;
    void* m = mmap(nullptr, bytes_ + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) throw std::bad_alloc();
    const size_t lead = (kHugePage - reinterpret_cast<uintptr_t>(m) % kHugePage) % kHugePage;
    if (lead) munmap(m, lead);
    if (kHugePage - lead) munmap(static_cast<char*>(m) + lead + bytes_, kHugePage - lead);
    data_ = static_cast<char*>(m) + lead;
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
  ~HugePageBuffer() {
    if (data_) munmap(data_, bytes_);
  }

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
