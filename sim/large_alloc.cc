#include "sim/large_alloc.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include <malloc.h>
#ifdef __linux__
#include <sys/mman.h>
#include <unistd.h>
#endif
#ifdef OCTSUTURE_HAVE_CHOLMOD
#include <SuiteSparse_config.h>
#endif

namespace octsuture::sim {
namespace {

constexpr std::size_t kLarge = std::size_t{2} << 20;

// The mapped blocks and their sizes.  A block is its mapping's first byte,
// so only a page-aligned pointer needs looking up (any other is malloc's).
struct Mapped {
  std::mutex m;
  std::unordered_map<void*, std::size_t> size;
};
Mapped& Blocks() {
  static Mapped* blocks = new Mapped;  // (never destroyed: blocks may be freed during exit)
  return *blocks;
}
std::size_t PageSize() {
#ifdef __linux__
  static const std::size_t page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  return page;
#else
  return 4096;
#endif
}
// the size of a mapped block, 0 for malloc's
std::size_t MappedSize(void* p) {
  if (reinterpret_cast<std::uintptr_t>(p) % PageSize() != 0) return 0;
  Mapped& b = Blocks();
  const std::lock_guard<std::mutex> lock(b.m);
  const auto it = b.size.find(p);
  return it == b.size.end() ? 0 : it->second;
}

}  // namespace

void* LargeAlloc(std::size_t bytes) {
#ifdef __linux__
  if (bytes >= kLarge) {
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) return nullptr;
    madvise(p, bytes, MADV_HUGEPAGE);
    Mapped& b = Blocks();
    const std::lock_guard<std::mutex> lock(b.m);
    b.size[p] = bytes;
    return p;
  }
#endif
  return std::malloc(bytes);
}

void* LargeCalloc(std::size_t count, std::size_t size) {
  if (size != 0 && count > std::numeric_limits<std::size_t>::max() / size) return nullptr;
  const std::size_t bytes = count * size;
  if (bytes < kLarge) return std::calloc(count, size);
  return LargeAlloc(bytes);  // (a fresh mapping is zero)
}

void LargeFree(void* p) {
  if (!p) return;
#ifdef __linux__
  if (const std::size_t size = MappedSize(p)) {
    {
      Mapped& b = Blocks();
      const std::lock_guard<std::mutex> lock(b.m);
      b.size.erase(p);
    }
    munmap(p, size);
    return;
  }
#endif
  std::free(p);
}

void* LargeRealloc(void* p, std::size_t bytes) {
  if (!p) return LargeAlloc(bytes);
  const std::size_t mapped = MappedSize(p);
  if (!mapped && bytes < kLarge) return std::realloc(p, bytes);
  const std::size_t old = mapped ? mapped : malloc_usable_size(p);
  void* q = LargeAlloc(bytes);
  if (!q) return nullptr;  // (p kept, as realloc keeps it)
  std::memcpy(q, p, std::min(bytes, old));
  LargeFree(p);
  return q;
}

void UseLargeAllocForCholmod() {
#ifdef OCTSUTURE_HAVE_CHOLMOD
  static std::once_flag once;
  std::call_once(once, [] {
    SuiteSparse_config.malloc_func = LargeAlloc;
    SuiteSparse_config.calloc_func = LargeCalloc;
    SuiteSparse_config.realloc_func = LargeRealloc;
    SuiteSparse_config.free_func = LargeFree;
  });
#endif
}

}  // namespace octsuture::sim
