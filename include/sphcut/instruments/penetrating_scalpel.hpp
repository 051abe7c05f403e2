#pragma once
// A scalpel that pushes before it cuts (thesis 7.3, docs/shapes.md#scalpel-penetration):
// "movement orthogonal to the blade's cut surface should not cut particles apart, but
// rather push them in a direction". The blade has a cutting direction (the way its sharp
// edge faces, perpendicular to the edge). While the blade is not cutting, its edge is a
// blunt contact (a BluntProbe capsule around the edge) that pushes the tissue; it starts to
// cut (CuttingSession::move_to, as a plain scripted scalpel) when
//   - it moves edge-first: the mean motion of its edge lies within max_angle_degrees of the
//     cutting direction, or
//   - the force the tissue exerts on it exceeds force_threshold,
// and then cuts, as today, until it leaves the body. Usage per step:
//   scalpel.before_step(model, state, t + dt);   // contacts at the end of the step
//   step_with_clamps(model, {..., scalpel.held()}, state, dt, settings, workspace);
//   edited = scalpel.after_step(model, state, session);
// with workspace.valid = false whenever changed() says the held set changed.
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/cutting/scalpel.hpp"
#include "sphcut/instruments/instrument.hpp"

namespace sphcut {

struct PenetrationSettings {
  // The way the sharp edge faces, in world coordinates; at each pose its component along
  // the edge is removed (so it turns with an edge that turns about it). Non-zero and not
  // parallel to the edge.
  Vec3 cutting_direction = Vec3::Zero();
  // Force (the model's units: newtons in SI scenes) above which a pressing blade cuts; > 0.
  Real force_threshold = 0;
  // Largest angle between the edge's motion and the cutting direction that counts as
  // edge-first, in (0, 90).
  Real max_angle_degrees = 30;
  // Radius of the blunt contact around the edge while pushing; 0: half the spacing.
  Real push_radius = 0;
};

// Throws std::invalid_argument naming the field, e.g.
// "penetration.force_threshold = 0: must be > 0".
void validate(const PenetrationSettings& settings);

// The cutting direction at a pose: settings.cutting_direction without its component along
// pose.edge, normalised. Throws std::invalid_argument when it is parallel to the edge.
Vec3 cutting_direction_at(const PenetrationSettings& settings, const BladePose& pose);

// Whether the blade moving from `from` to `to` goes edge-first: the motion of the edge's
// midpoint lies within max_angle_degrees of the cutting direction at `to`. No motion is
// not edge-first.
bool moves_edge_first(const PenetrationSettings& settings, const Blade& blade,
                      const BladePose& from, const BladePose& to);

// The force component that presses the tissue against the sharp edge: minus the tissue's
// reaction on the blade along the cutting direction at `pose` (positive when the tissue
// pushes the blade back against its edge). This, not |reaction|, is compared with
// force_threshold: a large force on the blade's flat does not start a cut.
Real force_against_edge(const PenetrationSettings& settings, const BladePose& pose,
                        const Vec3& reaction);

// What a pressing scalpel carries between steps (checkpoints).
struct PenetratingScalpelProgress {
  InstrumentProgress contact;
  BladePose previous;
  bool cutting = false, changed = false, pushed = false;
  Real peak_force = 0;
};

class PenetratingScalpel {
 public:
  PenetratingScalpel(const Model& model, const PenetrationSettings& settings,
                     const ScalpelPath& path, const Blade& blade);
  // While not cutting: the edge at pose_at(t_next) takes up the particles that enter it
  // (searched in `grid` when given, built from the same model and state; the same contacts).
  void before_step(const Model& model, const State& state, Real t_next,
                   const ContactGrid* grid = nullptr);
  // The contact releases the particles the tissue pulls off; then the blade cuts (see the
  // file comment) or keeps pushing. Returns whether the model changed.
  bool after_step(Model& model, State& state, CuttingSession& session);
  // The particles the blade holds while pushing (empty while cutting).
  const Clamp& held() const { return contact_.held(); }
  bool changed() const { return changed_; }
  // The force the tissue exerts on the blade through the contact (zero while cutting).
  Vec3 reaction(const Model& model, const State& state) const;
  bool cutting() const { return cutting_; }
  // Whether the blade has been pushing (held particles) at some step.
  bool pushed() const { return pushed_; }
  // The largest |reaction| seen so far.
  Real peak_force() const { return peak_force_; }
  PenetratingScalpelProgress progress() const;
  void restore(const PenetratingScalpelProgress& progress);

 private:
  PenetrationSettings settings_;
  ScalpelPath path_;
  Blade blade_;
  BluntProbe contact_;
  BladePose previous_;
  bool cutting_ = false, changed_ = false, pushed_ = false;
  Real peak_force_ = 0;
};

}  // namespace sphcut
