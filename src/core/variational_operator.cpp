#include "sphcut/core/variational_operator.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>

#include "energy_cell_rules.hpp"
#include "index_set.hpp"
#include "sphcut/core/ghost_rules.hpp"
#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/written_capacity.hpp"

namespace sphcut {
namespace {

using Mat93 = Eigen::Matrix<Real, 9, 3>;
using Mat9 = Eigen::Matrix<Real, 9, 9>;
using Vec9 = Eigen::Matrix<Real, 9, 1>;

// psi(G) = 1/2 vec(G)^T C vec(G), vec row-major (index 3 i + j).
Mat9 elasticity_matrix(const LameParameters& l) {
  Mat9 c = Mat9::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int m = 0; m < 3; ++m)
          c(3 * i + j, 3 * k + m) =
              l.lambda * (i == j) * (k == m) + l.mu * ((i == k) * (j == m) + (i == m) * (j == k));
  return c;
}

// The arrays of an OffsetAccumulator, owned by its caller (which may keep them).
struct AccumulatorStorage {
  std::vector<Mat3> blocks;
  std::vector<std::uint8_t> used;
};

// Rows of the operator accumulated by lattice offset: the two-hop stencil of particle t
// lies within `reach` lattice steps along each axis.
class OffsetAccumulator {
 public:
  OffsetAccumulator(const Lattice& lattice, Index reach, AccumulatorStorage& storage)
      : lattice_(lattice),
        reach_(reach),
        width_(2 * reach + 1),
        blocks_(storage.blocks),
        used_(storage.used) {}
  // The blocks are not cleared: a slot's first add writes it (add_at), which spares
  // clearing megabytes of slots of which a cut's recompile uses a part.
  void start(Index rows) {
    const std::size_t slots = static_cast<std::size_t>(rows) * width_ * width_ * width_;
    if (blocks_.size() < slots) blocks_.resize(slots);
    used_.assign(slots, 0);
  }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::count(used_.begin(), used_.end(), 1));
  }
  void add(Index row_slot, const Int3& from, const Int3& to, const Mat3& block) {
    add_at(static_cast<std::size_t>(row_slot) * width_ * width_ * width_ + local_slot(from, to),
           block);
  }
  // add() with the slot of (from, to) in a row given as local_slot(from, to).
  void add_local(Index row_slot, std::size_t local, const Mat3& block) {
    add_at(static_cast<std::size_t>(row_slot) * width_ * width_ * width_ + local, block);
  }
  std::size_t local_slot(const Int3& from, const Int3& to) const {
    Index local = 0;
    for (int a = 2; a >= 0; --a) {
      const Index d = to[a] - from[a];
      if (d < -reach_ || d > reach_)
        throw std::logic_error("variational operator: offset out of reach");
      local = local * width_ + (d + reach_);
    }
    return static_cast<std::size_t>(local);
  }
  // Entries of one row, in increasing column order (lattice order is column order).
  template <class F>
  void for_each(Index row_slot, const Int3& from, F&& f) const {
    for (Index dz = -reach_; dz <= reach_; ++dz)
      for (Index dy = -reach_; dy <= reach_; ++dy)
        for (Index dx = -reach_; dx <= reach_; ++dx) {
          const Int3 to{from[0] + dx, from[1] + dy, from[2] + dz};
          const std::size_t k =
              static_cast<std::size_t>(row_slot) * width_ * width_ * width_ + local_slot(from, to);
          if (used_[k]) f(lattice_.index_of(to), blocks_[k]);
        }
  }

 private:
  void add_at(std::size_t k, const Mat3& block) {
    if (used_[k]) {
      blocks_[k] += block;
    } else {
      // 0 + block, as a cleared slot would give (-0 becomes +0).
      blocks_[k] = (block.array() + Real{0}).matrix();
      used_[k] = 1;
    }
  }
  const Lattice& lattice_;
  Index reach_, width_;
  std::vector<Mat3>& blocks_;
  std::vector<std::uint8_t>& used_;
};

}  // namespace

Index variational_reach(const Model& model) {
  return static_cast<Index>(
      std::floor(M5Kernel(model.smoothing_length).support_radius() / model.lattice.body.spacing));
}

namespace {

// What every energy cell shares.
struct CellContext {
  const Model& model;
  M5Kernel kernel;
  Real volume;
  Mat9 elasticity;
  Real hourglass;
  Real scale;  // a = -dE/dw / (rho V)
  Index one_hop;

  explicit CellContext(const Model& m)
      : model(m),
        kernel(m.smoothing_length),
        volume(m.particle_volume),
        elasticity(elasticity_matrix(m.lame)),
        hourglass(variational_hourglass_stiffness * m.lame.mu),
        scale(-1.0 / (m.spec.material.density * m.particle_volume)),
        one_hop(variational_reach(m)) {}
};

// The maps of one cell are Kronecker products with the identity, and are stored as their
// vector factor: d vec(G) / d w_u = I (x) p_u^T, i.e. (3 i + j, k) -> delta_ik p_u[j]; the
// hourglass map of pair b, R_b vec(G) = G r_b, is (i, 3 k + j) -> delta_ik r_b[j]. Forming
// the dense 9 x 3 and 9 x 9 products instead costs ten times the arithmetic (the recompile
// of a cut's rows was dominated by it, docs/performance.md).
struct Involved {
  Index particle;
  Int3 coord;  // lattice coordinates, found once per cell
  Vec3 p;      // d vec(G) / d w_particle = I (x) p^T
  Vec3 y;      // sum_b gamma D_b,particle r_b: Y = I (x) y^T
};
struct StencilPair {
  Vec3 r;      // xi_b - xi_c, the lattice offset times the spacing (translation-invariant)
  Int3 coord;  // lattice coordinates of b
  Vec3 g;      // gradient weight
  Real gamma;  // hourglass stiffness
  Index pair;  // in model.pairs
};

// Scratch space of one cell, reused from cell to cell.
struct CellWorkspace {
  std::vector<StencilPair> stencil;
  std::vector<Involved> involved;
  std::vector<Vec3> pair_constant;
  std::vector<std::vector<std::pair<std::size_t, Real>>> d;
  std::vector<Mat93> wp;  // W (I (x) p_u^T)
  std::vector<std::vector<Real>> z;
  std::vector<Vec3> z_constant;

  std::size_t local_index(Index particle, const Int3& coord) {
    for (std::size_t i = 0; i < involved.size(); ++i)
      if (involved[i].particle == particle) return i;
    involved.push_back({particle, coord, Vec3::Zero(), Vec3::Zero()});
    return involved.size() - 1;
  }
};

// (I (x) a^T)^T v for a 9-vector v: component k is sum_j a[j] v(3 k + j).
Vec3 kron_transpose_times(const Vec3& a, const Vec9& v) {
  return Vec3(a.dot(v.segment<3>(0)), a.dot(v.segment<3>(3)), a.dot(v.segment<3>(6)));
}

// Adds the Hessian of cell c's energy, E_c = V psi(G_c) + hourglass terms, to the rows it
// involves: sink.block(row, column, K) and sink.constant(row, c), rows and columns given as
// Involved.
template <class Sink>
void add_cell(const CellContext& ctx, Index c, CellWorkspace& ws, Sink& sink) {
  const Model& model = ctx.model;
  const Lattice& lattice = model.lattice;
  const Int3 cell_coord = lattice.coord_of(c);
  const Real spacing = lattice.body.spacing;
  // Stencil: neighbours with state and ghosts beyond fixed faces (through their odd
  // images); stress-free ghosts and pairs severed by a cut are left out, the free face
  // being the energy's natural boundary.
  ws.stencil.clear();
  Real kernel_sum = ctx.volume * ctx.kernel.value(0);
  Mat3 moment = Mat3::Zero();
  for (Index e = model.pairs.offsets[c]; e < model.pairs.offsets[c + 1]; ++e) {
    if (model.pairs.severed[e]) continue;
    const Index b = model.pairs.neighbor[e];
    if (!has_state(model.kind[b])) {
      // A fixed ghost whose odd image lies across a cut from c would pass the other
      // piece's motion on: towards c it is stress-free (DESIGN.md section 3), like a
      // ghost across the cut itself.
      const std::optional<OddImage> image = odd_image(model, b);
      if (!image || severed_from(model, c, image->particle)) continue;
    }
    // From the lattice offset rather than the reference positions, so that cells with the
    // same offsets are the same to the bit (CellTemplate).
    const Int3 coord = lattice.coord_of(b);
    const Vec3 r = spacing * Vec3(static_cast<Real>(coord[0] - cell_coord[0]),
                                  static_cast<Real>(coord[1] - cell_coord[1]),
                                  static_cast<Real>(coord[2] - cell_coord[2]));
    const Vec3 k = ctx.volume * ctx.kernel.gradient(-r);
    moment += r * k.transpose();
    const Real weight = ctx.volume * ctx.kernel.value(r.norm());
    kernel_sum += weight;
    ws.stencil.push_back({r, coord, k, weight, e});
  }
  const Mat3 correction = gradient_correction(moment);
  for (StencilPair& s : ws.stencil) {
    s.g = correction * s.g;
    s.gamma = ctx.hourglass * ctx.volume * (s.gamma / kernel_sum) / s.r.squaredNorm();
  }

  // Delta w_b = w_b|c - w_c = sum over unknowns D_bu w_u + pair constant e_b, and
  // vec(G_c) = sum_u P_u w_u + q. Odd images are multiples of the identity, so D_bu = s I.
  ws.involved.clear();
  Vec9 q = Vec9::Zero();
  Mat3 hourglass_moment = Mat3::Zero();  // sum_b gamma r_b r_b^T
  const std::size_t stencil_size = ws.stencil.size();
  ws.pair_constant.assign(stencil_size, Vec3::Zero());
  ws.d.resize(stencil_size);
  for (std::size_t si = 0; si < stencil_size; ++si) {
    const StencilPair& s = ws.stencil[si];
    ws.d[si].clear();
    ws.d[si].push_back({ws.local_index(c, cell_coord), -1.0});
    const Index b = model.pairs.neighbor[s.pair];
    if (has_state(model.kind[b])) {
      ws.d[si].push_back({ws.local_index(b, s.coord), 1.0});
    } else {
      const OddImage image = *odd_image(model, b);
      ws.d[si].push_back(
          {ws.local_index(image.particle, lattice.coord_of(image.particle)), image.sign});
      ws.pair_constant[si] = image.constant;
    }
    for (const auto& [u, sign] : ws.d[si]) ws.involved[u].p += sign * s.g;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) q(3 * i + j) += s.g[j] * ws.pair_constant[si][i];
    hourglass_moment += s.gamma * s.r * s.r.transpose();
  }
  // W = V C + sum_b gamma R_b^T R_b, the second term being I (x) hourglass_moment.
  Mat9 w_matrix = ctx.volume * ctx.elasticity;
  for (int i = 0; i < 3; ++i) w_matrix.block<3, 3>(3 * i, 3 * i) += hourglass_moment;

  // E_c = 1/2 vec(G)^T V C vec(G) + 1/2 sum_b gamma |Delta w_b - R_b vec(G)|^2; blocks
  // (t, u) of its Hessian: P_t^T W P_u - P_t^T Y_u - Y_t^T P_u + Z_tu, where
  // Y_u = sum_b gamma R_b^T D_bu and Z_tu = sum_b gamma D_bt D_bu. With the Kronecker forms
  // P_t^T Y_u = (p_t . y_u) I.
  const std::size_t m = ws.involved.size();
  ws.z.resize(m);
  for (auto& row : ws.z) row.assign(m, 0.0);
  ws.z_constant.assign(m, Vec3::Zero());  // sum_b gamma D_bt^T e_b
  Vec9 y_constant = Vec9::Zero();         // sum_b gamma R_b^T e_b
  for (std::size_t si = 0; si < stencil_size; ++si) {
    const StencilPair& s = ws.stencil[si];
    for (const auto& [u, su] : ws.d[si]) {
      ws.involved[u].y += s.gamma * su * s.r;
      ws.z_constant[u] += s.gamma * su * ws.pair_constant[si];
      for (const auto& [t, st] : ws.d[si]) ws.z[t][u] += s.gamma * st * su;
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        y_constant(3 * i + j) += s.gamma * s.r[j] * ws.pair_constant[si][i];
  }
  // Constant part of dE/dw_t: P_t^T (W q - y_c) - Y_t^T q + z_t.
  const Vec9 wq = w_matrix * q - y_constant;
  ws.wp.resize(m);
  for (std::size_t u = 0; u < m; ++u)
    for (int l = 0; l < 3; ++l) ws.wp[u].col(l) = w_matrix.middleCols<3>(3 * l) * ws.involved[u].p;
  for (std::size_t t = 0; t < m; ++t) {
    const Involved& row = ws.involved[t];
    if (!sink.wants(row.particle)) continue;
    for (std::size_t u = 0; u < m; ++u) {
      const Involved& column = ws.involved[u];
      const Mat93& wp = ws.wp[u];
      Mat3 block;
      for (int k = 0; k < 3; ++k) block.row(k) = row.p.transpose() * wp.middleRows<3>(3 * k);
      block.diagonal().array() += ws.z[t][u] - row.p.dot(column.y) - row.y.dot(column.p);
      sink.block(row, column, ctx.scale * block);
    }
    sink.constant(row.particle, ctx.scale * (kron_transpose_times(row.p, wq) -
                                             kron_transpose_times(row.y, q) + ws.z_constant[t]));
  }
}

// Accumulates the rows of the particles with slot_of >= 0.
struct RowSink {
  const std::vector<Index>& slot_of;
  OffsetAccumulator& acc;
  std::vector<Vec3>& constants;

  bool wants(Index particle) const { return slot_of[particle] >= 0; }
  void block(const Involved& row, const Involved& column, const Mat3& k) {
    acc.add(slot_of[row.particle], row.coord, column.coord, k);
  }
  void constant(Index row, const Vec3& c) { constants[slot_of[row]] += c; }
};

// What a cell adds to the rows it involves, as add_cell's sink receives it, for replay by
// cells that add the same bits. A cell whose neighbours all have state reads nothing but
// the lattice offsets of its stencil (r is the offset times the spacing) and which of its
// pairs are severed, so every such cell with the same pair offsets and the same severed
// pairs adds the same bits: the uniform interior is one template, and a planar cut's cells
// on either side of it a few more. One cell of each is evaluated, the others replay it (a
// cut's recompile evaluated some 2,500 cells for 900 rows, docs/performance.md).
struct CellTemplate {
  std::vector<Index> involved_delta;  // involved particle - cell, in add_cell's order
  std::vector<std::size_t> local;     // m x m, row-major: OffsetAccumulator::local_slot(t, u)
  std::vector<Mat3> blocks;           // m x m, row-major
  std::vector<Vec3> constants;        // m
};

// The templates of one compile, by severed-pair mask, for the cells whose neighbours all
// have state and whose pairs have the offsets (neighbour - cell, in pair order) of the first
// such cell. Up to kMaxTemplates (a template is some 60 kB); other cells are evaluated.
class CellTemplates {
 public:
  static constexpr std::size_t kMaxTemplates = 64;

  // The id of the template for cell c, recorded now if it is c's first and there is room,
  // or -1 when c has none (it must be evaluated).
  std::int32_t find(const CellContext& ctx, Index c, CellWorkspace& ws,
                    const OffsetAccumulator& acc);
  const CellTemplate& operator[](std::int32_t id) const {
    return templates_[static_cast<std::size_t>(id)];
  }

 private:
  std::vector<Index> layout_;
  std::vector<std::uint64_t> mask_;  // scratch
  std::map<std::vector<std::uint64_t>, std::int32_t> by_mask_;
  std::vector<CellTemplate> templates_;
};

// Records every row's blocks and constant of one cell.
struct RecordingSink {
  CellTemplate& record;
  bool wants(Index) const { return true; }
  void block(const Involved&, const Involved&, const Mat3& k) { record.blocks.push_back(k); }
  void constant(Index, const Vec3& c) { record.constants.push_back(c); }
};

// Evaluates cell c into a template (and nothing else).
CellTemplate record_cell(const CellContext& ctx, Index c, CellWorkspace& ws,
                         const OffsetAccumulator& acc) {
  CellTemplate t;
  RecordingSink sink{t};
  add_cell(ctx, c, ws, sink);
  for (const Involved& row : ws.involved) {
    t.involved_delta.push_back(row.particle - c);
    for (const Involved& column : ws.involved)
      t.local.push_back(acc.local_slot(row.coord, column.coord));
  }
  return t;
}

std::int32_t CellTemplates::find(const CellContext& ctx, Index c, CellWorkspace& ws,
                                 const OffsetAccumulator& acc) {
  const Model& model = ctx.model;
  const Index begin = model.pairs.offsets[c], end = model.pairs.offsets[c + 1];
  for (Index e = begin; e < end; ++e)
    if (!has_state(model.kind[model.pairs.neighbor[e]])) return -1;
  const auto pairs = static_cast<std::size_t>(end - begin);
  if (layout_.empty())
    for (Index e = begin; e < end; ++e) layout_.push_back(model.pairs.neighbor[e] - c);
  if (pairs != layout_.size()) return -1;
  mask_.assign((pairs + 63) / 64, 0);
  for (std::size_t k = 0; k < pairs; ++k) {
    const Index e = begin + static_cast<Index>(k);
    if (model.pairs.neighbor[e] - c != layout_[k]) return -1;
    if (model.pairs.severed[e]) mask_[k / 64] |= std::uint64_t{1} << (k % 64);
  }
  const auto it = by_mask_.find(mask_);
  if (it != by_mask_.end()) return it->second;
  if (templates_.size() >= kMaxTemplates) return -1;
  const auto id = static_cast<std::int32_t>(templates_.size());
  templates_.push_back(record_cell(ctx, c, ws, acc));
  by_mask_.emplace(mask_, id);
  return id;
}

// Exactly what add_cell(ctx, c, ws, sink) does for a cell whose template t is.
void replay_cell(const CellTemplate& t, Index c, const std::vector<Index>& slot_of,
                 OffsetAccumulator& acc, std::vector<Vec3>& constants) {
  const std::size_t m = t.involved_delta.size();
  for (std::size_t i = 0; i < m; ++i) {
    const Index row = slot_of[c + t.involved_delta[i]];
    if (row < 0) continue;
    for (std::size_t j = i * m; j < (i + 1) * m; ++j) acc.add_local(row, t.local[j], t.blocks[j]);
    constants[row] += t.constants[i];
  }
}

// One row as a template row: its entries' column offsets (column - row) and blocks, and its
// constant without gravity.
struct RowTemplate {
  std::vector<Index> column_delta;
  std::vector<Mat3> blocks;
  Vec3 constant;
};

// Row t of the sum of its candidate cells (`key`: the template id of the cell at each offset
// of `cell_delta`, increasing, or a negative id for none), added in increasing cell order:
// each slot receives the same additions in the same order as in the cell-by-cell sum.
RowTemplate row_from_templates(const CellTemplates& templates, const std::vector<std::int32_t>& key,
                               const std::vector<Index>& cell_delta, Index t,
                               OffsetAccumulator& one_row, const Lattice& lattice) {
  one_row.start(1);
  Vec3 constant = Vec3::Zero();
  for (std::size_t k = 0; k < key.size(); ++k) {
    if (key[k] < 0) continue;
    const CellTemplate& cell = templates[key[k]];
    const std::size_t m = cell.involved_delta.size();
    const Index delta = -cell_delta[k];  // t - c
    const auto i = static_cast<std::size_t>(
        std::find(cell.involved_delta.begin(), cell.involved_delta.end(), delta) -
        cell.involved_delta.begin());
    if (i == m) continue;  // the cell does not involve t
    for (std::size_t j = i * m; j < (i + 1) * m; ++j)
      one_row.add_local(0, cell.local[j], cell.blocks[j]);
    constant += cell.constants[i];
  }
  RowTemplate row;
  one_row.for_each(0, lattice.coord_of(t), [&](Index column, const Mat3& block) {
    row.column_delta.push_back(column - t);
    row.blocks.push_back(block);
  });
  row.constant = constant;
  return row;
}

// Scratch each thread keeps between recompiles (fresh pages: compile_rows below); a whole body's
// accumulator is released.
constexpr std::size_t kept_scratch_bytes = std::size_t{64} << 20;
struct KeptScratch {
  AccumulatorStorage storage, one_row_storage;
  std::vector<Index> slot_of;
  std::vector<std::int32_t> template_of;
};
KeptScratch& kept_scratch() {
  thread_local KeptScratch scratch;
  return scratch;
}

// The rows `rows` (increasing particle indices with state), from the cells `cells`
// (increasing), which must include every cell that involves one of the rows, into `op`.
// Summing the cells in increasing order makes a row the same to the last bit however many
// rows are compiled with it. Rows whose cells all replay templates (CellTemplate) are
// summed once per pattern of templates around them and copied: a planar cut's 900 rows
// have a few dozen, and the sums were most of a cut's recompile (docs/performance.md).
// The other rows are summed cell by cell. op's arrays keep their capacity: a cut's
// recompile fills fresh pages of megabytes otherwise, and the first touch of a page cost as
// much as the arithmetic on the virtual machines we measure on.
void compile_rows(const CellContext& ctx, const std::vector<Index>& rows,
                  const std::vector<Index>& cells, InteriorCells interior, CompiledOperator& op) {
  const Model& model = ctx.model;
  const Lattice& lat = model.lattice;
  const auto particles = static_cast<std::size_t>(model.particle_count());
  KeptScratch& kept = kept_scratch();
  AccumulatorStorage &storage = kept.storage, &one_row_storage = kept.one_row_storage;
  std::vector<Index>& slot_of = kept.slot_of;
  std::vector<std::int32_t>& template_of = kept.template_of;
  constexpr std::int32_t kNoCell = -2, kEvaluated = -1;

  CellWorkspace ws;
  CellTemplates templates;
  OffsetAccumulator acc(lat, 2 * ctx.one_hop, storage);
  OffsetAccumulator one_row(lat, 2 * ctx.one_hop, one_row_storage);
  template_of.assign(particles, kNoCell);
  for (const Index c : cells)
    template_of[c] =
        interior == InteriorCells::Replayed ? templates.find(ctx, c, ws, acc) : kEvaluated;

  // The candidate cells of a row: the particles within one hop, in increasing order.
  std::vector<Index> cell_delta;
  const Int3 dims = lat.dims();
  for (Index dz = -ctx.one_hop; dz <= ctx.one_hop; ++dz)
    for (Index dy = -ctx.one_hop; dy <= ctx.one_hop; ++dy)
      for (Index dx = -ctx.one_hop; dx <= ctx.one_hop; ++dx)
        cell_delta.push_back(dx + dims[0] * (dy + dims[1] * dz));

  // Each row: summed cell by cell (slot_of >= 0) or a template row (row_template).
  slot_of.assign(particles, -1);
  std::vector<std::int32_t> row_template(rows.size(), -1);
  std::vector<RowTemplate> row_templates;
  std::map<std::vector<std::int32_t>, std::int32_t> row_template_of_key;
  std::vector<std::int32_t> key(cell_delta.size());
  Index summed = 0;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Index t = rows[r];
    bool replayed = interior == InteriorCells::Replayed;
    for (std::size_t k = 0; k < cell_delta.size() && replayed; ++k) {
      key[k] = template_of[t + cell_delta[k]];
      replayed = key[k] != kEvaluated;
    }
    if (!replayed) {
      slot_of[t] = summed++;
      continue;
    }
    const auto [it, added] =
        row_template_of_key.emplace(key, static_cast<std::int32_t>(row_templates.size()));
    if (added)
      row_templates.push_back(row_from_templates(templates, key, cell_delta, t, one_row, lat));
    row_template[r] = it->second;
  }

  acc.start(summed);
  std::vector<Vec3> constant(static_cast<std::size_t>(summed), Vec3::Zero());
  RowSink sink{slot_of, acc, constant};
  if (summed > 0)
    for (const Index c : cells) {
      if (template_of[c] >= 0)
        replay_cell(templates[template_of[c]], c, slot_of, acc, constant);
      else
        add_cell(ctx, c, ws, sink);
    }

  clear_keeping_capacity(op);
  // With headroom: the next cut's patch is a little larger as often as not, and growing
  // by exactly that would fault in fresh pages again.
  const auto reserve = [](auto& v, std::size_t n) {
    if (v.capacity() < n) v.reserve(n + n / 4);
  };
  reserve(op.offsets, rows.size() + 1);
  reserve(op.rows, rows.size());
  reserve(op.constant, rows.size());
  std::size_t entries = acc.entries();
  for (const std::int32_t id : row_template)
    if (id >= 0) entries += row_templates[static_cast<std::size_t>(id)].blocks.size();
  reserve(op.columns, entries);
  reserve(op.blocks, entries);
  op.offsets.push_back(0);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Index p = rows[r];
    op.rows.push_back(p);
    if (row_template[r] >= 0) {
      const RowTemplate& row = row_templates[static_cast<std::size_t>(row_template[r])];
      for (const Index delta : row.column_delta) op.columns.push_back(p + delta);
      op.blocks.insert(op.blocks.end(), row.blocks.begin(), row.blocks.end());
      op.constant.push_back(row.constant + model.spec.gravity);
    } else {
      acc.for_each(slot_of[p], lat.coord_of(p), [&](Index column, const Mat3& block) {
        op.columns.push_back(column);
        op.blocks.push_back(block);
      });
      op.constant.push_back(constant[static_cast<std::size_t>(slot_of[p])] + model.spec.gravity);
    }
    op.offsets.push_back(static_cast<Index>(op.columns.size()));
  }
  if (storage.blocks.capacity() * sizeof(Mat3) > kept_scratch_bytes) storage = {};
}

}  // namespace

void reserve_variational_scratch(const Model& model, Index rows) {
  KeptScratch& kept = kept_scratch();
  const auto particles = static_cast<std::size_t>(model.particle_count());
  reserve_written(kept.slot_of, particles, Index{0});
  reserve_written(kept.template_of, particles, std::int32_t{0});
  const auto width = static_cast<std::size_t>(4 * variational_reach(model) + 1);
  const std::size_t slots = std::min(static_cast<std::size_t>(rows) * width * width * width,
                                     kept_scratch_bytes / sizeof(Mat3));
  reserve_written(kept.storage.blocks, slots, Mat3::Zero().eval());
  reserve_written(kept.storage.used, slots, std::uint8_t{0});
}

CompiledOperator compile_variational_operator(const Model& model, InteriorCells interior) {
  std::vector<Index> rows;
  for (Index p = 0; p < model.particle_count(); ++p)
    if (has_state(model.kind[p])) rows.push_back(p);
  CompiledOperator op;
  compile_rows(CellContext(model), rows, rows, interior, op);
  return op;
}

CompiledOperator compile_variational_rows(const Model& model, const std::vector<Index>& rows,
                                          InteriorCells interior) {
  CompiledOperator op;
  compile_variational_rows(model, rows, op, interior);
  return op;
}

void compile_variational_rows(const Model& model, const std::vector<Index>& rows,
                              CompiledOperator& out, InteriorCells interior) {
  const CellContext ctx(model);
  const Lattice& lat = model.lattice;
  // Every cell involving particle t lies within one hop of it (lattice steps along each
  // axis): its neighbours do, and so do the odd images of its fixed-face ghosts.
  std::vector<Index> cells;  // sorted below: a cut's cost follows the rows, not the body
  const Int3 dims = lat.dims();
  for (const Index t : rows) {
    const Int3 ct = lat.coord_of(t);
    for (Index dz = -ctx.one_hop; dz <= ctx.one_hop; ++dz)
      for (Index dy = -ctx.one_hop; dy <= ctx.one_hop; ++dy)
        for (Index dx = -ctx.one_hop; dx <= ctx.one_hop; ++dx) {
          const Int3 c{ct[0] + dx, ct[1] + dy, ct[2] + dz};
          bool inside = true;
          for (int a = 0; a < 3; ++a)
            inside = inside && c[a] >= -lat.layers && c[a] < dims[a] - lat.layers;
          if (!inside) continue;
          const Index p = lat.index_of(c);
          if (has_state(model.kind[p])) cells.push_back(p);
        }
  }
  sort_unique(cells, model.particle_count());
  compile_rows(ctx, rows, cells, interior, out);
}

}  // namespace sphcut
