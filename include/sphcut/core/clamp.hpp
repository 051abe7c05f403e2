#pragma once
// Clamps (docs/shapes.md): material particles whose displacement is prescribed over time,
// a constant, an affine field or a rigid motion between keyframes. Clamped particles keep
// their state and their energy cells (so cuts through and next to a clamp work as
// elsewhere); the step integrates only the other particles and sets the clamped ones to the
// prescribed motion before each force evaluation. The force the tissue exerts on a clamp is
// the sum over its particles of m (K w + c), the force the operator and gravity put on them,
// which the clamp takes up (the clamped particles' own inertia left out: m a_prescribed,
// zero for a clamp at rest and for motions linear in time).
#include <string>
#include <vector>

#include "sphcut/core/boundary.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// An affine displacement at a time.
struct AffineKeyframe {
  Real time = 0;
  AffineField field;
};

// A rigid placement at a time: x = R (xi - pivot) + pivot + translation, R the rotation by
// |rotation_vector| radians about its direction.
struct RigidKeyframe {
  Real time = 0;
  Vec3 translation = Vec3::Zero();
  Vec3 rotation_vector = Vec3::Zero();
};

enum class MotionKind : std::uint8_t { Affine, Rigid };

// Displacement over time: before the first keyframe the first holds, after the last the
// last; between two the affine fields are interpolated linearly, rigid placements by linear
// translation and slerp of the rotation (constant angular velocity). A constant clamp is one
// affine keyframe with a zero gradient.
struct PrescribedMotion {
  MotionKind kind = MotionKind::Affine;
  std::vector<AffineKeyframe> affine{AffineKeyframe{}};  // kind == Affine
  std::vector<RigidKeyframe> rigid;                      // kind == Rigid
  Vec3 pivot = Vec3::Zero();                             // kind == Rigid

  Vec3 displacement(const Vec3& xi, Real t) const;
  Vec3 velocity(const Vec3& xi, Real t) const;
};

// Throws std::invalid_argument naming `field` for no keyframes, times that do not increase,
// or values that are not finite.
void validate(const PrescribedMotion& motion, const std::string& field);

struct Clamp {
  std::string name;
  std::vector<Index> particles;  // material particles, increasing
  PrescribedMotion motion;
  // (particles) added to the motion's displacement of each particle; empty: none. An
  // instrument holding particles where it found them (a grasper, a probe) uses it.
  std::vector<Vec3> offset;
};

// What the clamped step keeps between steps.
struct ClampWorkspace {
  std::vector<Index> active;  // particles with state that no clamp holds
  // Implicit integrators: (particles) 1 where a clamp holds a particle with state, and the
  // operator rows (indices into op.rows) of those particles.
  std::vector<std::uint8_t> held;
  std::vector<Index> held_rows;
  bool valid = false;  // rebuilt after every topology change
};

// d and u of every clamped particle with state set to the motion at time t.
void apply_clamps(const Model& model, const std::vector<Clamp>& clamps, Real t, State& state);

// One step with the clamps: as step(), over the free particles only, the clamped ones set
// to their motion at t (for a(t)) and at t + dt (for the force evaluation of the step).
// An implicit integrator eliminates the clamped rows (implicit_step_with_clamps).
void step_with_clamps(const Model& model, const std::vector<Clamp>& clamps, State& state, Real dt,
                      const IntegratorSettings& settings, ClampWorkspace& workspace);

// The force the tissue exerts on the clamp now: sum over its particles with state of
// m a, a = K w + c as the last force evaluation left it in state.acceleration.
Vec3 clamp_reaction(const Model& model, const Clamp& clamp, const State& state);

}  // namespace sphcut
