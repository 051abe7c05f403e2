#pragma once
// Implicit integration with the nonlinear material models (issue 11, docs/nonlinear.md
// "Implicit integration"). Both schemes of implicit_integrator.hpp, written in residual
// form on the step's unknown x (backward Euler: x = u1 - u0; Newmark: x = a1 - a0):
//   backward Euler: d1 = d0 + dt (u0 + x), u1 = u0 + x,
//                   r(x) = x - dt a(d1, u1),                   J = I - dt^2 K,
//                   K = K_d + K_u / dt;
//   Newmark:        d1 = d0 + dt u0 + dt^2/4 (2 a0 + x), u1 = u0 + dt/2 (2 a0 + x),
//                   r(x) = a0 + x - a(d1, u1),                 J = I - dt^2/4 K,
//                   K = K_d + 2 K_u / dt,
// K_d = da/dd and K_u = da/du the tangent stiffness and damping (nonlinear_tangent), each
// linear system J delta = -r solved by the Krylov solver of krylov_solver.hpp:
//   corotational: the rotations R_c of the polar decompositions at the start of the step
//     are held fixed, which makes the force affine, a_R(d, u) = K_R (d + T u) + c_R with
//     K_R the rotated stiffness (blocks of R C R^T) and c_R = a(d0, u0) - K_R (d0 + T u0):
//     one linear solve per step, as corotational FEM codes do (the linear path's system
//     with K_R in place of K);
//   Neo-Hookean: Newton's method on the true force, the analytic tangent at each iterate,
//     until |r| <= tolerance |r(0)| (r(0) is the linear path's right-hand side) or |r| is at
//     round-off (1e-12 of the unit-strain acceleration E / (rho dx) per row, times dt for
//     backward Euler); no solve at all when r(0) is.
// Clamps are eliminated as in the linear path (their rows' d and u of t + dt enter as
// Dirichlet values). Deterministic: the tangent's rows are each summed by one thread in a
// fixed order, and the solver is deterministic.
#include <vector>

#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Clamp;
struct ClampWorkspace;
struct Model;
struct State;

struct NewtonSettings {
  // Stop when |r(x)| <= tolerance |r(0)| (Euclidean over the free rows). 1e-6: the
  // step's change is then known to six digits, well below the time-discretisation error
  // of a step at dt far above the explicit limit.
  Real tolerance = 1e-6;
  int max_iterations = 12;
  // Corotational: Newton's method on the true force (the fixed-rotation tangent of each
  // iterate, R's own derivative left out) instead of the one fixed-rotation solve per step.
  // Not reachable from a scene (the default, false, is what step() uses).
  bool corotational_newton = false;
};

// What the Newton iteration of one step did (corotational: always one linear solve).
struct NewtonReport {
  int iterations = 0;         // linear solves (tangent systems) of the step
  int krylov_iterations = 0;  // summed over them
  Real residual = 0;          // |r| / |r(0)| at the end (0 when r(0) = 0)
  bool converged = true;      // Newton and every Krylov solve
};

// The tangent K = da/dd + rate_weight da/du of the nonlinear force at (d, u), on the
// pattern of model.op (the variational operator's, which holds every pair of particles
// sharing an energy cell), constant zero. With `fixed_rotation` (corotational only) the
// elastic part is that of the rotations of d held fixed, R C R^T; otherwise the analytic
// d^2 psi / dF^2 (Neo-Hookean; for the corotational model without fixed rotation the
// fixed-rotation tangent is returned too). The damping part is the rotated Kelvin-Voigt
// tensor T R C R^T, its dependence on R through d left out. At d = 0 it is the linear
// variational operator (1 + rate_weight T) K to round-off.
CompiledOperator nonlinear_tangent(const Model& model, const std::vector<Vec3>& displacement,
                                   Real rate_weight);

// One implicit step with a nonlinear material (settings.kind implicit; the model not
// Linear); state.solve gets the Krylov iterations summed over the step and whether all
// converged. `clamps` and `workspace` may be null (no clamps; both or neither).
NewtonReport implicit_nonlinear_step(const Model& model, const std::vector<Clamp>* clamps,
                                     const ClampWorkspace* workspace, State& state, Real dt,
                                     const IntegratorSettings& settings,
                                     const NewtonSettings& newton = {});

}  // namespace sphcut
