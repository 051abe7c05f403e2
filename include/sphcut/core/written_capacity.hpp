#pragma once
// Capacity whose pages are already written. On the VMs we measure on, the first write to a
// 4 kB page costs about 7-10 us (docs/performance.md "Fresh pages"): an array a frame grows
// into for the first time can cost more than the frame's arithmetic. Set-up code reserves
// such arrays with this, so that the frames that later fill them find their pages mapped.
#include <cstddef>
#include <vector>

namespace sphcut {

// Makes `v`'s capacity at least `count` elements and writes all of it once (with `fill`,
// then dropped again): size and contents are unchanged. `fill` is explicit because Eigen's
// fixed-size types leave default-constructed elements unwritten.
template <class T, class Allocator>
void reserve_written(std::vector<T, Allocator>& v, std::size_t count, const T& fill) {
  const std::size_t size = v.size();
  v.reserve(count);
  v.resize(v.capacity(), fill);
  v.resize(size);
}

}  // namespace sphcut
