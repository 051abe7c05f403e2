#include "sphcut/core/nonlinear_force.hpp"

#include <stdexcept>

#include "sphcut/core/deformation_gradient.hpp"
#include "sphcut/core/hyperelastic.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

// e_cb(w) = (w_b|c - w_c) - G_c(w) (xi_b - xi_c).
Vec3 hourglass_vector(const DeformationStencil& s, Index c, Index e, const std::vector<Vec3>& d,
                      const std::vector<Vec3>& u, Real t, const Mat3& g_w) {
  Vec3 difference = entry_difference(s, c, e, d);
  if (t > 0) difference += t * entry_difference(s, c, e, u, false);
  return difference - g_w * s.entries[e].offset;
}

}  // namespace

void evaluate_nonlinear_acceleration(const Model& model, const std::vector<Vec3>& displacement,
                                     const std::vector<Vec3>& velocity, std::vector<Vec3>& scratch,
                                     std::vector<Vec3>& acceleration) {
  const Material& material = model.spec.material;
  if (material.model == MaterialModel::Linear)
    throw std::logic_error("evaluate_nonlinear_acceleration: the material is linear");
  const DeformationStencil& s = model.deformation;
  if (s.cell_of.size() != model.kind.size())
    throw std::logic_error("evaluate_nonlinear_acceleration: the deformation stencil is stale");
  const Real t = material.relaxation_time;
  const Real volume = model.particle_volume;
  const std::size_t need = 6 * s.cells.size();
  if (scratch.size() < need) scratch.resize(need);

  // Pass 1, per cell: S_c (columns 0-2) and G_c(w) (columns 3-5).
  const Index cells = s.cell_count();
#pragma omp parallel for schedule(static) if (cells > parallel_threshold)
  for (Index c = 0; c < cells; ++c) {
    const Mat3 grad_d = displacement_gradient(s, c, displacement);
    const Mat3 grad_u = t > 0 ? displacement_gradient(s, c, velocity, false) : Mat3::Zero();
    const Mat3 f = Mat3::Identity() + grad_d;
    const Mat3 g_w = grad_d + t * grad_u;
    Mat3 stress = volume * first_piola_stress(material.model, model.lame, t, f, grad_u);
    for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e)
      stress -= s.entries[e].hourglass * hourglass_vector(s, c, e, displacement, velocity, t, g_w) *
                s.entries[e].offset.transpose();
    for (int k = 0; k < 3; ++k) {
      scratch[6 * c + k] = stress.col(k);
      scratch[6 * c + 3 + k] = g_w.col(k);
    }
  }

  // Pass 2, per row: a_p = -(1 / rho V) sum over p's incidences of coefficient f_cb + g.
  const Real scale = -1.0 / (material.density * volume);
  const Index rows = model.op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Index p = model.op.rows[r];
    Vec3 sum = Vec3::Zero();
    for (Index i = s.incidence_offsets[p]; i < s.incidence_offsets[p + 1]; ++i) {
      const StencilIncidence& inc = s.incidences[i];
      const Index c = s.entry_cell[inc.entry];
      Mat3 stress, g_w;
      for (int k = 0; k < 3; ++k) {
        stress.col(k) = scratch[6 * c + k];
        g_w.col(k) = scratch[6 * c + 3 + k];
      }
      const StencilEntry& x = s.entries[inc.entry];
      sum += inc.coefficient *
             (stress * x.gradient +
              x.hourglass * hourglass_vector(s, c, inc.entry, displacement, velocity, t, g_w));
    }
    acceleration[p] = scale * sum + model.spec.gravity;
  }
}

Real nonlinear_elastic_energy(const Model& model, const std::vector<Vec3>& displacement) {
  const Material& material = model.spec.material;
  const DeformationStencil& s = model.deformation;
  Real energy = 0;
  for (Index c = 0; c < s.cell_count(); ++c) {
    const Mat3 grad_d = displacement_gradient(s, c, displacement);
    energy += model.particle_volume *
              strain_energy_density(material.model, model.lame, Mat3::Identity() + grad_d);
    for (Index e = s.offsets[c]; e < s.offsets[c + 1]; ++e) {
      const Vec3 h = entry_difference(s, c, e, displacement) - grad_d * s.entries[e].offset;
      energy += 0.5 * s.entries[e].hourglass * h.squaredNorm();
    }
  }
  return energy;
}

}  // namespace sphcut
