// An allocator for the big arrays read or written at random: grid node data, the
// placement's point lattice, a trace volume's winners and chords, dense volumes.
//
// A streamline walks a 256^3 grid (200 MB) touching a new page every few cells;
// with 4 KiB pages nearly every cell change is a TLB miss. Blocks of 2 MiB or more
// are aligned to 2 MiB and marked for transparent huge pages (Linux madvise), so
// one TLB entry covers 512 times as much. Where the kernel declines, nothing
// changes but speed.
#pragma once

#include "util/vec3.h"

#include <cstddef>
#include <cstdlib>
#include <new>
#include <type_traits>
#include <utility>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace flowscene {

template <typename T>
struct LargePageAllocator {
  using value_type = T;
  static constexpr std::size_t huge_page = std::size_t(2) << 20;

  LargePageAllocator() = default;
  template <typename U>
  LargePageAllocator(const LargePageAllocator<U>&) noexcept {}

  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < huge_page) {
      void* p = std::malloc(bytes ? bytes : 1);
      if (!p) throw std::bad_alloc();
      return static_cast<T*>(p);
    }
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    void* p = std::aligned_alloc(huge_page, rounded);
    if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    ::madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure is harmless
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }

  // resize() default-initializes, and leaves numbers, points and vectors as they
  // are: the arrays are filled right after, in parallel, and zeroing them first
  // would fault every page in on one core (joining traced curves zeroed their
  // points so, 2 % of a 10,000-curve trace with the other core idle). Points and
  // vectors are trivially copyable, so their storage holds them without a
  // constructor run. assign(n, value) and resize(n, value) still fill.
  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    if constexpr (!std::is_same_v<U, Point3> && !std::is_same_v<U, Vec3>) ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }

  template <typename U>
  bool operator==(const LargePageAllocator<U>&) const noexcept { return true; }
};

}  // namespace flowscene
