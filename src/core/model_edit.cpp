#include "sphcut/core/model_edit.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "index_set.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/variational_operator.hpp"

namespace sphcut {
namespace {

// The rules' room prepare_edits reserves. A cut adds a rule of a few terms per pair it
// severs: at 46^3 a cut surface of the frame benchmark severs 1,656 pairs (one term each),
// and a cut through the whole middle 37,000. Growing past the room copies the rules' offset
// and constant arrays (28 B a rule) into fresh pages, a spike of several ms in one frame:
// room for half as many rules as particles (1.5 MB at 46^3) covers 1.5 such cuts. Terms
// are stored in pages that never move, so a page or two of room is enough.
constexpr Index kRuleRoomFraction = 2;
constexpr Index kTermRoomFraction = 8;

bool in_lattice(const Lattice& lat, const Int3& c) {
  const Int3 dims = lat.dims();
  for (int a = 0; a < 3; ++a)
    if (c[a] < -lat.layers || c[a] >= dims[a] - lat.layers) return false;
  return true;
}

// Calls f(particle) for the lattice points at Chebyshev distance `ring` from `centre`
// (ring 0: the centre itself), in lattice order.
template <class F>
void for_each_on_ring(const Lattice& lat, const Int3& centre, Index ring, F&& f) {
  for (Index dz = -ring; dz <= ring; ++dz)
    for (Index dy = -ring; dy <= ring; ++dy)
      for (Index dx = -ring; dx <= ring; ++dx) {
        if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != ring) continue;
        const Int3 c{centre[0] + dx, centre[1] + dy, centre[2] + dz};
        if (in_lattice(lat, c)) f(lat.index_of(c));
      }
}

// Particles with state within `reach` lattice steps (along each axis) of any centre, in
// increasing order. The centres' boxes are marked in a flag per lattice point of the box
// around them all and read back in lattice (= index) order: a cut's centres and their
// boxes are some 10^4 points, which sorting cost about a fifteenth of a cut surface's
// update; the flags cost the bounding box (a slab around the cut surface; the whole
// lattice, 10^5 bytes at 46^3, at most).
std::vector<Index> rows_near(const Model& model, const std::vector<Index>& centres, Index reach) {
  std::vector<Index> rows;
  if (centres.empty()) return rows;
  const Lattice& lat = model.lattice;
  const Int3 dims = lat.dims();
  Int3 first = lat.coord_of(centres.front()), last = first;
  for (const Index c : centres) {
    const Int3 at = lat.coord_of(c);
    for (int a = 0; a < 3; ++a) {
      first[a] = std::min(first[a], at[a]);
      last[a] = std::max(last[a], at[a]);
    }
  }
  Int3 extent;
  for (int a = 0; a < 3; ++a) {
    first[a] = std::max(first[a] - reach, -lat.layers);
    last[a] = std::min(last[a] + reach, dims[a] - lat.layers - 1);
    extent[a] = last[a] - first[a] + 1;
  }
  const auto flag_of = [&](Index x, Index y, Index z) {
    return static_cast<std::size_t>(x - first[0]) +
           static_cast<std::size_t>(extent[0]) *
               (static_cast<std::size_t>(y - first[1]) +
                static_cast<std::size_t>(extent[1]) * static_cast<std::size_t>(z - first[2]));
  };
  std::vector<std::uint8_t> near(static_cast<std::size_t>(extent[0]) *
                                     static_cast<std::size_t>(extent[1]) *
                                     static_cast<std::size_t>(extent[2]),
                                 0);
  for (const Index c : centres) {
    const Int3 at = lat.coord_of(c);
    const Index x0 = std::max(at[0] - reach, first[0]), x1 = std::min(at[0] + reach, last[0]);
    for (Index z = std::max(at[2] - reach, first[2]); z <= std::min(at[2] + reach, last[2]); ++z)
      for (Index y = std::max(at[1] - reach, first[1]); y <= std::min(at[1] + reach, last[1]); ++y)
        std::fill_n(near.begin() + static_cast<std::ptrdiff_t>(flag_of(x0, y, z)), x1 - x0 + 1,
                    std::uint8_t{1});
  }
  for (Index z = first[2]; z <= last[2]; ++z)
    for (Index y = first[1]; y <= last[1]; ++y) {
      const Index row_start = lat.index_of({first[0], y, z});
      const std::size_t flag_start = flag_of(first[0], y, z);
      for (Index x = 0; x < extent[0]; ++x)
        if (near[flag_start + static_cast<std::size_t>(x)] && has_state(model.kind[row_start + x]))
          rows.push_back(row_start + x);
    }
  return rows;
}

// compile_operator_rows(model, rows), compiled in contiguous chunks of `rows` on the
// OpenMP threads and concatenated. A compiled row is the same to the last bit however
// many rows are compiled with it (its cells are summed in increasing order whatever the
// chunk: variational_operator.cpp's compile_rows; a strong-form row reads only its own
// pairs), so the patch is bitwise the serial one for any number of threads. The cost:
// the cells next to a chunk boundary are evaluated by both chunks.
// The patch and the chunks are kept by the calling thread from cut to cut and their
// capacity reused (a cut's patch is megabytes, and fresh pages cost about as much as the
// arithmetic on them on the VMs we measure on, docs/performance.md), up to kept_patch_bytes.
const CompiledOperator& compile_rows_in_chunks(const Model& model, const std::vector<Index>& rows) {
  constexpr std::size_t kept_patch_bytes = std::size_t{64} << 20;
  thread_local CompiledOperator patch;
  thread_local std::vector<CompiledOperator> kept_parts;
  std::vector<CompiledOperator>& parts = kept_parts;  // this thread's, in the workers too
  if (patch.blocks.capacity() * sizeof(Mat3) > kept_patch_bytes) patch = {};
  for (CompiledOperator& part : parts)
    if (part.blocks.capacity() * sizeof(Mat3) > kept_patch_bytes) part = {};
  // Below this many rows a cut's recompile takes well under a millisecond, less than
  // waking a second thread.
  constexpr std::size_t min_rows_per_chunk = 32;
  const auto chunks = static_cast<std::size_t>(
      std::clamp<std::size_t>(rows.size() / min_rows_per_chunk, 1,
                              static_cast<std::size_t>(std::max(1, omp_get_max_threads()))));
  if (chunks == 1) {
    compile_operator_rows(model, rows, patch);
    return patch;
  }
  const int threads = static_cast<int>(chunks);
  if (parts.size() < chunks) parts.resize(chunks);
  const auto bound = [&](std::size_t k) {
    return rows.begin() + static_cast<std::ptrdiff_t>(k * rows.size() / chunks);
  };
  // The chunks are compiled, then each copied to its place in the patch, on the threads (a
  // cut's patch is megabytes: copied on one thread it was a tenth of a cut's time).
  std::vector<std::size_t> row_at(chunks + 1, 0), entry_at(chunks + 1, 0);
  CompiledOperator& out = patch;  // this thread's, in the workers too
#pragma omp parallel num_threads(threads)
  {
    const auto first = static_cast<std::size_t>(omp_get_thread_num());
    const auto stride = static_cast<std::size_t>(omp_get_num_threads());
    for (std::size_t k = first; k < chunks; k += stride)
      compile_operator_rows(model, std::vector<Index>(bound(k), bound(k + 1)), parts[k]);
#pragma omp barrier
#pragma omp single
    {
      for (std::size_t k = 0; k < chunks; ++k) {
        row_at[k + 1] = row_at[k] + parts[k].rows.size();
        entry_at[k + 1] = entry_at[k] + parts[k].columns.size();
      }
      clear_keeping_capacity(out);
      out.rows.resize(row_at[chunks]);
      out.constant.resize(row_at[chunks]);
      out.offsets.assign(row_at[chunks] + 1, 0);
      out.columns.resize(entry_at[chunks]);
      out.blocks.resize(entry_at[chunks]);
    }
    for (std::size_t k = first; k < chunks; k += stride) {
      const CompiledOperator& part = parts[k];
      const auto at = static_cast<std::ptrdiff_t>(row_at[k]);
      std::copy(part.rows.begin(), part.rows.end(), out.rows.begin() + at);
      std::copy(part.constant.begin(), part.constant.end(), out.constant.begin() + at);
      const auto shift = static_cast<Index>(entry_at[k]);
      for (std::size_t r = 1; r < part.offsets.size(); ++r)
        out.offsets[row_at[k] + r] = part.offsets[r] + shift;
      std::copy(part.columns.begin(), part.columns.end(), out.columns.begin() + shift);
      std::copy(part.blocks.begin(), part.blocks.end(), out.blocks.begin() + shift);
    }
  }
  return patch;
}

void recompile(Model& model, const std::vector<Index>& rows, EditResult& result) {
  splice_rows(model.op, compile_rows_in_chunks(model, rows), model.kind);
  // The nonlinear models' energy cells: those of the recompiled rows (docs/nonlinear.md).
  if (model.spec.material.model != MaterialModel::Linear)
    model.deformation = recompile_deformation_cells(model, model.deformation, rows);
  result.rows_recompiled += static_cast<Index>(rows.size());
  std::vector<Index> merged;
  std::set_union(result.recompiled.begin(), result.recompiled.end(), rows.begin(), rows.end(),
                 std::back_inserter(merged));
  result.recompiled = std::move(merged);
}

Index copy_rule(Model& model, const std::vector<Index>& references) {
  std::vector<SourceTerm> terms;
  const Real weight = 1.0 / static_cast<Real>(references.size());
  for (const Index r : references) terms.push_back({r, weight * Mat3::Identity()});
  return model.rules.add(terms, Vec3::Zero());
}

bool references_ghost(const Model& model, Index rule) {
  for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t)
    if (!has_state(model.kind[model.rules.term(t).particle])) return true;
  return false;
}

// The particles with state nearest to `particle` (all within a relative 1e-9 of the
// least distance), in increasing order. The lattice is its own cell list: the search
// grows ring by ring and stops once no closer particle can follow.
std::vector<Index> nearest_with_state(const Model& model, Index particle) {
  const Lattice& lat = model.lattice;
  const Real dx = lat.body.spacing;
  const Vec3& x = model.reference_position[particle];
  const Int3 dims = lat.dims();
  const Index max_ring = std::max({dims[0], dims[1], dims[2]});
  Real best = std::numeric_limits<Real>::infinity();
  std::vector<Index> found;
  for (Index ring = 1; ring <= max_ring && ring * dx <= best * (1 + 1e-9); ++ring)
    for_each_on_ring(lat, lat.coord_of(particle), ring, [&](Index p) {
      if (!has_state(model.kind[p])) return;
      const Real d = (model.reference_position[p] - x).norm();
      if (d < best * (1 - 1e-9)) {
        best = d;
        found.clear();
      }
      if (d <= best * (1 + 1e-9)) found.push_back(p);
    });
  std::sort(found.begin(), found.end());
  return found;
}

// The links of a converted particle: its six axis neighbours with state (thesis 3.2,
// step 2), or the nearest particles with state when none is left.
std::vector<Index> links_of_converted(const Model& model, Index particle) {
  const Lattice& lat = model.lattice;
  const Int3 c = lat.coord_of(particle);
  std::vector<Index> links;
  for (int axis = 0; axis < 3; ++axis)
    for (const Index step : {-1, 1}) {
      Int3 n = c;
      n[axis] += step;
      if (in_lattice(lat, n) && has_state(model.kind[lat.index_of(n)]))
        links.push_back(lat.index_of(n));
    }
  std::sort(links.begin(), links.end());
  return links.empty() ? nearest_with_state(model, particle) : links;
}

// The references particle `consultant` copies from a ghost at `ghost` with `links`.
std::vector<Index> chosen_links(const Model& model, Index ghost, Index consultant,
                                const std::vector<Index>& links) {
  std::vector<Vec3> positions;
  for (const Index l : links) positions.push_back(model.reference_position[l]);
  std::vector<Index> chosen;
  for (const std::size_t i :
       best_links(model.reference_position[ghost], model.reference_position[consultant], positions))
    chosen.push_back(links[i]);
  return chosen;
}

Index row_of_pair(const Model& model, Index pair) {
  const auto& offsets = model.pairs.offsets;
  return static_cast<Index>(std::upper_bound(offsets.begin(), offsets.end(), pair) -
                            offsets.begin() - 1);
}

bool is_variational(const Model& model) {
  return model.spec.operator_kind == OperatorKind::Variational;
}

}  // namespace

std::vector<std::size_t> best_links(const Vec3& ghost, const Vec3& consultant,
                                    const std::vector<Vec3>& links, Real tie) {
  const Vec3 d1 = (consultant - ghost).normalized();
  std::vector<Real> score(links.size());
  Real best = -std::numeric_limits<Real>::infinity();
  for (std::size_t n = 0; n < links.size(); ++n) {
    score[n] = d1.dot((links[n] - ghost).normalized());
    best = std::max(best, score[n]);
  }
  std::vector<std::size_t> chosen;
  for (std::size_t n = 0; n < links.size(); ++n)
    if (score[n] >= best - tie) chosen.push_back(n);
  return chosen;
}

EditResult sever_pairs(Model& model, const std::vector<PairCut>& cuts) {
  EditResult result;
  std::vector<Index> invokers;
  for (const PairCut& cut : cuts) {
    const Index e = cut.pair;
    if (model.pairs.severed[e]) continue;
    model.pairs.severed[e] = 1;
    ++result.pairs_severed;
    const Index a = row_of_pair(model, e);
    const Index b = model.pairs.neighbor[e];
    if (model.kind[b] == ParticleKind::Material) {
      model.kind[b] = ParticleKind::Hybrid;
      ++result.hybrids_created;
    }
    // Without a reference on a's side the ghost mirrors a itself (the outer edge of
    // thesis figure 3-4): the pair then adds nothing to a's strong-form row. The
    // variational operator ignores the rule of a severed pair; it is kept all the same,
    // for the cutting's edge pass and for output.
    model.pairs.rule[e] =
        copy_rule(model, cut.references.empty() ? std::vector<Index>{a} : cut.references);
    invokers.push_back(a);
  }
  if (result.pairs_severed == 0) return result;
  sort_unique(invokers, model.particle_count());  // a particle has several severed pairs
  recompile(model, rows_near(model, invokers, is_variational(model) ? variational_reach(model) : 0),
            result);
  return result;
}

void prepare_edits(Model& model, Real cut_length) {
  model.rules.reserve_room(model.particle_count() / kRuleRoomFraction,
                           model.particle_count() / kTermRoomFraction);
  // The rows a cut recompiles: those within reach of the particles next to it. A box of
  // lattice points through the middle of the body stands for them, `cut_length` long along
  // z and as wide as those rows across.
  const Lattice& lat = model.lattice;
  const Index reach = (is_variational(model) ? variational_reach(model) : 0) + 1;
  const Int3 dims = lat.dims();
  const Index half_length = static_cast<Index>(std::ceil(0.5 * cut_length / lat.body.spacing));
  Int3 lo, hi;
  for (int a = 0; a < 3; ++a) {
    const Index half = a == 2 ? half_length : reach;
    const Index mid = dims[a] / 2 - lat.layers;
    lo[a] = std::max(mid - half, -lat.layers);
    hi[a] = std::min(mid + half, dims[a] - lat.layers - 1);
  }
  std::vector<Index> rows;
  for (Index k = lo[2]; k <= hi[2]; ++k)
    for (Index j = lo[1]; j <= hi[1]; ++j)
      for (Index i = lo[0]; i <= hi[0]; ++i) {
        const Index p = lat.index_of({i, j, k});
        if (has_state(model.kind[p])) rows.push_back(p);
      }
  if (rows.empty()) return;
  if (is_variational(model)) {
    // Each thread's accumulator, for its share of rows that are summed cell by cell (the
    // rows next to a cut are; the compile below replays the uniform interior's).
    const int threads = std::max(1, omp_get_max_threads());
    const Index share = static_cast<Index>(rows.size()) / threads + 1;
#pragma omp parallel num_threads(threads)
    reserve_variational_scratch(model, share);
  }
  compile_rows_in_chunks(model, rows);
}

EditResult convert_to_ghosts(Model& model, const std::vector<Index>& particles) {
  EditResult result;
  std::vector<Index> converted;
  for (const Index p : particles)
    if (has_state(model.kind[p])) {
      model.kind[p] = ParticleKind::Ghost;
      converted.push_back(p);
    }
  if (converted.empty()) return result;
  std::sort(converted.begin(), converted.end());
  result.particles_converted = static_cast<Index>(converted.size());

  // Links of every ghost that needs new ones, found once.
  std::vector<std::vector<Index>> links(model.particle_count());
  std::vector<std::uint8_t> has_links(model.particle_count(), 0);
  auto links_of = [&](Index g) -> const std::vector<Index>& {
    if (!has_links[g]) {
      links[g] = std::binary_search(converted.begin(), converted.end(), g)
                     ? links_of_converted(model, g)
                     : nearest_with_state(model, g);
      has_links[g] = 1;
      ++result.ghosts_relinked;
    }
    return links[g];
  };

  // What the output shows for a ghost: the average of its links.
  for (Index g = 0; g < model.particle_count(); ++g) {
    if (has_state(model.kind[g])) continue;
    const Index rule = model.display_rule[g];
    if (rule >= 0 && !references_ghost(model, rule)) continue;
    // A ghost of a shaped body that no kernel reaches (no rule, linked to itself) stays so.
    if (rule < 0 && model.lattice.shaped() && model.nearest_material[g] == g &&
        !std::binary_search(converted.begin(), converted.end(), g))
      continue;
    if (links_of(g).empty()) continue;  // nothing with state is left in the body
    model.display_rule[g] = copy_rule(model, links_of(g));
    model.nearest_material[g] = links_of(g).front();
  }

  std::vector<Index> rows;
  if (is_variational(model)) {
    // Converted particles leave every energy cell within one hop; the rows those cells
    // reach lie one hop further.
    rows = rows_near(model, converted, 2 * variational_reach(model));
  } else {
    // Strong form: each pair whose source is gone answers by Eq. 3.3 from the links.
    for (Index a = 0; a < model.particle_count(); ++a) {
      if (!has_state(model.kind[a])) continue;
      bool changed = false;
      for (Index e = model.pairs.offsets[a]; e < model.pairs.offsets[a + 1]; ++e) {
        const Index b = model.pairs.neighbor[e];
        const Index rule = model.pairs.rule[e];
        const bool source_gone =
            rule < 0 ? !has_state(model.kind[b]) : references_ghost(model, rule);
        if (!source_gone) continue;
        const std::vector<Index>& l = links_of(b);
        model.pairs.rule[e] =
            copy_rule(model, l.empty() ? std::vector<Index>{a} : chosen_links(model, b, a, l));
        changed = true;
      }
      if (changed) rows.push_back(a);
    }
  }
  recompile(model, rows, result);
  return result;
}

}  // namespace sphcut
