#pragma once
// Time integration (thesis 2.2.1). Beeman: positions from a(t), a(t - dt); velocity
// predicted (Adams-Bashforth) for the damping term, then corrected with the third-order
// Adams-Moulton weights 5/12, 8/12, -1/12; one force evaluation per step. Euler-Cromer
// (Eqs. 2.21-2.22) at start-up and after topology changes.
#include <functional>

#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

enum class IntegratorKind : std::uint8_t { Beeman, EulerCromer };

enum class StartupKind : std::uint8_t {
  EulerCromer,  // thesis: one Euler-Cromer step builds the history (global order 2)
  // a(t - dt) extrapolated from one extra force evaluation, exact for the linear model:
  // keeps Beeman's third order from the first step.
  Extrapolated,
};

struct IntegratorSettings {
  IntegratorKind kind = IntegratorKind::Beeman;
  StartupKind startup = StartupKind::EulerCromer;
};

// acceleration(d, u, out): writes the acceleration of every simulated particle.
using AccelerationFunction =
    std::function<void(const std::vector<Vec3>& displacement, const std::vector<Vec3>& velocity,
                       std::vector<Vec3>& acceleration)>;

// One step of any system given by its acceleration, over the entries listed in `active`.
void integrate_step(const AccelerationFunction& acceleration, const std::vector<Index>& active,
                    State& state, Real dt, const IntegratorSettings& settings);

// a = K (d + T u) + c for the model (the compiled operator, Eqs. 2.16-2.18).
void evaluate_acceleration(const Model& model, const std::vector<Vec3>& displacement,
                           const std::vector<Vec3>& velocity, std::vector<Vec3>& work,
                           std::vector<Vec3>& acceleration);

// Advances the model by one step. Allocates nothing.
void step(const Model& model, State& state, Real dt, const IntegratorSettings& settings);

}  // namespace sphcut
