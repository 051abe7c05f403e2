#pragma once
// Linear viscoelastic material: generalised Hooke + Kelvin-Voigt (thesis Eqs. 2.13-2.14).
#include "sphcut/core/types.hpp"

namespace sphcut {

// The constitutive model (docs/nonlinear.md). Linear is the thesis's, on reference
// positions (not invariant under rotation); the others are written on the deformation
// gradient F of deformation_gradient.hpp and are invariant under rigid rotation.
enum class MaterialModel : std::uint8_t {
  Linear,        // Hooke + Kelvin-Voigt, the compiled operator (the default)
  Corotational,  // Hooke on the rotated strain R^T F - I, R from the polar decomposition
  NeoHookean,    // stable Neo-Hookean (Smith, de Goes, Kim 2018), without the log term
};

struct Material {
  Real youngs_modulus = 0.7;   // E
  Real poisson_ratio = 0.3;    // nu, in (-1, 0.5)
  Real relaxation_time = 0.2;  // T of the Kelvin-Voigt damping, >= 0
  Real density = 1.0;          // rho, > 0
  MaterialModel model = MaterialModel::Linear;
};

struct LameParameters {
  Real lambda;
  Real mu;
};

// Throws std::invalid_argument naming the field and value when the material is not
// physical (E <= 0, nu >= 0.5, nu <= -1, T < 0, rho <= 0, or not finite).
void validate(const Material& material);

// The scene-file name of the model: "linear", "corotational", "neo_hookean".
const char* material_model_name(MaterialModel model);

// Eq. 2.14.
LameParameters lame_parameters(const Material& material);

// sqrt((lambda + 2 mu) / rho): the dilatational (P) wave speed.
Real dilatational_wave_speed(const Material& material);

}  // namespace sphcut
