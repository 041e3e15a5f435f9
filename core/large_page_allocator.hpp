#pragma once
// An allocator for big numeric buffers (a BTF tensor is gigabytes): blocks of 4 MiB or more are
// aligned to 2 MiB and marked for transparent huge pages (madvise MADV_HUGEPAGE), so touching
// them first costs one page fault per 2 MiB instead of per 4 KiB. Measured on this project's
// machine (a VM, THP in "madvise" mode): first writing 1 GiB took 2.24 s with 4 KiB pages and
// 0.16 s with huge pages (docs/model-performance.md). Smaller blocks are plain 64-byte aligned.
// Elements made without a value are left uninitialised (see construct).
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>
#include <utility>

namespace btfkit {

template <typename T>
struct LargePageAllocator {
  using value_type = T;
  static constexpr std::size_t kHugePage = std::size_t(2) << 20;
  static constexpr std::size_t kLargeBlock = std::size_t(4) << 20;

  LargePageAllocator() = default;
  template <typename U>
  LargePageAllocator(const LargePageAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / 2 / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    const std::size_t align = bytes >= kLargeBlock ? kHugePage : 64;
    void* p = std::aligned_alloc(align, (bytes + align - 1) / align * align);  // size a multiple of align
    if (!p) throw std::bad_alloc();
    if (align == kHugePage) madvise(p, bytes, MADV_HUGEPAGE);  // advice only: no huge pages is no error
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  // Default-initialised, not zeroed: vector(n) and resize(n) leave the values to whoever writes
  // them first (in parallel, which also spreads the page faults); assign(n, x) still fills.
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }

  template <typename U>
  bool operator==(const LargePageAllocator<U>&) const noexcept { return true; }
};

}  // namespace btfkit
