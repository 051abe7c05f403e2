#include "sphcut/core/source_rule.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "core/operator_test_support.hpp"

namespace sphcut {
namespace {

// A rule of 1 + k % 3 terms with values that tell the rules apart.
std::vector<SourceTerm> terms_of(Index k) {
  std::vector<SourceTerm> terms;
  for (Index t = 0; t <= k % 3; ++t)
    terms.push_back({k + t, Real(k) * Mat3::Identity() + Real(t) * Mat3::Ones()});
  return terms;
}

using test_support::expect_same_rules;

TEST(RuleTable, ReservedRoomChangesNoRule) {
  RuleTable plain;
  for (Index k = 0; k < 1000; ++k) plain.add(terms_of(k), Vec3::Constant(Real(k)));
  RuleTable reserved = plain;  // a model copy, as a cutting session starts from
  const std::size_t bytes = reserved.memory_bytes();
  // Room for fewer terms than follow, so that the added rules use the room, then the spare
  // pages, then fresh pages (a page holds 16,384 terms).
  reserved.reserve_room(20000, 20000);
  EXPECT_GT(reserved.memory_bytes(), bytes);
  expect_same_rules(plain, reserved);
  RuleTable copied = reserved;  // its spare pages hold no capacity: add must not mind
  for (Index k = 1000; k < 20000; ++k) copied.add(terms_of(k), Vec3::Constant(Real(k)));
  for (Index k = 1000; k < 40000; ++k) {
    EXPECT_EQ(plain.add(terms_of(k), Vec3::Constant(Real(k))), k);
    EXPECT_EQ(reserved.add(terms_of(k), Vec3::Constant(Real(k))), k);
  }
  expect_same_rules(plain, reserved);
  for (Index k = 20000; k < 40000; ++k) copied.add(terms_of(k), Vec3::Constant(Real(k)));
  expect_same_rules(plain, copied);
  // Reserving again, on a table whose spare pages are used up, changes nothing either.
  reserved.reserve_room(10, 10);
  expect_same_rules(plain, reserved);
}

}  // namespace
}  // namespace sphcut
