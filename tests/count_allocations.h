// Every allocation through operator new counted, for the checks that a
// cycle allocates nothing (the EGM codec's test, the link's benchmark).
// Include in exactly one source file of a program: it replaces the
// program's global operator new and delete.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace octsuture::testing {
inline std::atomic<long>& Allocations() {
  static std::atomic<long> n{0};
  return n;
}
}  // namespace octsuture::testing

void* operator new(std::size_t n) {
  octsuture::testing::Allocations().fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// (the replaced operator new's blocks are malloc's: freeing them is right)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
