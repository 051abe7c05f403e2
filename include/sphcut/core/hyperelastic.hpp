#pragma once
// Stress of the nonlinear material models (docs/nonlinear.md), per energy cell, from the
// deformation gradient F and its rate dF/dt. With R the rotation of F's polar
// decomposition F = R S and the small-strain Hooke law sigma(e) = lambda tr(e) I + 2 mu e:
//   corotational:  psi = mu |F - R|^2 + lambda/2 tr(S - I)^2,  P = R sigma(S - I)
//                  (McAdams et al. 2011);
//   Neo-Hookean:   psi = mu/2 (tr(F^T F) - 3) + lambda'/2 (J - alpha)^2 - psi_0,
//                  P = mu F + lambda' (J - alpha) cof(F),  lambda' = lambda + mu,
//                  alpha = 1 + mu / lambda'  (Smith, de Goes, Kim 2018, section 3.4:
//                  the Lame parameters re-fitted so that the linearisation is Hooke's;
//                  finite through inversion, J <= 0);
// both plus the Kelvin-Voigt damping on the rotated strain rate, P_v = R sigma(T sym(R^T
// dF/dt)), which vanishes for a rigid motion. Both reduce to Hooke + Kelvin-Voigt for small
// strains and rotations.
#include "sphcut/core/material.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

// The rotation R of F = R S (S symmetric positive semi-definite), from the SVD
// F = U Sigma V^T as U V^T with the sign of the smallest singular direction flipped when
// det F < 0 (so that R is a rotation even for an inverted cell).
Mat3 polar_rotation(const Mat3& f);

// First Piola-Kirchhoff stress P = dpsi/dF + P_v. `model` must not be Linear.
Mat3 first_piola_stress(MaterialModel model, const LameParameters& lame, Real relaxation_time,
                        const Mat3& f, const Mat3& f_rate);

// psi(F), zero at F = I. `model` must not be Linear.
Real strain_energy_density(MaterialModel model, const LameParameters& lame, const Mat3& f);

}  // namespace sphcut
