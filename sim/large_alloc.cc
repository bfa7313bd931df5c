#include "sim/large_alloc.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <mutex>

#ifdef __linux__
#include <sys/mman.h>
#endif
#ifdef OCTSUTURE_HAVE_CHOLMOD
#include <SuiteSparse_config.h>
#endif

namespace octsuture::sim {
namespace {

// Every block carries its size and a tag in the 16 bytes before it: a
// mapped block's header is the first 64 bytes of its mapping (the block
// 64-byte aligned), a small one's the first 16 of its malloc'd chunk.
constexpr std::uint64_t kMapped = 0x6f6374737574304dULL, kSmall = 0x6f63747375743053ULL;
constexpr std::size_t kMappedHeader = 64, kSmallHeader = 16;
constexpr std::size_t kLarge = std::size_t{2} << 20;

std::uint64_t TagOf(const void* p) {
  std::uint64_t tag;
  std::memcpy(&tag, static_cast<const char*>(p) - 8, 8);
  return tag;
}
std::size_t SizeOf(const void* p) {
  std::uint64_t size;
  std::memcpy(&size, static_cast<const char*>(p) - 16, 8);
  return static_cast<std::size_t>(size);
}
void* Tag(char* block, std::size_t header, std::size_t bytes, std::uint64_t tag) {
  char* p = block + header;
  const std::uint64_t size = bytes;
  std::memcpy(p - 16, &size, 8);
  std::memcpy(p - 8, &tag, 8);
  return p;
}

}  // namespace

void* LargeAlloc(std::size_t bytes) {
#ifdef __linux__
  if (bytes >= kLarge && bytes <= std::numeric_limits<std::size_t>::max() - kMappedHeader) {
    void* m = mmap(nullptr, bytes + kMappedHeader, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return nullptr;
    madvise(m, bytes + kMappedHeader, MADV_HUGEPAGE);
    return Tag(static_cast<char*>(m), kMappedHeader, bytes, kMapped);
  }
#endif
  if (bytes > std::numeric_limits<std::size_t>::max() - kSmallHeader) return nullptr;
  void* m = std::malloc(bytes + kSmallHeader);
  return m ? Tag(static_cast<char*>(m), kSmallHeader, bytes, kSmall) : nullptr;
}

void* LargeCalloc(std::size_t count, std::size_t size) {
  if (size != 0 && count > std::numeric_limits<std::size_t>::max() / size) return nullptr;
  const std::size_t bytes = count * size;
  void* p = LargeAlloc(bytes);
  // (a fresh mapping is zero already)
  if (p && TagOf(p) == kSmall) std::memset(p, 0, bytes);
  return p;
}

void LargeFree(void* p) {
  if (!p) return;
  const std::uint64_t tag = TagOf(p);
#ifdef __linux__
  if (tag == kMapped) {
    munmap(static_cast<char*>(p) - kMappedHeader, SizeOf(p) + kMappedHeader);
    return;
  }
#endif
  if (tag == kSmall) {
    std::free(static_cast<char*>(p) - kSmallHeader);
    return;
  }
  std::free(p);  // from malloc
}

void* LargeRealloc(void* p, std::size_t bytes) {
  if (!p) return LargeAlloc(bytes);
  const std::uint64_t tag = TagOf(p);
  if (tag != kMapped && tag != kSmall) return std::realloc(p, bytes);  // from malloc
  void* q = LargeAlloc(bytes);
  if (!q) return nullptr;  // (p kept, as realloc keeps it)
  std::memcpy(q, p, std::min(bytes, SizeOf(p)));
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
