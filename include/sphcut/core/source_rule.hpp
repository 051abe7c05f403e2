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
  const SourceTerm& term(Index t) const { return terms_[t]; }
  const Vec3& constant(Index rule) const { return constants_[rule]; }

  // sum_k C_k w_k + e for the rule.
  Vec3 evaluate(Index rule, const std::vector<Vec3>& w) const;

  std::size_t memory_bytes() const;

 private:
  std::vector<Index> offsets_{0};  // (rules + 1)
  std::vector<SourceTerm> terms_;  // (total terms)
  std::vector<Vec3> constants_;    // (rules)
};

}  // namespace sphcut
