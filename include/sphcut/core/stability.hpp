#pragma once
// Explicit stability limits (DESIGN.md section 2): kappa_max of -K by power iteration,
// then the largest dt for which every mode q'' + T k q' + k q = 0 with k in (0, kappa_max]
// stays bounded under the chosen integrator.
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

struct StabilityEstimate {
  Real kappa_max = 0;       // largest |eigenvalue| of the compiled operator
  Real dt_beeman = 0;       // largest stable dt for Beeman
  Real dt_euler_cromer = 0;  // largest stable dt for Euler-Cromer
  int iterations = 0;
  Real dt_limit(IntegratorKind kind) const {
    return kind == IntegratorKind::Beeman ? dt_beeman : dt_euler_cromer;
  }
};

// Power iteration on the compiled operator; deterministic start vector.
Real largest_operator_eigenvalue(const Model& model, int max_iterations = 2000,
                                 Real tolerance = 1e-7, int* iterations_used = nullptr);

// Largest dt for which the integrator is stable on all modes k in (0, kappa_max] of an
// oscillator with Kelvin-Voigt damping T k.
Real stable_time_step(IntegratorKind kind, Real kappa_max, Real relaxation_time);

StabilityEstimate estimate_stability(const Model& model);

}  // namespace sphcut
