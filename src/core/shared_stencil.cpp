#include "sphcut/core/shared_stencil.hpp"

#include <algorithm>
#include <cstring>
#include <optional>
#include <unordered_map>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

// 64-bit FNV-1a over the row's length, column offsets and block bits.
std::uint64_t row_hash(const CompiledOperator& op, Index r) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  const Index length = op.offsets[r + 1] - op.offsets[r];
  mix(&length, sizeof length);
  for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
    const Index offset = op.columns[e] - op.rows[r];
    mix(&offset, sizeof offset);
    mix(row_blocks(op, r)[e - op.offsets[r]].data(), sizeof(Mat3));
  }
  return h;
}

// The pairs of entries (offset[i], block[i]), i < n, when every o has its -o with a block
// within `tolerance` (pair_stencil); nullopt otherwise. Pairs in the order of their o > 0
// entries, so that equal entries give equal pairs.
struct Pairs {
  std::vector<Index> offset;
  std::vector<Mat3> block;
  Index centre = -1;  // the entry at offset 0, or -1
};
std::optional<Pairs> find_pairs(const Index* offset, const Mat3* block, std::size_t n,
                                Real tolerance) {
  Pairs pairs;
  for (std::size_t i = 0; i < n; ++i) {
    const Index o = offset[i];
    if (o == 0) {
      if (pairs.centre >= 0) return std::nullopt;
      pairs.centre = static_cast<Index>(i);
      continue;
    }
    std::size_t j = 0;
    while (j < n && offset[j] != -o) ++j;
    if (j == n) return std::nullopt;
    const Mat3& a = block[i];
    const Mat3& b = block[j];
    const Real scale = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
    if (!((a - b).cwiseAbs().maxCoeff() <= tolerance * scale)) return std::nullopt;
    if (o > 0) {
      pairs.offset.push_back(o);
      pairs.block.push_back(0.5 * (a + b));
    }
  }
  // Offsets are distinct within a row, so this also rules out an o met twice.
  if (2 * pairs.offset.size() + (pairs.centre >= 0 ? 1 : 0) != n || pairs.offset.empty())
    return std::nullopt;
  return pairs;
}

std::optional<Pairs> row_pairs(const CompiledOperator& op, Index r) {
  const Index begin = op.offsets[r];
  const std::size_t n = static_cast<std::size_t>(op.offsets[r + 1] - begin);
  std::vector<Index> offset(n);
  for (std::size_t e = 0; e < n; ++e)
    offset[e] = op.columns[begin + static_cast<Index>(e)] - op.rows[r];
  return find_pairs(offset.data(), row_blocks(op, r), n, kPairTolerance);
}

// Appends row r's pattern as a new class (paired when `pairs`); returns its number.
Index add_class(SharedStencil& st, const CompiledOperator& op, Index r,
                const std::optional<Pairs>& pairs) {
  if (st.class_begin.empty()) st.class_begin.assign(1, 0);
  if (st.class_pair_begin.empty()) st.class_pair_begin.assign(1, 0);
  const Index c = st.class_count();
  const Index first = static_cast<Index>(st.class_offset.size());
  for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
    st.class_offset.push_back(op.columns[e] - op.rows[r]);
    const Mat3& block = row_blocks(op, r)[e - op.offsets[r]];
    st.class_block.push_back(block);
    st.class_block_float.push_back(block.cast<float>().cast<Real>());
  }
  st.class_begin.push_back(static_cast<Index>(st.class_offset.size()));
  if (pairs) {
    st.class_pair_offset.insert(st.class_pair_offset.end(), pairs->offset.begin(),
                                pairs->offset.end());
    st.class_pair_block.insert(st.class_pair_block.end(), pairs->block.begin(), pairs->block.end());
  }
  st.class_pair_begin.push_back(static_cast<Index>(st.class_pair_offset.size()));
  st.class_centre.push_back(pairs && pairs->centre >= 0 ? first + pairs->centre : -1);
  return c;
}

// The classes beside the stencil (shared_stencil.hpp). `count` holds how many rows have
// each hash; a candidate row joins a class only when bitwise equal to the class's first
// row, so a hash collision cannot class a row wrongly.
void derive_classes(SharedStencil& stencil, const CompiledOperator& op,
                    const std::vector<std::uint64_t>& hash,
                    const std::unordered_map<std::uint64_t, Index>& count) {
  const Index rows = op.row_count();
  // The first row of every pattern that is not the stencil's (shared rows are bitwise it).
  std::vector<Index> first;
  std::unordered_map<std::uint64_t, Index> seen;
  for (Index r = 0; r < rows; ++r)
    if (!stencil.shared[r] && seen.emplace(hash[r], r).second) first.push_back(r);
  std::vector<std::optional<Pairs>> pairs(first.size());
#pragma omp parallel for schedule(static) if (first.size() > 64)
  for (std::size_t i = 0; i < first.size(); ++i) pairs[i] = row_pairs(op, first[i]);
  // Point-symmetric patterns always (they are applied paired wherever they occur); of the
  // others the frequent ones, the most common first, ties by first row.
  std::vector<Index> frequent, chosen;
  for (std::size_t i = 0; i < first.size(); ++i) {
    if (pairs[i])
      chosen.push_back(static_cast<Index>(i));
    else if (count.at(hash[first[i]]) >= kMinClassRows)
      frequent.push_back(static_cast<Index>(i));
  }
  std::stable_sort(frequent.begin(), frequent.end(), [&](Index a, Index b) {
    return count.at(hash[first[a]]) > count.at(hash[first[b]]);
  });
  if (frequent.size() > static_cast<std::size_t>(kMaxClasses)) frequent.resize(kMaxClasses);
  chosen.insert(chosen.end(), frequent.begin(), frequent.end());
  std::sort(chosen.begin(), chosen.end());          // in order of first row
  if (chosen.size() > 65535) chosen.resize(65535);  // what class_of can number

  std::unordered_map<std::uint64_t, Index> class_of_hash;
  stencil.class_begin.assign(1, 0);
  stencil.class_pair_begin.assign(1, 0);
  for (const Index i : chosen)
    class_of_hash.emplace(hash[first[i]], add_class(stencil, op, first[i], pairs[i]));
  stencil.class_of.assign(rows, 0);
  if (chosen.empty()) return;
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    if (stencil.shared[r]) continue;
    const auto c = class_of_hash.find(hash[r]);
    if (c != class_of_hash.end() && row_matches_class(stencil, c->second, op, r))
      stencil.class_of[r] = static_cast<std::uint16_t>(c->second + 1);
  }
  count_classes(stencil, op);
}

}  // namespace

bool row_matches_class(const SharedStencil& stencil, Index c, const CompiledOperator& op, Index r) {
  const Index begin = op.offsets[r];
  const Index length = op.offsets[r + 1] - begin;
  const Index class_begin = stencil.class_begin[c];
  if (length != stencil.class_begin[c + 1] - class_begin) return false;
  for (Index s = 0; s < length; ++s)
    if (op.columns[begin + s] - op.rows[r] != stencil.class_offset[class_begin + s]) return false;
  return std::memcmp(row_blocks(op, r), stencil.class_block.data() + class_begin,
                     static_cast<std::size_t>(length) * sizeof(Mat3)) == 0;
}

bool row_is_point_symmetric(const CompiledOperator& op, Index r) {
  return row_pairs(op, r).has_value();
}

namespace {

// class_for_new_row with the row's pairs found (nullopt: not point-symmetric).
std::uint16_t class_for_row_pairs(SharedStencil& stencil, const CompiledOperator& from, Index r,
                                  const std::optional<Pairs>& pairs) {
  if (!pairs) return 0;
  for (Index c = 0; c < stencil.class_count(); ++c)
    if (stencil.class_paired(c) && row_matches_class(stencil, c, from, r))
      return static_cast<std::uint16_t>(c + 1);
  if (stencil.class_count() >= 65535) return 0;
  return static_cast<std::uint16_t>(add_class(stencil, from, r, pairs) + 1);
}

}  // namespace

std::uint16_t class_for_new_row(SharedStencil& stencil, const CompiledOperator& from, Index r) {
  if (!stencil.pairing) return 0;
  return class_for_row_pairs(stencil, from, r, row_pairs(from, r));
}

std::vector<std::uint16_t> paired_classes_for_new_rows(SharedStencil& stencil,
                                                       const CompiledOperator& from,
                                                       const std::vector<Index>& rows) {
  std::vector<std::uint16_t> result(rows.size(), 0);
  if (!stencil.pairing) return result;
  // Finding a row's pairs reads only the row: on the threads. Matching and adding classes,
  // which later rows see, in order.
  std::vector<std::optional<Pairs>> pairs(rows.size());
  const auto count = static_cast<std::int64_t>(rows.size());
#pragma omp parallel for schedule(static) if (count >= 256)
  for (std::int64_t i = 0; i < count; ++i)
    pairs[static_cast<std::size_t>(i)] = row_pairs(from, rows[static_cast<std::size_t>(i)]);
  for (std::size_t i = 0; i < rows.size(); ++i)
    result[i] = class_for_row_pairs(stencil, from, rows[i], pairs[i]);
  return result;
}

namespace {

// A cheap key of a row pattern (its length and its first few entries' offsets and block
// bits), word by word: rows with different keys differ, rows with equal keys are compared
// in full before they share a class.
std::uint64_t pattern_key(Index length, const Index* offset, const Mat3* block) {
  std::uint64_t h = 0x9e3779b97f4a7c15ull ^ static_cast<std::uint64_t>(length);
  const auto mix = [&h](std::uint64_t word) {
    h ^= word + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  };
  constexpr Index kKeyEntries = 8;
  for (Index e = 0; e < std::min(length, kKeyEntries); ++e) {
    mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(offset[e])));
    std::uint64_t bits[9];
    std::memcpy(bits, block[e].data(), sizeof bits);
    for (const std::uint64_t word : bits) mix(word);
  }
  return h;
}

std::uint64_t row_key(const CompiledOperator& op, Index r, std::vector<Index>& offset) {
  const Index begin = op.offsets[r], length = op.offsets[r + 1] - begin;
  offset.resize(static_cast<std::size_t>(length));
  for (Index e = 0; e < length; ++e) offset[e] = op.columns[begin + e] - op.rows[r];
  return pattern_key(length, offset.data(), row_blocks(op, r));
}

bool same_row_pattern(const CompiledOperator& op, Index a, Index b) {
  const Index length = op.offsets[a + 1] - op.offsets[a];
  if (length != op.offsets[b + 1] - op.offsets[b]) return false;
  for (Index e = 0; e < length; ++e)
    if (op.columns[op.offsets[a] + e] - op.rows[a] != op.columns[op.offsets[b] + e] - op.rows[b])
      return false;
  return std::memcmp(row_blocks(op, a), row_blocks(op, b),
                     static_cast<std::size_t>(length) * sizeof(Mat3)) == 0;
}

}  // namespace

std::vector<std::uint16_t> classes_for_new_rows(SharedStencil& stencil,
                                                const CompiledOperator& from,
                                                const std::vector<Index>& candidates) {
  std::vector<std::uint16_t> result(candidates.size(), 0);
  if (candidates.empty()) return result;
  // The existing classes by key.
  std::unordered_multimap<std::uint64_t, Index> class_by_key;
  for (Index c = 0; c < stencil.class_count(); ++c) {
    const Index b = stencil.class_begin[c];
    class_by_key.emplace(
        pattern_key(stencil.class_begin[c + 1] - b, stencil.class_offset.data() + b,
                    stencil.class_block.data() + b),
        c);
  }
  // Each row's key and its match among the existing classes read only the row and those
  // classes: on the threads.
  std::vector<std::uint64_t> keys(candidates.size());
  const auto count = static_cast<std::int64_t>(candidates.size());
#pragma omp parallel if (count >= 256)
  {
    std::vector<Index> offset;
#pragma omp for schedule(static)
    for (std::int64_t n = 0; n < count; ++n) {
      const auto i = static_cast<std::size_t>(n);
      const Index r = candidates[i];
      keys[i] = row_key(from, r, offset);
      const auto [first, last] = class_by_key.equal_range(keys[i]);
      for (auto it = first; it != last && result[i] == 0; ++it)
        if (row_matches_class(stencil, it->second, from, r))
          result[i] = static_cast<std::uint16_t>(it->second + 1);
    }
  }
  // Rows matching no class, grouped by exact pattern in order of their first row. Rows with
  // different keys differ, so the rows of one key are grouped first (serially: a hash
  // lookup per row), and each compared with its key's first row on the threads (the
  // comparisons read every row's blocks, some 8 kB each). A key whose rows are not all the
  // same (a key reads only the first entries) is split into exact groups as before.
  std::unordered_map<std::uint64_t, std::size_t> key_group;
  std::vector<std::vector<std::size_t>> by_key;  // indices into candidates, in order
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (result[i] != 0) continue;
    const auto [it, added] = key_group.emplace(keys[i], by_key.size());
    if (added) by_key.emplace_back();
    by_key[it->second].push_back(i);
  }
  // Each row against its key's first, one flag per row (a few keys hold most rows).
  std::vector<std::size_t> first_of(candidates.size()), member;
  for (const std::vector<std::size_t>& rows_of_key : by_key)
    for (const std::size_t i : rows_of_key) {
      first_of[i] = rows_of_key.front();
      member.push_back(i);
    }
  std::vector<std::uint8_t> differs(candidates.size(), 0);
  const auto members = static_cast<std::int64_t>(member.size());
#pragma omp parallel for if (members >= 256) schedule(static)
  for (std::int64_t m = 0; m < members; ++m) {
    const std::size_t i = member[static_cast<std::size_t>(m)];
    differs[i] =
        i != first_of[i] && !same_row_pattern(from, candidates[first_of[i]], candidates[i]);
  }
  std::vector<std::uint8_t> all_same(by_key.size(), 1);
  for (std::size_t k = 0; k < by_key.size(); ++k)
    for (const std::size_t i : by_key[k]) all_same[k] = all_same[k] && !differs[i];
  std::vector<std::vector<std::size_t>> groups;  // indices into candidates
  for (std::size_t k = 0; k < by_key.size(); ++k) {
    if (all_same[k]) {
      groups.push_back(std::move(by_key[k]));
      continue;
    }
    const std::size_t first_group = groups.size();
    for (const std::size_t i : by_key[k]) {
      bool placed = false;
      for (std::size_t g = first_group; g < groups.size() && !placed; ++g)
        if (same_row_pattern(from, candidates[groups[g].front()], candidates[i])) {
          groups[g].push_back(i);
          placed = true;
        }
      if (!placed) groups.push_back({i});
    }
  }
  // In order of their first row, as the classes are numbered.
  std::sort(groups.begin(), groups.end(),
            [](const std::vector<std::size_t>& a, const std::vector<std::size_t>& b) {
              return a.front() < b.front();
            });
  // Classes are never removed (a later cut may leave one without rows), so splices add
  // unpaired ones only up to twice what a derivation keeps: at most a few hundred MB of
  // class blocks at organ scale, whatever the number of cuts.
  constexpr Index kMaxClassesWithSplices = 2 * kMaxClasses;
  for (const std::vector<std::size_t>& group : groups) {
    if (group.size() < static_cast<std::size_t>(kMinClassRows) ||
        stencil.class_count() >= kMaxClassesWithSplices)
      continue;
    const Index c = add_class(stencil, from, candidates[group.front()], std::nullopt);
    for (const std::size_t i : group) result[i] = static_cast<std::uint16_t>(c + 1);
  }
  return result;
}

void clear_pairs(SharedStencil& stencil) {
  stencil.pairing = false;
  stencil.pair_offset.clear();
  stencil.pair_block.clear();
  stencil.centre = -1;
  stencil.class_pair_offset.clear();
  stencil.class_pair_block.clear();
  std::fill(stencil.class_pair_begin.begin(), stencil.class_pair_begin.end(), 0);
  std::fill(stencil.class_centre.begin(), stencil.class_centre.end(), -1);
}

std::size_t SharedStencil::memory_bytes() const {
  return offset.capacity() * sizeof(Index) +
         (block.capacity() + block_float.capacity()) * sizeof(Mat3) +
         shared.capacity() * sizeof(std::uint8_t) + pair_offset.capacity() * sizeof(Index) +
         pair_block.capacity() * sizeof(Mat3) + class_of.capacity() * sizeof(std::uint16_t) +
         (class_begin.capacity() + class_offset.capacity() + class_pair_begin.capacity() +
          class_pair_offset.capacity() + class_centre.capacity()) *
             sizeof(Index) +
         (class_block.capacity() + class_block_float.capacity() + class_pair_block.capacity()) *
             sizeof(Mat3);
}

void pair_stencil(SharedStencil& stencil, Real tolerance) {
  stencil.pair_offset.clear();
  stencil.pair_block.clear();
  stencil.centre = -1;
  std::optional<Pairs> pairs =
      find_pairs(stencil.offset.data(), stencil.block.data(), stencil.offset.size(), tolerance);
  if (!pairs) return;
  stencil.pair_offset = std::move(pairs->offset);
  stencil.pair_block = std::move(pairs->block);
  stencil.centre = pairs->centre;
}

bool row_matches(const SharedStencil& stencil, const CompiledOperator& op, Index r) {
  const Index begin = op.offsets[r];
  const Index length = op.offsets[r + 1] - begin;
  if (stencil.offset.empty() || length != static_cast<Index>(stencil.offset.size())) return false;
  for (Index s = 0; s < length; ++s)
    if (op.columns[begin + s] - op.rows[r] != stencil.offset[s]) return false;
  return std::memcmp(row_blocks(op, r), stencil.block.data(),
                     static_cast<std::size_t>(length) * sizeof(Mat3)) == 0;
}

SharedStencil derive_shared_stencil(const CompiledOperator& op) {
  const Index rows = op.row_count();
  SharedStencil stencil;
  stencil.shared.assign(rows, 0);
  if (rows == 0) return stencil;

  std::vector<std::uint64_t> hash(rows);
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) hash[r] = row_hash(op, r);

  // The most frequent hash; among equally frequent ones the one met first (deterministic).
  std::unordered_map<std::uint64_t, Index> count;
  count.reserve(static_cast<std::size_t>(rows));
  for (Index r = 0; r < rows; ++r) ++count[hash[r]];
  Index best = -1, best_count = 1;
  for (Index r = 0; r < rows; ++r) {
    const Index c = count[hash[r]];
    if (c > best_count) best = r, best_count = c;
  }
  if (best >= 0) {
    for (Index e = op.offsets[best]; e < op.offsets[best + 1]; ++e) {
      stencil.offset.push_back(op.columns[e] - op.rows[best]);
      const Mat3& block = row_blocks(op, best)[e - op.offsets[best]];
      stencil.block.push_back(block);
      stencil.block_float.push_back(block.cast<float>().cast<Real>());
    }
    // A hash collision cannot make a row shared: each candidate is compared bitwise.
    Index shared = 0;
#pragma omp parallel for schedule(static) reduction(+ : shared) if (rows > parallel_threshold)
    for (Index r = 0; r < rows; ++r) {
      const bool match = hash[r] == hash[best] && row_matches(stencil, op, r);
      stencil.shared[r] = match ? 1 : 0;
      shared += match ? 1 : 0;
    }
    stencil.shared_rows = shared;
  }
  // Without a stencil (no pattern occurs twice) the point-symmetric rows still get classes.
  stencil.pairing = true;
  pair_stencil(stencil, kPairTolerance);
  derive_classes(stencil, op, hash, count);
  return stencil;
}

void count_classes(SharedStencil& stencil, const CompiledOperator& op) {
  stencil.class_entries = 0;
  stencil.classed_rows = 0;
  if (!stencil.classes_describe(op.row_count())) return;
  for (Index r = 0; r < op.row_count(); ++r)
    if (stencil.class_of[r] > 0) {
      stencil.class_entries += op.offsets[r + 1] - op.offsets[r];
      ++stencil.classed_rows;
    }
}

}  // namespace sphcut
