#include "sphcut/core/compile.hpp"

#include <algorithm>
#include <cstdint>
#include <optional>

#include "sphcut/core/model.hpp"
#include "sphcut/core/parallel.hpp"
#include "sphcut/core/variational_operator.hpp"

namespace sphcut {
namespace {

struct Entry {
  Index column;
  Mat3 block;
};

// The rule of pair (a, k) when a cut severs it, else -1.
Index rule_of_severed_pair(const Model& model, Index a, Index k) {
  const auto begin = model.pairs.neighbor.begin() + model.pairs.offsets[a];
  const auto end = model.pairs.neighbor.begin() + model.pairs.offsets[a + 1];
  const auto it = std::lower_bound(begin, end, k);
  if (it == end || *it != k) return -1;
  const auto e = it - model.pairs.neighbor.begin();
  return model.pairs.severed[e] ? model.pairs.rule[e] : -1;
}

// Row a as (column, block) entries, merged and sorted by column; `constant` receives c_a.
void compile_row(const Model& model, Index a, std::vector<Entry>& entries, Vec3& constant) {
  const PairTable& pairs = model.pairs;
  const Real inverse_density = 1.0 / model.spec.material.density;
  entries.clear();
  constant = model.spec.gravity;
  Mat3 diagonal = Mat3::Zero();
  for (Index e = pairs.offsets[a]; e < pairs.offsets[a + 1]; ++e) {
    const Mat3 b = pairs.block[e] * inverse_density;
    diagonal -= b;
    const Index rule = pairs.rule[e];
    if (rule < 0) {
      entries.push_back({pairs.neighbor[e], b});
      continue;
    }
    for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t) {
      const SourceTerm& term = model.rules.term(t);
      // A ghost's rule may read a particle across a cut from a; a then sees that
      // particle as the cut makes it appear to a (thesis 3.3: stress-free ghosts follow
      // their hybrid neighbours), through the copy rule of the severed pair (a, k).
      const Index severed = rule_of_severed_pair(model, a, term.particle);
      if (severed < 0 || severed == rule) {
        entries.push_back({term.particle, b * term.coefficient});
        continue;
      }
      for (Index u = model.rules.begin(severed); u < model.rules.end(severed); ++u) {
        const SourceTerm& copy = model.rules.term(u);
        entries.push_back({copy.particle, b * term.coefficient * copy.coefficient});
      }
      constant += b * term.coefficient * model.rules.constant(severed);
    }
    constant += b * model.rules.constant(rule);
  }
  entries.push_back({a, diagonal});
  std::stable_sort(entries.begin(), entries.end(),
                   [](const Entry& x, const Entry& y) { return x.column < y.column; });
  std::size_t out = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (out > 0 && entries[out - 1].column == entries[i].column)
      entries[out - 1].block += entries[i].block;
    else
      entries[out++] = entries[i];
  }
  entries.resize(out);
}

// The strong-form rows of `rows`.
CompiledOperator compile_strong_rows(const Model& model, const std::vector<Index>& rows) {
  CompiledOperator op;
  op.offsets.push_back(0);
  std::vector<Entry> entries;
  Vec3 constant;
  for (const Index a : rows) {
    compile_row(model, a, entries, constant);
    op.rows.push_back(a);
    for (const Entry& e : entries) {
      op.columns.push_back(e.column);
      op.blocks.push_back(e.block);
    }
    op.offsets.push_back(static_cast<Index>(op.columns.size()));
    op.constant.push_back(constant);
  }
  return op;
}

std::vector<Index> rows_with_state(const Model& model) {
  std::vector<Index> rows;
  for (Index p = 0; p < model.particle_count(); ++p)
    if (has_state(model.kind[p])) rows.push_back(p);
  return rows;
}

}  // namespace

CompiledOperator compile_operator(const Model& model) {
  CompiledOperator op = model.spec.operator_kind == OperatorKind::Variational
                            ? compile_variational_operator(model)
                            : compile_strong_rows(model, rows_with_state(model));
  op.stencil = derive_shared_stencil(op);
  op.stencil.run_stride = model.lattice.dims()[0];
  store_only_differing_blocks(op);
  return op;
}

CompiledOperator compile_operator_rows(const Model& model, const std::vector<Index>& rows) {
  if (model.spec.operator_kind == OperatorKind::Variational)
    return compile_variational_rows(model, rows);
  return compile_strong_rows(model, rows);
}

void compile_operator_rows(const Model& model, const std::vector<Index>& rows,
                           CompiledOperator& out) {
  if (model.spec.operator_kind == OperatorKind::Variational)
    compile_variational_rows(model, rows, out);
  else
    out = compile_strong_rows(model, rows);
}

namespace {

// The patch row of each op row (-1: kept), or nothing when splicing in place is not
// possible: a patch row op lacks, or rows growing beyond what the rows before them free.
std::optional<std::vector<Index>> in_place_plan(const CompiledOperator& op,
                                                const CompiledOperator& patch,
                                                const std::vector<ParticleKind>& kind) {
  std::vector<Index> plan(op.rows.size(), -1);
  Index p = 0;
  std::int64_t freed = 0;  // entries of the rows so far minus what they keep
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index particle = op.rows[r];
    if (p < patch.row_count() && patch.rows[p] < particle) return std::nullopt;
    const std::int64_t old_length = op.offsets[r + 1] - op.offsets[r];
    std::int64_t new_length = old_length;
    if (p < patch.row_count() && patch.rows[p] == particle) {
      plan[r] = p;
      new_length = patch.offsets[p + 1] - patch.offsets[p];
      ++p;
    } else if (!has_state(kind[particle])) {
      new_length = 0;
    }
    freed += old_length - new_length;
    if (freed < 0) return std::nullopt;
  }
  if (p < patch.row_count()) return std::nullopt;
  return plan;
}

// The op row each patch row replaces, when splicing within the old rows' slots is possible:
// every patch row replaces a row of op whose columns include all of its own, and no row of
// op loses its state (a cut only removes couplings).
std::optional<std::vector<Index>> within_rows_plan(const CompiledOperator& op,
                                                   const CompiledOperator& patch,
                                                   const std::vector<ParticleKind>& kind) {
  // Both checks read one row at a time: on the threads (the body has ~10^5 rows, a cut's
  // patch ~10^5 entries).
  const Index rows = op.row_count();
  int fits = 1;
#pragma omp parallel for if (rows >= parallel_threshold) schedule(static) reduction(min : fits)
  for (Index r = 0; r < rows; ++r)
    if (!has_state(kind[op.rows[r]])) fits = 0;
  if (fits == 0) return std::nullopt;
  std::vector<Index> target(patch.rows.size());
  const Index patch_rows = patch.row_count();
#pragma omp parallel for if (patch_rows >= 256) schedule(static) reduction(min : fits)
  for (Index p = 0; p < patch_rows; ++p) {
    const auto it = std::lower_bound(op.rows.begin(), op.rows.end(), patch.rows[p]);
    const Index r = static_cast<Index>(it - op.rows.begin());
    if (it == op.rows.end() || *it != patch.rows[p] ||
        !std::includes(op.columns.begin() + op.offsets[r], op.columns.begin() + op.offsets[r + 1],
                       patch.columns.begin() + patch.offsets[p],
                       patch.columns.begin() + patch.offsets[p + 1])) {
      fits = 0;
      continue;
    }
    target[p] = r;
  }
  if (fits == 0) return std::nullopt;
  return target;
}

// The classes of the patch rows a within-rows splice writes to rows `target` of op (their
// lengths unchanged), the counts following: a point-symmetric row gets its pattern's class,
// the others one where their patterns repeat (a planar cut's rows do), so that they read
// cached blocks instead of streaming their own and their explicit zeros.
void assign_patch_classes(CompiledOperator& op, const CompiledOperator& patch,
                          const std::vector<Index>& target) {
  SharedStencil& stencil = op.stencil;
  const bool track = stencil.describes(op.row_count());
  const auto set_class = [&](Index r, std::uint16_t c) {
    const Index length = op.offsets[r + 1] - op.offsets[r];
    if (stencil.class_of[r] > 0) {
      stencil.class_entries -= length;
      --stencil.classed_rows;
    }
    stencil.class_of[r] = c;
    if (c > 0) {
      stencil.class_entries += length;
      ++stencil.classed_rows;
    }
  };
  std::vector<Index> not_shared;  // patch rows the stencil does not carry
  for (Index p = 0; p < patch.row_count(); ++p)
    if (!(track && stencil.shared[target[p]])) not_shared.push_back(p);
  const std::vector<std::uint16_t> paired = paired_classes_for_new_rows(stencil, patch, not_shared);
  std::vector<Index> unclassed;  // patch rows left in no class
  std::size_t next = 0;          // into not_shared
  for (Index p = 0; p < patch.row_count(); ++p) {
    const bool carried = next == not_shared.size() || not_shared[next] != p;
    const std::uint16_t c = carried ? 0 : paired[next++];
    set_class(target[p], c);
    if (!carried && c == 0) unclassed.push_back(p);
  }
  const std::vector<std::uint16_t> found = classes_for_new_rows(stencil, patch, unclassed);
  for (std::size_t i = 0; i < unclassed.size(); ++i) set_class(target[unclassed[i]], found[i]);
}

// Whether row r, carried by the stencil or its class, has exactly their columns, so that it
// reads their blocks instead of storing its own (compiled_operator.hpp, block_start).
bool stored_in_stencil(const CompiledOperator& op, Index r) {
  const SharedStencil& s = op.stencil;
  const Index length = op.offsets[r + 1] - op.offsets[r];
  if (s.shared[r]) return length == static_cast<Index>(s.offset.size());
  const Index c = s.class_of.empty() ? 0 : s.class_of[r];
  return c > 0 && length == s.class_begin[c] - s.class_begin[c - 1];
}

// Room for `length` own blocks of a row whose storage starts at `start` with room for
// `room` (start < 0: none): the old room when it suffices, else appended at the end (the old
// room becomes a hole, settle_blocks packs them).
Index room_for(CompiledOperator& op, Index start, Index room, Index length) {
  if (start >= 0 && room >= length) return start;
  BlockArray& blocks = op.blocks;
  const std::size_t end = blocks.size(), needed = end + static_cast<std::size_t>(length);
  // Room for many cuts at once (kCutRoomFraction), as a reallocation copies every stored
  // block.
  if (needed > blocks.capacity())
    blocks.reserve(std::max(2 * blocks.capacity(), needed + op.columns.size() / kCutRoomFraction));
  blocks.resize(needed);
  return static_cast<Index>(end);
}

// After a splice: packs the own blocks when the holes the splices left outgrow them (each
// splice appends the rows it turns from the stencil's into own ones), and stores every row's
// own blocks again when there is no stencil to read.
void settle_blocks(CompiledOperator& op) {
  if (!op.stencil.describes(op.row_count())) {
    expand_blocks(op);
    return;
  }
  // Every row is read once per splice (10^5 at 46^3): on the threads, an integer sum.
  std::size_t live = 0;
  const Index rows = op.row_count();
#pragma omp parallel for if (rows >= parallel_threshold) schedule(static) reduction(+ : live)
  for (Index r = 0; r < rows; ++r)
    if (op.block_start[r] >= 0) live += static_cast<std::size_t>(op.offsets[r + 1] - op.offsets[r]);
  constexpr std::size_t kSlack = 4096;  // blocks; below it packing is not worth a pass
  if (op.blocks.size() > 2 * live + kSlack) store_only_differing_blocks(op);
}

}  // namespace

void splice_rows(CompiledOperator& op, const CompiledOperator& patch,
                 const std::vector<ParticleKind>& kind) {
  // A cut only removes couplings, so the rows shrink: compact in place, moving only the
  // entries after the first changed row instead of copying the whole operator.
  // The stencil class: kept rows keep theirs, patch rows are compared again.
  SharedStencil& stencil = op.stencil;
  const bool track = stencil.describes(op.row_count());
  if (!track) stencil.shared.clear();
  // Classes: kept rows keep theirs; a point-symmetric patch row always gets one (its pairs
  // must not depend on history, shared_stencil.hpp). In the in-place splice the other patch
  // rows get one where their pattern repeats (classes_for_new_rows); the compacting paths
  // leave them in none. An unpaired class never shows in a result.
  const bool classes = stencil.classes_describe(op.row_count());
  if (!classes) stencil.class_of.clear();
  // Every path below keeps block_start; an operator storing every row's blocks in entry
  // order starts as one whose rows all store their own.
  if (op.block_start.empty() && !op.offsets.empty())
    op.block_start.assign(op.offsets.begin(), op.offsets.end() - 1);
  if (const std::optional<std::vector<Index>> target = within_rows_plan(op, patch, kind)) {
    // No entry moves: a patch row's blocks go to its columns' slots, and the slots of the
    // couplings it lost keep an explicit zero block. The cost is the patch's, not the
    // operator's (compacting moves every entry after the first changed row: at organ scale
    // that was most of a cut's time, docs/performance.md).
    // Every patch row writes only its own row's slots: the stencil choices and the copies
    // run on the threads (a cut's patch is megabytes), the class choices, which may add
    // classes, and the storage between them.
    const Index patch_rows = patch.row_count();
#pragma omp parallel for if (patch_rows >= 256) schedule(static)
    for (Index p = 0; p < patch_rows; ++p) {
      const Index r = (*target)[p];
      op.constant[r] = patch.constant[p];
      // The stencil or class is chosen by the patch row, as a fresh compile would (a
      // point-symmetric row must be applied paired whatever its history). A row holding
      // explicit zeros is not the stencil, whose rows have its length (FloatRows counts on
      // it): a class carries it instead, with the same bits.
      const bool same_shape =
          patch.offsets[p + 1] - patch.offsets[p] == op.offsets[r + 1] - op.offsets[r];
      if (track) stencil.shared[r] = same_shape && row_matches(stencil, patch, p) ? 1 : 0;
    }
    if (track)
      stencil.shared_rows =
          static_cast<Index>(std::count(stencil.shared.begin(), stencil.shared.end(), 1));
    if (classes) assign_patch_classes(op, patch, *target);
    // Storage: a row the stencil or a class carries with its columns reads their blocks;
    // any other keeps its room (its length does not change) or gets room at the end.
    for (Index p = 0; p < patch_rows; ++p) {
      const Index r = (*target)[p];
      const Index length = op.offsets[r + 1] - op.offsets[r];
      const bool in_stencil = track && stored_in_stencil(op, r);
      op.block_start[r] = in_stencil ? CompiledOperator::kStoredInStencil
                                     : room_for(op, op.block_start[r], length, length);
    }
#pragma omp parallel for if (patch_rows >= 256) schedule(static)
    for (Index p = 0; p < patch_rows; ++p) {
      const Index r = (*target)[p];
      if (op.block_start[r] < 0) continue;
      Mat3* block = op.blocks.data() + op.block_start[r];
      Index from = patch.offsets[p];
      const Index patch_end = patch.offsets[p + 1];
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
        if (from < patch_end && patch.columns[from] == op.columns[e]) {
          *block++ = patch.blocks[from++];
        } else {
          *block++ = Mat3::Zero();
        }
    }
    if (!classes) count_classes(stencil, op);
    settle_blocks(op);
    return;
  }
  if (const std::optional<std::vector<Index>> plan = in_place_plan(op, patch, kind)) {
    Index first = 0;
    while (first < op.row_count() && (*plan)[first] < 0 && has_state(kind[op.rows[first]])) ++first;
    Index write_row = first;
    Index write = op.offsets[first];
    Index next_begin = op.offsets[first];  // the old offsets are overwritten as we go
    for (Index r = first; r < op.row_count(); ++r) {
      const Index particle = op.rows[r];
      const Index from = (*plan)[r];
      const Index begin = next_begin, end = op.offsets[r + 1];
      next_begin = end;
      if (from < 0 && !has_state(kind[particle])) continue;
      const Vec3 constant = from >= 0 ? patch.constant[from] : op.constant[r];
      const Index old_start = op.block_start[r];  // read before row write_row's is written
      const Index pb = from >= 0 ? patch.offsets[from] : 0;
      const Index pe = from >= 0 ? patch.offsets[from + 1] : 0;
      if (from >= 0) {
        std::copy(patch.columns.begin() + pb, patch.columns.begin() + pe,
                  op.columns.begin() + write);
        write += pe - pb;
      } else {
        // Forward moves within one array: the destination never lies after the source.
        std::copy(op.columns.begin() + begin, op.columns.begin() + end, op.columns.begin() + write);
        write += end - begin;
      }
      if (track)  // write_row <= r: the flag of row r is read before anything overwrites it
        stencil.shared[write_row] =
            from >= 0 ? (row_matches(stencil, patch, from) ? 1 : 0) : stencil.shared[r];
      if (classes)
        stencil.class_of[write_row] =
            from < 0 ? stencil.class_of[r]
                     : (stencil.shared[write_row] ? 0 : class_for_new_row(stencil, patch, from));
      op.rows[write_row] = particle;
      op.constant[write_row] = constant;
      op.offsets[write_row + 1] = write;
      // A kept row's blocks stay where they are; a patch row's go to its old room, or to the
      // end, unless the stencil or a class carries it.
      Index start = old_start;
      if (from >= 0) {
        start = CompiledOperator::kStoredInStencil;
        if (!(track && stored_in_stencil(op, write_row))) {
          start = room_for(op, old_start, end - begin, pe - pb);
          std::copy(patch.blocks.begin() + pb, patch.blocks.begin() + pe,
                    op.blocks.begin() + start);
        }
      }
      op.block_start[write_row] = start;
      ++write_row;
    }
    op.rows.resize(write_row);
    op.constant.resize(write_row);
    op.offsets.resize(write_row + 1);
    op.columns.resize(write);
    op.block_start.resize(write_row);
    if (track) {
      stencil.shared.resize(write_row);
      stencil.shared_rows =
          static_cast<Index>(std::count(stencil.shared.begin(), stencil.shared.end(), 1));
    }
    if (classes) stencil.class_of.resize(write_row);
    count_classes(stencil, op);
    settle_blocks(op);
    return;
  }
  CompiledOperator out;
  out.offsets.push_back(0);
  std::vector<std::uint8_t> shared;
  std::vector<std::uint16_t> class_of;
  auto append = [&out, &shared, &class_of, &op, &stencil, track, classes](
                    const CompiledOperator& from, Index r) {
    const bool kept = &from == &op;
    const std::uint8_t is_shared = !track ? 0
                                   : kept
                                       ? stencil.shared[r]
                                       : static_cast<std::uint8_t>(row_matches(stencil, from, r));
    if (track) shared.push_back(is_shared);
    if (classes)
      class_of.push_back(kept        ? stencil.class_of[r]
                         : is_shared ? 0
                                     : class_for_new_row(stencil, from, r));
    out.rows.push_back(from.rows[r]);
    out.columns.insert(out.columns.end(), from.columns.begin() + from.offsets[r],
                       from.columns.begin() + from.offsets[r + 1]);
    out.offsets.push_back(static_cast<Index>(out.columns.size()));
    // A patch row has the columns of the stencil or class that carries it; a kept row keeps
    // its storage.
    const bool in_stencil =
        kept ? op.block_start[r] < 0 : is_shared || (classes && class_of.back() > 0);
    if (in_stencil) {
      out.block_start.push_back(CompiledOperator::kStoredInStencil);
    } else {
      out.block_start.push_back(static_cast<Index>(out.blocks.size()));
      const Mat3* block = row_blocks(from, r);
      out.blocks.insert(out.blocks.end(), block, block + (from.offsets[r + 1] - from.offsets[r]));
    }
    out.constant.push_back(from.constant[r]);
  };
  // Both row lists are increasing: merge them, the patch winning.
  Index p = 0;
  for (Index r = 0; r < op.row_count(); ++r) {
    const Index particle = op.rows[r];
    while (p < patch.row_count() && patch.rows[p] < particle) append(patch, p++);
    if (p < patch.row_count() && patch.rows[p] == particle) {
      append(patch, p++);
    } else if (has_state(kind[particle])) {
      append(op, r);
    }
  }
  while (p < patch.row_count()) append(patch, p++);
  if (track) {
    out.stencil.offset = std::move(stencil.offset);
    out.stencil.block = std::move(stencil.block);
    out.stencil.block_float = std::move(stencil.block_float);
    out.stencil.pair_offset = std::move(stencil.pair_offset);
    out.stencil.pair_block = std::move(stencil.pair_block);
    out.stencil.centre = stencil.centre;
    out.stencil.pairing = stencil.pairing;
    out.stencil.shared_rows = static_cast<Index>(std::count(shared.begin(), shared.end(), 1));
    out.stencil.shared = std::move(shared);
  }
  if (classes) {
    out.stencil.class_of = std::move(class_of);
    out.stencil.class_begin = std::move(stencil.class_begin);
    out.stencil.class_offset = std::move(stencil.class_offset);
    out.stencil.class_block = std::move(stencil.class_block);
    out.stencil.class_block_float = std::move(stencil.class_block_float);
    out.stencil.class_pair_begin = std::move(stencil.class_pair_begin);
    out.stencil.class_pair_offset = std::move(stencil.class_pair_offset);
    out.stencil.class_pair_block = std::move(stencil.class_pair_block);
    out.stencil.class_centre = std::move(stencil.class_centre);
  }
  count_classes(out.stencil, out);
  op = std::move(out);
  settle_blocks(op);
}

}  // namespace sphcut
