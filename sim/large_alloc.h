// Memory for the simulator's large blocks (the stiffness's assembly and
// CHOLMOD's factor and work space): a block of 2 MB or more is mapped on its
// own, page-aligned, and marked for transparent huge pages, which the
// kernel gives in its default (madvise) mode only to memory that asks; the
// block then costs one page fault per 2 MB instead of 512.  Smaller blocks
// are malloc's own, so LargeFree and LargeRealloc also take malloc's.
#pragma once

#include <cstddef>
#include <limits>
#include <new>

namespace octsuture::sim {

void* LargeAlloc(std::size_t bytes);  // null where there is no memory
void* LargeCalloc(std::size_t count, std::size_t size);
void* LargeRealloc(void* p, std::size_t bytes);
// p from the functions above, from malloc, or null
void LargeFree(void* p);

// CHOLMOD's allocations through the functions above, from the first call on
// (blocks it had from malloc before are still freed rightly)
void UseLargeAllocForCholmod();

template <class T>
struct LargeAllocator {
  using value_type = T;
  LargeAllocator() = default;
  template <class U>
  LargeAllocator(const LargeAllocator<U>&) {}
  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    void* p = LargeAlloc(n * sizeof(T));
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) { LargeFree(p); }
  template <class U>
  bool operator==(const LargeAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const LargeAllocator<U>&) const { return false; }
};

}  // namespace octsuture::sim
