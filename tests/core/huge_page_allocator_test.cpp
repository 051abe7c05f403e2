// BlockArray's allocator (huge_page_allocator.hpp): arrays below 2 MB come from malloc,
// larger ones from a mapping with huge pages requested; either way a vector holds, copies,
// grows and frees its elements as with the standard allocator. Exact comparisons: the
// values are copied, never computed.
#include "sphcut/core/huge_page_allocator.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "sphcut/core/compiled_operator.hpp"

namespace sphcut {
namespace {

Mat3 pattern(std::size_t i) {
  Mat3 m;
  for (int k = 0; k < 9; ++k) m.data()[k] = static_cast<double>(i) + 0.125 * k;
  return m;
}

void expect_pattern(const BlockArray& a, std::size_t n) {
  ASSERT_EQ(a.size(), n);
  for (std::size_t i = 0; i < n; i += 997) ASSERT_EQ(a[i], pattern(i)) << i;
  ASSERT_EQ(a[n - 1], pattern(n - 1));
}

// Sizes on both sides of the 2 MB threshold (29,127 blocks of 72 bytes), so that growth
// moves an array from malloc to a mapping and copies cross between the two.
TEST(HugePageAllocator, ArraysOnBothSidesOfTheThresholdHoldCopyAndGrow) {
  for (const std::size_t n : {std::size_t{1}, std::size_t{1000}, std::size_t{29000},
                              std::size_t{29200}, std::size_t{100000}}) {
    BlockArray a;
    for (std::size_t i = 0; i < n; ++i) a.push_back(pattern(i));  // grows across it
    expect_pattern(a, n);
    const BlockArray copy = a;
    expect_pattern(copy, n);
    BlockArray moved = std::move(a);
    expect_pattern(moved, n);
    moved.reserve(4 * n);
    expect_pattern(moved, n);
    moved.resize(n / 2 + 1);
    moved.shrink_to_fit();
    expect_pattern(moved, n / 2 + 1);
  }
}

TEST(HugePageAllocator, AnImpossibleSizeIsRefusedWithBadAlloc) {
  HugePageAllocator<Mat3> allocator;
  EXPECT_THROW(static_cast<void>(allocator.allocate(static_cast<std::size_t>(-1) / 8)),
               std::bad_alloc);
}

}  // namespace
}  // namespace sphcut
