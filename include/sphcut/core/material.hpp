#pragma once
// Linear viscoelastic material: generalised Hooke + Kelvin-Voigt (thesis Eqs. 2.13-2.14).
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Material {
  Real youngs_modulus = 0.7;   // E
  Real poisson_ratio = 0.3;    // nu, in (-1, 0.5)
  Real relaxation_time = 0.2;  // T of the Kelvin-Voigt damping, >= 0
  Real density = 1.0;          // rho, > 0
};

struct LameParameters {
  Real lambda;
  Real mu;
};

// Throws std::invalid_argument naming the field and value when the material is not
// physical (E <= 0, nu >= 0.5, nu <= -1, T < 0, rho <= 0, or not finite).
void validate(const Material& material);

// Eq. 2.14.
LameParameters lame_parameters(const Material& material);

// sqrt((lambda + 2 mu) / rho): the dilatational (P) wave speed.
Real dilatational_wave_speed(const Material& material);

}  // namespace sphcut
