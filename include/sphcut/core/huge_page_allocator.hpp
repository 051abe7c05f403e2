#pragma once
// An allocator for the operator's block arrays: large arrays are mapped with transparent
// huge pages requested (Linux madvise), small ones come from malloc. On the VMs we run on a
// 4 kB page costs about 10 us to fault in, as much as the arithmetic a cut does on it, while
// a 2 MB page costs about 0.5 ms (docs/performance.md): a cut that stores the rows it changes
// (compiled_operator.hpp) writes megabytes of fresh memory. No Debian-packaged library
// offers a standard allocator that asks for huge pages, so this one is written here; where
// the kernel has them off, the mapping is an ordinary anonymous one.
#include <cstddef>
#include <new>

namespace sphcut {

namespace detail {
void* allocate_huge_page_backed(std::size_t bytes);
void deallocate_huge_page_backed(void* p, std::size_t bytes) noexcept;
}  // namespace detail

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(detail::allocate_huge_page_backed(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    detail::deallocate_huge_page_backed(p, n * sizeof(T));
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace sphcut
