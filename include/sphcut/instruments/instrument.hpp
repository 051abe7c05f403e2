#pragma once
// Instruments beyond the scalpel (thesis 7.3, docs/shapes.md): a blunt probe that pushes
// tissue by contact and a grasper that holds the particles it closes on and drags them. Both
// hold particles as a Clamp (core/clamp.hpp) that moves with the instrument, so the force the
// tissue exerts on an instrument is the clamp's reaction: the sum over the particles it holds
// of m (K w + c). Usage per step:
//   instrument.update(model, state, t + dt);        // contacts at the end of the step
//   step_with_clamps(model, {instrument.held()}, state, dt, settings, workspace);
//   instrument.after_step(model, state);            // releases; reaction()
// with workspace.valid = false whenever changed() says the held set changed.
#include <vector>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/types.hpp"

namespace sphcut {

struct Model;

// A capsule: the points within `radius` of the segment a-b (a == b: a sphere), at the
// instrument's rest placement; the instrument's path translates it.
struct Capsule {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();
  Real radius = 0;
};

// The translation of an instrument over time: affine keyframes whose offsets are the
// translation (their gradients must be zero).
using InstrumentPath = PrescribedMotion;
Vec3 translation_at(const InstrumentPath& path, Real t);

class ContactGrid;

// What an instrument carries from one step to the next (checkpoints store it): restored
// into an instrument built from the same scene, it continues bit for bit as the original.
struct InstrumentProgress {
  std::vector<Index> particles;  // held, increasing
  std::vector<Vec3> offset;      // (particles) Clamp::offset
  Capsule shape;                 // a probe's capsule at rest placement (reshape)
  Real indentation = 0;          // a probe's last indentation()
  bool changed = false;
  bool closed = false, opened = false;  // a grasper's jaws
};

// (Called BluntProbe because the scene's recorded point, io/scene.hpp, is sphcut::Probe.)
// Blunt contact that sticks (no sliding) but does not adhere: a particle whose current position
// enters the capsule is put on its surface and then moves with the probe; it is released when the
// tissue pulls it away from the probe (its reaction points out of the probe).
class BluntProbe {
 public:
  BluntProbe(const Capsule& shape, InstrumentPath path);
  // The contact search: every particle with state against the capsule (brute force), or,
  // with `grid` (built from the same model and state), only the grid's candidates near the
  // capsule; both find the same contacts, bit for bit.
  void update(const Model& model, const State& state, Real t_next);
  void update(const Model& model, const State& state, Real t_next, const ContactGrid& grid);
  void after_step(const Model& model, const State& state);
  const Clamp& held() const { return held_; }
  bool changed() const { return changed_; }
  Vec3 reaction(const Model& model, const State& state) const;
  // Deepest penetration of the undisturbed tissue found at the last update (0 out of contact).
  Real indentation() const { return indentation_; }
  // The capsule at rest placement from now on (the held particles keep their offsets): an
  // instrument whose shape turns (a scalpel's edge) sets it before each update.
  void reshape(const Capsule& shape);
  // Lets go of every held particle.
  void release();
  // Moves along `path` from now on (a haptic device sets it each step); the held particles
  // keep their offsets, so a path continuous with the old one moves them smoothly.
  void set_path(InstrumentPath path);
  InstrumentProgress progress() const;
  // Throws std::invalid_argument when the progress does not fit (sizes, order).
  void restore(const InstrumentProgress& progress);

 private:
  Capsule shape_;
  Clamp held_;
  bool changed_ = false;
  Real indentation_ = 0;
  std::vector<Index> candidates_;  // scratch of update(..., grid)
  // Nearest point of the capsule's axis to x at time t, and the outward normal there.
  Vec3 axis_point(const Vec3& x, Real t) const;
  // Takes up particle p if it lies in the capsule translated by `move` (the test of both
  // searches).
  void take_up(const Model& model, const State& state, Index p, const Vec3& move);
};

// Closes at `close_time` on the particles with state whose current position lies within the
// capsule then, and from then on moves them with its path (their displacement at closing
// plus the path's translation since). Holds them until open_time.
class Grasper {
 public:
  Grasper(const Capsule& jaws, InstrumentPath path, Real close_time, Real open_time);
  void update(const Model& model, const State& state, Real t_next);
  const Clamp& held() const { return held_; }
  bool changed() const { return changed_; }
  Vec3 reaction(const Model& model, const State& state) const;
  // As BluntProbe::set_path.
  void set_path(InstrumentPath path);
  bool closed() const { return closed_ && !opened_; }
  InstrumentProgress progress() const;
  void restore(const InstrumentProgress& progress);

 private:
  Capsule jaws_;
  Real close_time_, open_time_;
  Clamp held_;
  bool closed_ = false, opened_ = false, changed_ = false;
};

}  // namespace sphcut
