#include "sphcut/core/written_capacity.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {
namespace {

TEST(ReserveWritten, KeepsSizeAndContentsAndReachesTheCapacity) {
  std::vector<Vec3> v{Vec3(1, 2, 3), Vec3(4, 5, 6)};
  reserve_written(v, 1000, Vec3::Zero().eval());
  ASSERT_EQ(v.size(), 2u);
  EXPECT_GE(v.capacity(), 1000u);
  EXPECT_EQ(v[0], Vec3(1, 2, 3));
  EXPECT_EQ(v[1], Vec3(4, 5, 6));
  // The room is used without moving the elements.
  const Vec3* data = v.data();
  v.resize(1000, Vec3::Ones());
  EXPECT_EQ(v.data(), data);
  // A count below the capacity changes nothing.
  reserve_written(v, 10, Vec3::Zero().eval());
  EXPECT_EQ(v.size(), 1000u);
  EXPECT_EQ(v.data(), data);
  EXPECT_EQ(v[999], Vec3::Ones());
}

TEST(GrowWritten, WritesOnlyWhenTheCapacityIsTooSmall) {
  std::vector<int> v{7};
  grow_written(v, 100, 0);
  ASSERT_GE(v.capacity(), 100u);
  const int* data = v.data();
  grow_written(v, 50, 0);  // enough already: nothing happens
  EXPECT_EQ(v.data(), data);
  grow_written(v, 10000, 0);
  EXPECT_GE(v.capacity(), 10000u);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0], 7);
}

}  // namespace
}  // namespace sphcut
