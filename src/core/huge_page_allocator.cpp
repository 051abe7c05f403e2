#include "sphcut/core/huge_page_allocator.hpp"

#include <sys/mman.h>

#include <cstdlib>

namespace sphcut::detail {
namespace {

// Below this an array is malloc's: a mapping per small array would waste address space
// and system calls, and huge pages only help from 2 MB on.
constexpr std::size_t kMappedFrom = std::size_t{2} << 20;

}  // namespace

void* allocate_huge_page_backed(std::size_t bytes) {
  if (bytes < kMappedFrom) {
    void* p = std::malloc(bytes == 0 ? 1 : bytes);
    if (p == nullptr) throw std::bad_alloc();
    return p;
  }
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  // Advice only: where the kernel refuses it, the pages stay 4 kB ones.
  madvise(p, bytes, MADV_HUGEPAGE);
#endif
  return p;
}

void deallocate_huge_page_backed(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes < kMappedFrom) {
    std::free(p);
    return;
  }
  munmap(p, bytes);
}

}  // namespace sphcut::detail
