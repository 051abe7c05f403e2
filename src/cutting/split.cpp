#include "sphcut/cutting/split.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include "lattice_box.hpp"
#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

enum class Side : std::uint8_t { Away = 0, A = 1, B = 2 };

bool in_lattice(const Lattice& lat, const Int3& c) {
  const Int3 dims = lat.dims();
  for (int a = 0; a < 3; ++a)
    if (c[a] < -lat.layers || c[a] >= dims[a] - lat.layers) return false;
  return true;
}

// The particle of `set` nearest to `position` (ties within a relative 1e-9 all kept, in
// increasing order), searched on the lattice ring by ring around `around`; the lattice is
// its own cell list. Empty when the set holds nothing within `max_ring` steps.
std::vector<Index> nearest_in(const Model& model, const std::vector<std::uint8_t>& set,
                              const std::vector<Vec3>& positions, Index around, Index max_ring) {
  const Lattice& lat = model.lattice;
  const Real dx = lat.body.spacing;
  const Vec3& x = positions[around];
  const Int3 c = lat.coord_of(around);
  const Int3 dims = lat.dims();
  const auto inside = [&](Index v, int axis) {
    return v >= -lat.layers && v < dims[axis] - lat.layers;
  };
  Real best = std::numeric_limits<Real>::infinity();
  std::vector<Index> found;
  const auto visit = [&](Index qx, Index qy, Index qz) {
    const Index p = (qx + lat.layers) + dims[0] * ((qy + lat.layers) + dims[1] * (qz + lat.layers));
    if (!set[p]) return;
    const Real d = (positions[p] - x).norm();
    if (d < best * (1 - 1e-9)) {
      best = d;
      found.clear();
    }
    if (d <= best * (1 + 1e-9)) found.push_back(p);
  };
  // Ring by ring, each ring's points (Chebyshev distance `ring`) in lattice order: the rows
  // of the ring's top and bottom layers and of its front and back whole, the others at
  // their two ends only.
  for (Index ring = 0; ring <= max_ring && (ring - 1) * dx <= best; ++ring)
    for (Index dz = -ring; dz <= ring; ++dz) {
      if (!inside(c[2] + dz, 2)) continue;
      for (Index dy = -ring; dy <= ring; ++dy) {
        if (!inside(c[1] + dy, 1)) continue;
        const bool whole_row = std::abs(dz) == ring || std::abs(dy) == ring;
        for (Index dxs = -ring; dxs <= ring; dxs += (whole_row || ring == 0) ? 1 : 2 * ring)
          if (inside(c[0] + dxs, 0)) visit(c[0] + dxs, c[1] + dy, c[2] + dz);
      }
    }
  std::sort(found.begin(), found.end());
  return found;
}

// Pair index of (a, b), or -1. Neighbour lists are sorted by index.
Index find_pair(const Model& model, Index a, Index b) {
  const auto begin = model.pairs.neighbor.begin() + model.pairs.offsets[a];
  const auto end = model.pairs.neighbor.begin() + model.pairs.offsets[a + 1];
  const auto it = std::lower_bound(begin, end, b);
  return it != end && *it == b ? static_cast<Index>(it - model.pairs.neighbor.begin()) : -1;
}

// The particles a severed pair's rule copies from.
std::vector<Index> references_of(const Model& model, Index pair) {
  std::vector<Index> refs;
  const Index rule = model.pairs.rule[pair];
  for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t)
    refs.push_back(model.rules.term(t).particle);
  return refs;
}

// The particles whose lattice position lies in the axis-aligned box around the surface's
// corners grown by `margin`, in increasing order (z, y, x loops are index order). Every
// reference position within `margin` of the surface is among them.
std::vector<Index> lattice_box_around(const Lattice& lat, const CutSurface& surface, Real margin) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<Real>::infinity()), hi = -lo;
  for (const Vec3& x : corners(surface)) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const auto [first, last] = lattice_box_of(lat, lo, hi, margin);
  std::vector<Index> box;
  for (Index z = first[2]; z <= last[2]; ++z)
    for (Index y = first[1]; y <= last[1]; ++y)
      for (Index x = first[0]; x <= last[0]; ++x) box.push_back(lat.index_of({x, y, z}));
  return box;
}

}  // namespace

SplitResult split_along(Model& model, const CutSurface& surface,
                        const std::vector<Vec3>& positions) {
  const Index n = model.particle_count();
  const Lattice& lat = model.lattice;
  const Real dx = lat.body.spacing;
  const Real support = M5Kernel(model.smoothing_length).support_radius();
  SplitResult result;
  if (model.spec.operator_kind != OperatorKind::Variational &&
      model.spec.boundaries.stress_free_rule == StressFreeRule::TractionFree)
    // A traction-free ghost's rule reads particles two and more layers along the face,
    // beyond its consultant's support, so a ghost on one side of a cut would pass the
    // other side's motion on (measured: 816 coupling entries after a full cut of the
    // 9^3 cube). The thesis's copy rule reads only the nearest particle.
    throw std::invalid_argument(
        "cutting: operator \"corrected\" or \"thesis\" with stress_free_rule "
        "\"traction_free\" cannot be cut (its ghost rules reach across the cut); use "
        "operator \"variational\" or stress_free_rule \"copy\"");

  // Steps 1-2: particles that project onto the surface, no farther from it than the
  // kernel support, sorted into sides. Ghosts count too: a fixed-face ghost across the
  // cut must stop clamping the other side (it becomes stress-free towards it), and a
  // stress-free ghost across the cut must not pass the other side's motion on.
  // Each particle's side depends on its position alone: a parallel pass, and the counts
  // are integer sums. The later steps visit only the particles found here.
  // On the reference positions (the lattice's) only the lattice box around the surface can
  // hold such particles, so a cut's cost follows the surface, not the body; the current
  // positions may have moved anywhere, so every particle is tested.
  std::vector<Index> candidates;
  const bool on_lattice = positions.data() == model.reference_position.data() &&
                          surface.origin.allFinite() && surface.edge.allFinite() &&
                          surface.sweep.allFinite() && std::isfinite(surface.edge_length) &&
                          std::isfinite(surface.sweep_length);
  if (on_lattice) candidates = lattice_box_around(lat, surface, support);
  const auto candidate_count =
      static_cast<std::int64_t>(on_lattice ? candidates.size() : static_cast<std::size_t>(n));
  const auto candidate = [&](std::int64_t i) {
    return on_lattice ? candidates[static_cast<std::size_t>(i)] : static_cast<Index>(i);
  };
  const Vec3 surface_normal = normal(surface);
  std::vector<Side> side(n, Side::Away);
  Index count_a = 0, count_b = 0;
#pragma omp parallel for if (candidate_count >= parallel_threshold) schedule(static) \
    reduction(+ : count_a, count_b)
  for (std::int64_t i = 0; i < candidate_count; ++i) {
    const Index p = candidate(i);
    const Real distance = (positions[p] - surface.origin).dot(surface_normal);  // signed_distance
    if (std::abs(distance) >= support || !projects_inside(surface, positions[p], 1e-9 * dx))
      continue;
    side[p] = distance < 0 ? Side::A : Side::B;
    ++(side[p] == Side::A ? count_a : count_b);
  }
  result.side_a = count_a;
  result.side_b = count_b;
  result.near_particles = count_a + count_b;
  std::vector<Index> near;  // the particles with state among them, in increasing order
  near.reserve(static_cast<std::size_t>(result.near_particles));
  for (std::int64_t i = 0; i < candidate_count; ++i) {
    const Index p = candidate(i);
    if (side[p] != Side::Away && has_state(model.kind[p])) near.push_back(p);
  }

  // Step 3: A_min and B_min, the particles with state of each side that face the other
  // across one lattice step: the layers between which the cut runs.
  std::vector<Index> minimal;
  for (const Index p : near) {
    const Int3 c = lat.coord_of(p);
    bool faces_other = false;
    for (Index dz = -1; dz <= 1 && !faces_other; ++dz)
      for (Index dy = -1; dy <= 1 && !faces_other; ++dy)
        for (Index dxs = -1; dxs <= 1 && !faces_other; ++dxs) {
          const Int3 q{c[0] + dxs, c[1] + dy, c[2] + dz};
          if (!in_lattice(lat, q)) continue;
          const Side s = side[lat.index_of(q)];
          faces_other = s != Side::Away && s != side[p];
        }
    if (faces_other) minimal.push_back(p);
  }
  std::vector<std::uint8_t> min_a(n, 0), min_b(n, 0);
  for (const Index p : minimal) (side[p] == Side::A ? min_a : min_b)[p] = 1;

  // Steps 4-5: for each particle with state, every pair partner across the surface acts
  // as a ghost copying the nearest particle of the consultant's minimal set.
  const Index reach = static_cast<Index>(std::ceil(support / dx)) + 1;
  // The pairs are listed first (in pair order), then their nearest-particle searches,
  // each independent of the others, run in parallel.
  struct Crossing {
    Index pair;
    Index partner;
    Side consultant_side;
  };
  std::vector<Crossing> crossings;
  for (const Index a : near) {
    for (Index e = model.pairs.offsets[a]; e < model.pairs.offsets[a + 1]; ++e) {
      const Index s = model.pairs.neighbor[e];
      if (side[s] == Side::Away || side[s] == side[a] || model.pairs.severed[e]) continue;
      crossings.push_back({e, s, side[a]});
    }
  }
  // A search depends on the partner and the consultant's side only, and a partner next to
  // the cut is met from tens of particles across it: each (partner, side) is searched once.
  const auto search_key = [](const Crossing& c) {
    return 2 * static_cast<std::int64_t>(c.partner) + (c.consultant_side == Side::A ? 0 : 1);
  };
  std::vector<std::int64_t> searches;
  searches.reserve(crossings.size());
  for (const Crossing& c : crossings) searches.push_back(search_key(c));
  std::sort(searches.begin(), searches.end());
  searches.erase(std::unique(searches.begin(), searches.end()), searches.end());
  std::vector<std::vector<Index>> found(searches.size());
  const auto search_count = static_cast<std::int64_t>(searches.size());
#pragma omp parallel for if (search_count >= 64) schedule(static)
  for (std::int64_t i = 0; i < search_count; ++i) {
    const std::int64_t key = searches[static_cast<std::size_t>(i)];
    found[static_cast<std::size_t>(i)] = nearest_in(model, key % 2 == 0 ? min_a : min_b, positions,
                                                    static_cast<Index>(key / 2), reach);
  }
  // The crossings are in increasing pair order (near is increasing, and each particle's
  // pairs follow one another in it), so the cuts are too: found by binary search below.
  std::vector<PairCut> cuts;
  cuts.reserve(crossings.size());
  for (const Crossing& c : crossings) {
    const auto at = std::lower_bound(searches.begin(), searches.end(), search_key(c));
    cuts.push_back({c.pair, found[static_cast<std::size_t>(at - searches.begin())]});
  }
  const auto cut_of = [&cuts](Index e) -> const PairCut* {
    const auto it = std::lower_bound(cuts.begin(), cuts.end(), e,
                                     [](const PairCut& c, Index pair) { return c.pair < pair; });
    return it != cuts.end() && it->pair == e ? &*it : nullptr;
  };

  // Edge pass (thesis figure 3-7): when a particle next to the cut sees two or three of
  // its axis neighbours, in orthogonal directions, as ghosts copying the same particle r,
  // its diagonal across them must be a ghost towards it too, copying r; and towards that
  // diagonal particle it answers with the average of those neighbours.
  auto severed = [&](Index e) {
    return e >= 0 && (model.pairs.severed[e] || cut_of(e) != nullptr);
  };
  auto references = [&](Index e) {
    const PairCut* cut = cut_of(e);
    return cut != nullptr ? cut->references : references_of(model, e);
  };
  std::map<Index, std::vector<Index>> edge_cuts;
  for (const Index a : minimal) {
    const Int3 c = lat.coord_of(a);
    struct AxisGhost {
      int axis;
      Index particle;
      std::vector<Index> refs;
    };
    std::vector<AxisGhost> ghosts;
    for (int axis = 0; axis < 3; ++axis)
      for (const Index step : {-1, 1}) {
        Int3 q = c;
        q[axis] += step;
        if (!in_lattice(lat, q)) continue;
        const Index g = lat.index_of(q);
        const Index e = find_pair(model, a, g);
        if (severed(e)) ghosts.push_back({axis, g, references(e)});
      }
    auto add_diagonal = [&](const std::vector<const AxisGhost*>& set) {
      for (std::size_t i = 0; i < set.size(); ++i)
        for (std::size_t j = i + 1; j < set.size(); ++j)
          if (set[i]->axis == set[j]->axis || set[i]->refs != set[j]->refs) return;
      Int3 h = c;
      for (const AxisGhost* g : set) {
        const Int3 gc = lat.coord_of(g->particle);
        for (int k = 0; k < 3; ++k) h[k] += gc[k] - c[k];
      }
      if (!in_lattice(lat, h)) return;
      const Index hp = lat.index_of(h);
      const Index e = find_pair(model, a, hp);
      if (e < 0 || severed(e) || edge_cuts.count(e)) return;
      edge_cuts[e] = set[0]->refs;
      const Index back = find_pair(model, hp, a);
      if (back >= 0 && !severed(back) && !edge_cuts.count(back)) {
        std::vector<Index> refs;
        for (const AxisGhost* g : set)
          if (has_state(model.kind[g->particle])) refs.push_back(g->particle);
        edge_cuts[back] = refs;
      }
    };
    for (std::size_t i = 0; i < ghosts.size(); ++i)
      for (std::size_t j = i + 1; j < ghosts.size(); ++j) {
        add_diagonal({&ghosts[i], &ghosts[j]});
        for (std::size_t k = j + 1; k < ghosts.size(); ++k)
          add_diagonal({&ghosts[i], &ghosts[j], &ghosts[k]});
      }
  }
  result.edge_links = static_cast<Index>(edge_cuts.size());

  // The edge pass's pairs are none of the crossings' (it skips severed ones): both merged
  // in pair order.
  std::vector<PairCut> edits;
  edits.reserve(cuts.size() + edge_cuts.size());
  auto edge = edge_cuts.begin();
  for (PairCut& cut : cuts) {
    for (; edge != edge_cuts.end() && edge->first < cut.pair; ++edge)
      edits.push_back({edge->first, std::move(edge->second)});
    edits.push_back(std::move(cut));
  }
  for (; edge != edge_cuts.end(); ++edge) edits.push_back({edge->first, std::move(edge->second)});
  result.edit = sever_pairs(model, edits);
  return result;
}

}  // namespace sphcut
