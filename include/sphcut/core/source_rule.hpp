#pragma once
// DESIGN.md section 3: when particle a consults particle b it sees an effective value
// w_b|a = sum_k C_k w_k + e, an affine combination of real particles' values. Every
// boundary and cut rule is such a rule; the table stores them in CSR form.
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct SourceTerm {
  Index particle;
  Mat3 coefficient;
};

class RuleTable {
 public:
  // Adds a rule and returns its id.
  Index add(const std::vector<SourceTerm>& terms, const Vec3& constant);

  Index size() const { return static_cast<Index>(constants_.size()); }
  Index begin(Index rule) const { return offsets_[rule]; }
  Index end(Index rule) const { return offsets_[rule + 1]; }
  const SourceTerm& term(Index t) const {
    return term_pages_[static_cast<std::size_t>(t) >> kPageBits][t & (kPageTerms - 1)];
  }
  const Vec3& constant(Index rule) const { return constants_[rule]; }

  // sum_k C_k w_k + e for the rule.
  Vec3 evaluate(Index rule, const std::vector<Vec3>& w) const;

  std::size_t memory_bytes() const;

  // Room for `rules` more rules of `terms` terms in all, written once (written_capacity.hpp):
  // the rules a cut adds then go to pages already mapped. A model copy holds no spare
  // capacity, so without it the first cut copied the whole offset and constant arrays (at
  // 46^3, 600 fresh pages in the first cut surface).
  void reserve_room(Index rules, Index terms);

 private:
  // The terms in pages of a fixed size: a cut's rules are appended to a table that may hold
  // tens of MB (an organ's stress-free ghosts), and one vector would copy all of it whenever
  // it grows (a model copy holds no spare capacity), a spike of a frame's budget.
  static constexpr int kPageBits = 14;
  static constexpr Index kPageTerms = Index{1} << kPageBits;
  std::vector<Index> offsets_{0};                     // (rules + 1)
  std::vector<std::vector<SourceTerm>> term_pages_;   // (total terms), kPageTerms a page
  std::vector<Vec3> constants_;                       // (rules)
  std::vector<std::vector<SourceTerm>> spare_pages_;  // empty, with capacity: reserve_room
};

}  // namespace sphcut
