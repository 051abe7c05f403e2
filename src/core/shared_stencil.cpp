#include "sphcut/core/shared_stencil.hpp"

#include <algorithm>
#include <cstring>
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
    mix(op.blocks[e].data(), sizeof(Mat3));
  }
  return h;
}

// The classes beside the stencil (shared_stencil.hpp). `count` holds how many rows have
// each hash; a candidate row joins a class only when bitwise equal to the class's first
// row, so a hash collision cannot class a row wrongly.
void derive_classes(SharedStencil& stencil, const CompiledOperator& op,
                    const std::vector<std::uint64_t>& hash,
                    const std::unordered_map<std::uint64_t, Index>& count,
                    std::uint64_t stencil_hash) {
  const Index rows = op.row_count();
  // The first row of every frequent pattern, most common first, ties by first row.
  std::vector<Index> first;
  std::unordered_map<std::uint64_t, Index> seen;
  for (Index r = 0; r < rows; ++r) {
    if (hash[r] == stencil_hash || count.at(hash[r]) < kMinClassRows) continue;
    if (seen.emplace(hash[r], r).second) first.push_back(r);
  }
  std::stable_sort(first.begin(), first.end(),
                   [&](Index a, Index b) { return count.at(hash[a]) > count.at(hash[b]); });
  if (first.size() > static_cast<std::size_t>(kMaxClasses)) first.resize(kMaxClasses);
  std::sort(first.begin(), first.end());

  std::unordered_map<std::uint64_t, Index> class_of_hash;
  stencil.class_begin.assign(1, 0);
  for (const Index r : first) {
    class_of_hash.emplace(hash[r], static_cast<Index>(stencil.class_begin.size()) - 1);
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      stencil.class_offset.push_back(op.columns[e] - op.rows[r]);
      stencil.class_block.push_back(op.blocks[e]);
      stencil.class_block_float.push_back(op.blocks[e].cast<float>().cast<Real>());
    }
    stencil.class_begin.push_back(static_cast<Index>(stencil.class_offset.size()));
  }
  stencil.class_of.assign(rows, 0);
  if (first.empty()) return;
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
  return std::memcmp(op.blocks.data() + begin, stencil.class_block.data() + class_begin,
                     static_cast<std::size_t>(length) * sizeof(Mat3)) == 0;
}

std::size_t SharedStencil::memory_bytes() const {
  return offset.capacity() * sizeof(Index) + block.capacity() * sizeof(Mat3) +
         shared.capacity() * sizeof(std::uint8_t) + pair_offset.capacity() * sizeof(Index) +
         pair_block.capacity() * sizeof(Mat3) + class_of.capacity() * sizeof(std::uint16_t) +
         (class_begin.capacity() + class_offset.capacity()) * sizeof(Index) +
         (class_block.capacity() + class_block_float.capacity()) * sizeof(Mat3);
}

void pair_stencil(SharedStencil& stencil, Real tolerance) {
  stencil.pair_offset.clear();
  stencil.pair_block.clear();
  stencil.centre = -1;
  const std::size_t n = stencil.offset.size();
  std::vector<Index> pair_offset;
  std::vector<Mat3> pair_block;
  Index centre = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const Index o = stencil.offset[i];
    if (o == 0) {
      if (centre >= 0) return;
      centre = static_cast<Index>(i);
      continue;
    }
    std::size_t j = 0;
    while (j < n && stencil.offset[j] != -o) ++j;
    if (j == n) return;
    const Mat3& a = stencil.block[i];
    const Mat3& b = stencil.block[j];
    const Real scale = std::max(a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff());
    if (!((a - b).cwiseAbs().maxCoeff() <= tolerance * scale)) return;
    if (o > 0) {
      pair_offset.push_back(o);
      pair_block.push_back(0.5 * (a + b));
    }
  }
  // Offsets are distinct within a row, so this also rules out an o met twice.
  if (2 * pair_offset.size() + (centre >= 0 ? 1 : 0) != n || pair_offset.empty()) return;
  stencil.pair_offset = std::move(pair_offset);
  stencil.pair_block = std::move(pair_block);
  stencil.centre = centre;
}

bool row_matches(const SharedStencil& stencil, const CompiledOperator& op, Index r) {
  const Index begin = op.offsets[r];
  const Index length = op.offsets[r + 1] - begin;
  if (stencil.offset.empty() || length != static_cast<Index>(stencil.offset.size())) return false;
  for (Index s = 0; s < length; ++s)
    if (op.columns[begin + s] - op.rows[r] != stencil.offset[s]) return false;
  return std::memcmp(op.blocks.data() + begin, stencil.block.data(),
                     static_cast<std::size_t>(length) * sizeof(Mat3)) == 0;
}

SharedStencil derive_shared_stencil(const CompiledOperator& op) {
  const Index rows = op.row_count();
  SharedStencil stencil;
  stencil.shared.assign(rows, 0);
  if (rows < 2) return stencil;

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
  if (best < 0) return stencil;

  for (Index e = op.offsets[best]; e < op.offsets[best + 1]; ++e) {
    stencil.offset.push_back(op.columns[e] - op.rows[best]);
    stencil.block.push_back(op.blocks[e]);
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
  derive_classes(stencil, op, hash, count, hash[best]);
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
