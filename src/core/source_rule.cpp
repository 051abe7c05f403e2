#include "sphcut/core/source_rule.hpp"

#include "sphcut/core/written_capacity.hpp"

namespace sphcut {

Index RuleTable::add(const std::vector<SourceTerm>& terms, const Vec3& constant) {
  for (const SourceTerm& t : terms) {
    if (term_pages_.empty() || term_pages_.back().size() == static_cast<std::size_t>(kPageTerms)) {
      if (spare_pages_.empty()) {
        term_pages_.emplace_back();
        term_pages_.back().reserve(static_cast<std::size_t>(kPageTerms));
      } else {
        term_pages_.push_back(std::move(spare_pages_.back()));
        spare_pages_.pop_back();
        // A copied table's spare pages hold no capacity (a vector copy keeps none).
        term_pages_.back().reserve(static_cast<std::size_t>(kPageTerms));
      }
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

void RuleTable::reserve_room(Index rules, Index terms) {
  const auto more = [](std::size_t size, Index room) {
    return size + static_cast<std::size_t>(room);
  };
  reserve_written(offsets_, more(offsets_.size(), rules), Index{0});
  reserve_written(constants_, more(constants_.size(), rules), Vec3::Zero().eval());
  const SourceTerm blank{0, Mat3::Zero()};
  const auto page_size = static_cast<std::size_t>(kPageTerms);
  std::size_t room = 0;
  if (!term_pages_.empty()) {
    std::vector<SourceTerm>& last = term_pages_.back();
    reserve_written(last, page_size, blank);
    room = page_size - last.size();
  }
  for (std::vector<SourceTerm>& page : spare_pages_) {
    reserve_written(page, page_size, blank);  // again after a copy, which keeps no capacity
    room += page_size;
  }
  term_pages_.reserve(term_pages_.size() + spare_pages_.size() +
                      (static_cast<std::size_t>(terms) + page_size - 1) / page_size);
  while (room < static_cast<std::size_t>(terms)) {
    std::vector<SourceTerm> page;
    reserve_written(page, page_size, blank);
    spare_pages_.push_back(std::move(page));
    room += page_size;
  }
}

std::size_t RuleTable::memory_bytes() const {
  std::size_t terms = 0;
  for (const std::vector<SourceTerm>& page : term_pages_) terms += page.capacity();
  for (const std::vector<SourceTerm>& page : spare_pages_) terms += page.capacity();
  return offsets_.capacity() * sizeof(Index) + terms * sizeof(SourceTerm) +
         term_pages_.capacity() * sizeof(term_pages_[0]) + constants_.capacity() * sizeof(Vec3);
}

}  // namespace sphcut
