#include "sphcut/core/deformation_gradient.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "energy_cell_rules.hpp"
#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/variational_operator.hpp"

namespace sphcut {

std::size_t DeformationStencil::memory_bytes() const {
  return cells.capacity() * sizeof(Index) + cell_of.capacity() * sizeof(Index) +
         offsets.capacity() * sizeof(Index) + entries.capacity() * sizeof(StencilEntry) +
         entry_cell.capacity() * sizeof(Index) + incidence_offsets.capacity() * sizeof(Index) +
         incidences.capacity() * sizeof(StencilIncidence);
}

namespace {

// What every cell's compilation shares.
struct CellContext {
  M5Kernel kernel;
  Real volume;
  Real hourglass;
  explicit CellContext(const Model& model)
      : kernel(model.smoothing_length),
        volume(model.particle_volume),
        hourglass(variational_hourglass_stiffness * model.lame.mu) {}
};

// Appends the entries of cell c (a particle with state) to `entries`.
void compile_cell(const Model& model, const CellContext& ctx, Index c,
                  std::vector<StencilEntry>& entries) {
  const Vec3& xc = model.reference_position[c];
  const std::size_t first = entries.size();
  Real kernel_sum = ctx.volume * ctx.kernel.value(0);
  Mat3 moment = Mat3::Zero();
  for (Index e = model.pairs.offsets[c]; e < model.pairs.offsets[c + 1]; ++e) {
    if (model.pairs.severed[e]) continue;
    const Index b = model.pairs.neighbor[e];
    StencilEntry entry;
    entry.particle = b;
    entry.constant = Vec3::Zero();
    if (!has_state(model.kind[b])) {
      const std::optional<OddImage> image = odd_image(model, b);
      if (!image || severed_from(model, c, image->particle)) continue;
      entry.particle = image->particle;
      entry.sign = image->sign;
      entry.constant = image->constant;
    }
    const Vec3 r = model.reference_position[b] - xc;
    entry.offset = r;
    entry.gradient = ctx.volume * ctx.kernel.gradient(-r);
    entry.hourglass = ctx.volume * ctx.kernel.value(r.norm());
    moment += r * entry.gradient.transpose();
    kernel_sum += entry.hourglass;
    entries.push_back(entry);
  }
  const Mat3 correction = gradient_correction(moment);
  for (std::size_t k = first; k < entries.size(); ++k) {
    StencilEntry& entry = entries[k];
    entry.gradient = correction * entry.gradient;
    entry.hourglass =
        ctx.hourglass * ctx.volume * (entry.hourglass / kernel_sum) / entry.offset.squaredNorm();
  }
}

// Closes the cell `cell_of[c]` just appended (its entries are entries[offsets.back(), end)).
void close_cell(DeformationStencil& s, Index c) {
  s.cell_of[c] = s.cell_count();
  s.cells.push_back(c);
  for (std::size_t k = static_cast<std::size_t>(s.offsets.back()); k < s.entries.size(); ++k)
    s.entry_cell.push_back(s.cell_count() - 1);
  s.offsets.push_back(static_cast<Index>(s.entries.size()));
}

// Incidences, counted then filled in increasing entry order (a fixed summation order:
// the forces are the same to the bit for any thread count).
void build_incidences(DeformationStencil& s, Index n) {
  s.incidence_offsets.assign(n + 1, 0);
  for (std::size_t e = 0; e < s.entries.size(); ++e) {
    ++s.incidence_offsets[s.cells[s.entry_cell[e]] + 1];
    ++s.incidence_offsets[s.entries[e].particle + 1];
  }
  for (Index p = 0; p < n; ++p) s.incidence_offsets[p + 1] += s.incidence_offsets[p];
  s.incidences.resize(s.incidence_offsets[n]);
  std::vector<Index> fill(s.incidence_offsets.begin(), s.incidence_offsets.end() - 1);
  for (std::size_t e = 0; e < s.entries.size(); ++e) {
    const Index entry = static_cast<Index>(e);
    s.incidences[fill[s.cells[s.entry_cell[e]]]++] = {entry, -1.0};
    s.incidences[fill[s.entries[e].particle]++] = {entry, s.entries[e].sign};
  }
}

}  // namespace

DeformationStencil compile_deformation_stencil(const Model& model) {
  DeformationStencil s;
  const Index n = model.particle_count();
  const CellContext ctx(model);
  s.cell_of.assign(n, -1);
  s.offsets.push_back(0);
  for (Index c = 0; c < n; ++c) {
    if (!has_state(model.kind[c])) continue;
    compile_cell(model, ctx, c, s.entries);
    close_cell(s, c);
  }
  build_incidences(s, n);
  return s;
}

DeformationStencil recompile_deformation_cells(const Model& model,
                                               const DeformationStencil& previous,
                                               const std::vector<Index>& particles) {
  const Index n = model.particle_count();
  if (previous.cell_of.size() != static_cast<std::size_t>(n))
    throw std::logic_error("recompile_deformation_cells: the previous stencil is of another model");
  std::vector<std::uint8_t> fresh(static_cast<std::size_t>(n), 0);
  for (const Index p : particles) fresh[static_cast<std::size_t>(p)] = 1;
  DeformationStencil s;
  const CellContext ctx(model);
  s.cell_of.assign(n, -1);
  s.offsets.push_back(0);
  s.entries.reserve(previous.entries.size());
  for (Index c = 0; c < n; ++c) {
    if (!has_state(model.kind[c])) continue;
    const Index old = previous.cell_of[c];
    if (fresh[static_cast<std::size_t>(c)] || old < 0)
      compile_cell(model, ctx, c, s.entries);
    else
      s.entries.insert(s.entries.end(), previous.entries.begin() + previous.offsets[old],
                       previous.entries.begin() + previous.offsets[old + 1]);
    close_cell(s, c);
  }
  build_incidences(s, n);
  return s;
}

Mat3 displacement_gradient(const DeformationStencil& s, Index c, const std::vector<Vec3>& d,
                           bool with_constant) {
  Mat3 g = Mat3::Zero();
  for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e)
    g += entry_difference(s, c, e, d, with_constant) * s.entries[e].gradient.transpose();
  return g;
}

}  // namespace sphcut
