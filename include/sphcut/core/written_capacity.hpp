#pragma once
// Capacity whose pages are already written. On the VMs we measure on, the first write to a
// 4 kB page costs about 7-10 us (docs/performance.md "Fresh pages out of the frames"): an array a
// frame grows into for the first time can cost more than the frame's arithmetic. Set-up code
// reserves such arrays with this, so that the frames that later fill them find their pages mapped.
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

// reserve_written only when the capacity is below `count`, for code that runs often (a full
// surface extraction may come every frame) and must not write the same capacity again each
// time. Capacity a vector's own growth added beyond its size stays unwritten.
template <class T, class Allocator>
void grow_written(std::vector<T, Allocator>& v, std::size_t count, const T& fill) {
  if (v.capacity() < count) reserve_written(v, count, fill);
}

}  // namespace sphcut
