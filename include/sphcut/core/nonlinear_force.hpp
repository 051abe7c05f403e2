#pragma once
// Forces of the nonlinear material models (issue 11, docs/nonlinear.md) on the energy
// cells of the variational operator:
//   E = sum_c V psi(F_c) + 1/2 sum_c sum_b gamma_cb |e_cb|^2,
//   e_cb = (x_b|c - x_c) - F_c (xi_b - xi_c)      (x = xi + d),
// rho V a_t = -dE/dd_t + rho V g. The hourglass vector e_cb is linear in d and turns with
// the body (e -> Q e under x -> Q x), so the hourglass energy is that of the linear
// operator and is rotation-invariant as it is; its Kelvin-Voigt damping is on w = d + T u
// as in the linear model (e of a rigid motion and its rate vanish). With
//   S_c = V P(F_c, dF_c/dt) - sum_b gamma_cb e_cb(w) (xi_b - xi_c)^T,
// entry (c, b) contributes f_cb = S_c g_cb + gamma_cb e_cb(w) to dE/d(d_b|c - d_c).
#include <vector>

#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// Writes the acceleration of every row of model.op (the particles with state). `scratch`
// holds the per-cell stress (resized to 6 entries per particle on first use; no allocation
// afterwards). The model's material must not be Linear. Each row is summed in a fixed
// order: the result is the same to the bit for any number of threads.
void evaluate_nonlinear_acceleration(const Model& model, const std::vector<Vec3>& displacement,
                                     const std::vector<Vec3>& velocity, std::vector<Vec3>& scratch,
                                     std::vector<Vec3>& acceleration);

// E of the displacement (elastic and hourglass energy; no gravity, no kinetic energy).
Real nonlinear_elastic_energy(const Model& model, const std::vector<Vec3>& displacement);

}  // namespace sphcut
