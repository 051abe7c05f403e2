#include "sphcut/core/source_rule.hpp"

namespace sphcut {

Index RuleTable::add(const std::vector<SourceTerm>& terms, const Vec3& constant) {
  for (const SourceTerm& t : terms) {
    if (term_pages_.empty() || term_pages_.back().size() == static_cast<std::size_t>(kPageTerms)) {
      term_pages_.emplace_back();
      term_pages_.back().reserve(static_cast<std::size_t>(kPageTerms));
    }
    term_pages_.back().push_back(t);
  }
  offsets_.push_back(offsets_.back() + static_cast<Index>(terms.size()));
  constants_.push_back(constant);
  return static_cast<Index>(constants_.size()) - 1;
}

Vec3 RuleTable::evaluate(Index rule, const std::vector<Vec3>& w) const {
  Vec3 value = constants_[rule];
  for (Index t = offsets_[rule]; t < offsets_[rule + 1]; ++t)
    value += term(t).coefficient * w[term(t).particle];
  return value;
}

std::size_t RuleTable::memory_bytes() const {
  std::size_t terms = 0;
  for (const std::vector<SourceTerm>& page : term_pages_) terms += page.capacity();
  return offsets_.capacity() * sizeof(Index) + terms * sizeof(SourceTerm) +
         term_pages_.capacity() * sizeof(term_pages_[0]) + constants_.capacity() * sizeof(Vec3);
}

}  // namespace sphcut
