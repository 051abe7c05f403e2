#pragma once
// Explicit stability limits (DESIGN.md section 2): kappa_max of -K by power iteration,
// then the largest dt for which every mode q'' + T k q' + k q = 0 with k in (0, kappa_max]
// stays bounded under the chosen integrator.
#include <limits>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

struct StabilityEstimate {
  Real kappa_max = 0;        // largest |eigenvalue| of the compiled operator
  Real dt_beeman = 0;        // largest stable dt for Beeman
  Real dt_euler_cromer = 0;  // largest stable dt for Euler-Cromer
  int iterations = 0;
  // Largest growth exponent of a mode of a probe body, relative to sqrt(kappa_max):
  // > 0 means a mode that grows at any dt (see boundary_growth_rate).
  Real growth_rate = 0;
  // Infinite for the implicit integrators (unconditionally stable on the variational
  // operator; a growing mode of a strong-form one is flagged by growth_rate instead).
  Real dt_limit(IntegratorKind kind) const {
    if (is_implicit(kind)) return std::numeric_limits<Real>::infinity();
    return kind == IntegratorKind::Beeman ? dt_beeman : dt_euler_cromer;
  }
};

// Power iteration on the compiled operator; deterministic start vector.
Real largest_operator_eigenvalue(const Model& model, int max_iterations = 2000,
                                 Real tolerance = 1e-7, int* iterations_used = nullptr);

// Largest dt for which the integrator is stable on all modes k in (0, kappa_max] of an
// oscillator with Kelvin-Voigt damping T k (infinite for the implicit integrators).
Real stable_time_step(IntegratorKind kind, Real kappa_max, Real relaxation_time);

// The strong-form operator with traction-free ghosts is not symmetric, and for thin
// bodies or high Poisson ratios its spectrum has eigenvalues with a positive real part
// (docs/physics.md). They are boundary modes, so a probe box with the model's material,
// kernel, rules and faces and at most 6 particles along each axis shows them: its dense
// spectrum is computed (about a second). Returns the largest growth exponent of its modes
// (Kelvin-Voigt damping included) over sqrt(max |eigenvalue|), or 0 without computing for
// the operators measured stable (variational; copy rule). Modes of long slender bodies
// can escape the probe (a 30x4x4 clamped bar at nu = 0.3 does); the run's runaway and
// energy checks stay the backstop.
Real boundary_growth_rate(const ModelSpec& spec);

StabilityEstimate estimate_stability(const Model& model);

}  // namespace sphcut
