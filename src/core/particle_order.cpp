#include "sphcut/core/particle_order.hpp"

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

// The low 21 bits of v, spread to every third bit (bit k to bit 3k).
std::uint64_t spread_bits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

void require_permutation(const ParticleOrder& order, Index particles) {
  const auto n = static_cast<std::size_t>(particles);
  if (order.new_of_old.size() != n || order.old_of_new.size() != n)
    throw std::invalid_argument("reorder_system: order has " +
                                std::to_string(order.new_of_old.size()) + " entries for " +
                                std::to_string(particles) + " particles");
  for (Index p = 0; p < particles; ++p) {
    const Index q = order.new_of_old[p];
    if (q < 0 || q >= particles || order.old_of_new[q] != p)
      throw std::invalid_argument("reorder_system: order.new_of_old[" + std::to_string(p) +
                                  "] = " + std::to_string(q) + " is not a permutation's");
  }
}

template <bool kToNew>
std::vector<Vec3> permuted(const std::vector<Vec3>& values, const ParticleOrder& order) {
  const std::vector<Index>& target = kToNew ? order.new_of_old : order.old_of_new;
  if (values.size() != target.size())
    throw std::invalid_argument(std::string(kToNew ? "to_new_order" : "to_old_order") +
                                ": values has " + std::to_string(values.size()) +
                                " entries for an order of " + std::to_string(target.size()) +
                                " particles");
  std::vector<Vec3> out(values.size(), Vec3::Zero());
  for (std::size_t p = 0; p < values.size(); ++p) out[target[p]] = values[p];
  return out;
}

template <bool kToNew>
State permuted(const State& state, const ParticleOrder& order) {
  State out;
  out.displacement = permuted<kToNew>(state.displacement, order);
  out.velocity = permuted<kToNew>(state.velocity, order);
  out.acceleration = permuted<kToNew>(state.acceleration, order);
  out.previous_acceleration = permuted<kToNew>(state.previous_acceleration, order);
  out.work = permuted<kToNew>(state.work, order);
  out.scratch_displacement = permuted<kToNew>(state.scratch_displacement, order);
  out.scratch_velocity = permuted<kToNew>(state.scratch_velocity, order);
  out.time = state.time;
  out.step = state.step;
  out.acceleration_valid = state.acceleration_valid;
  out.history = state.history;
  return out;
}

}  // namespace

ParticleOrder lattice_order(Index particles) {
  ParticleOrder order;
  order.new_of_old.resize(static_cast<std::size_t>(particles));
  for (Index p = 0; p < particles; ++p) order.new_of_old[p] = p;
  order.old_of_new = order.new_of_old;
  return order;
}

ParticleOrder morton_order(const Lattice& lattice) {
  const Index particles = lattice.particle_count();
  const Int3 dims = lattice.dims();
  std::vector<std::pair<std::uint64_t, Index>> keyed(static_cast<std::size_t>(particles));
  for (Index p = 0; p < particles; ++p) {
    const auto x = static_cast<std::uint64_t>(p % dims[0]);
    const auto y = static_cast<std::uint64_t>((p / dims[0]) % dims[1]);
    const auto z = static_cast<std::uint64_t>(p / (dims[0] * dims[1]));
    keyed[p] = {spread_bits(x) | spread_bits(y) << 1 | spread_bits(z) << 2, p};
  }
  // Codes are distinct (coordinates below 2^21), so the order is fully determined.
  std::sort(keyed.begin(), keyed.end());
  ParticleOrder order;
  order.new_of_old.resize(keyed.size());
  order.old_of_new.resize(keyed.size());
  for (std::size_t q = 0; q < keyed.size(); ++q) {
    order.old_of_new[q] = keyed[q].second;
    order.new_of_old[keyed[q].second] = static_cast<Index>(q);
  }
  return order;
}

ReorderedSystem reorder_system(const Model& model, ParticleOrder order) {
  if (model.spec.material.model != MaterialModel::Linear)
    throw std::invalid_argument(
        "reorder_system: material.model is not linear (its forces are not the compiled "
        "operator)");
  require_permutation(order, model.particle_count());
  const CompiledOperator& op = model.op;
  std::vector<std::pair<Index, Index>> row_of_new;  // (new particle index, old row)
  row_of_new.reserve(op.rows.size());
  for (Index r = 0; r < op.row_count(); ++r)
    row_of_new.emplace_back(order.new_of_old[op.rows[r]], r);
  std::sort(row_of_new.begin(), row_of_new.end());

  ReorderedSystem system;
  system.relaxation_time = model.spec.material.relaxation_time;
  CompiledOperator& out = system.op;
  out.rows.reserve(op.rows.size());
  out.offsets.reserve(op.offsets.size());
  out.columns.reserve(op.columns.size());
  out.blocks.reserve(op.columns.size());
  out.constant.reserve(op.constant.size());
  out.offsets.push_back(0);
  for (const auto& [particle, r] : row_of_new) {
    out.rows.push_back(particle);
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      out.columns.push_back(order.new_of_old[op.columns[e]]);
      out.blocks.push_back(entry_block(op, r, e));
    }
    out.offsets.push_back(static_cast<Index>(out.columns.size()));
    out.constant.push_back(op.constant[r]);
  }
  system.order = std::move(order);
  return system;
}

std::vector<Vec3> to_new_order(const std::vector<Vec3>& values, const ParticleOrder& order) {
  return permuted<true>(values, order);
}

std::vector<Vec3> to_old_order(const std::vector<Vec3>& values, const ParticleOrder& order) {
  return permuted<false>(values, order);
}

State to_new_order(const State& state, const ParticleOrder& order) {
  return permuted<true>(state, order);
}

State to_old_order(const State& state, const ParticleOrder& order) {
  return permuted<false>(state, order);
}

void step(const ReorderedSystem& system, State& state, Real dt,
          const IntegratorSettings& settings) {
  step_linear(system.op, system.relaxation_time, state, dt, settings);
}

}  // namespace sphcut
