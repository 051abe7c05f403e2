#include "sphcut/core/source_rule.hpp"

namespace sphcut {

Index RuleTable::add(const std::vector<SourceTerm>& terms, const Vec3& constant) {
  terms_.insert(terms_.end(), terms.begin(), terms.end());
  offsets_.push_back(static_cast<Index>(terms_.size()));
  constants_.push_back(constant);
  return static_cast<Index>(constants_.size()) - 1;
}

Vec3 RuleTable::evaluate(Index rule, const std::vector<Vec3>& w) const {
  Vec3 value = constants_[rule];
  for (Index t = offsets_[rule]; t < offsets_[rule + 1]; ++t)
    value += terms_[t].coefficient * w[terms_[t].particle];
  return value;
}

std::size_t RuleTable::memory_bytes() const {
  return offsets_.capacity() * sizeof(Index) + terms_.capacity() * sizeof(SourceTerm) +
         constants_.capacity() * sizeof(Vec3);
}

}  // namespace sphcut
