#include "sphcut/instruments/penetrating_scalpel.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

[[noreturn]] void reject(const std::string& field, Real value, const char* requirement) {
  std::ostringstream m;
  m << "penetration." << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(m.str());
}

// The contact's path: the tip's translation since the first keyframe, interpolated
// linearly between the keyframes as pose_at interpolates the tip.
InstrumentPath tip_translation(const ScalpelPath& path) {
  if (path.keyframes.empty())
    throw std::invalid_argument("scalpel.path: needs at least 1 keyframe");
  InstrumentPath p;
  p.affine.clear();
  for (const ScalpelKeyframe& k : path.keyframes) {
    AffineKeyframe key;
    key.time = k.time;
    key.field.offset = k.tip - path.keyframes.front().tip;
    p.affine.push_back(key);
  }
  return p;
}

Real push_radius(const PenetrationSettings& s, const Model& model) {
  return s.push_radius > 0 ? s.push_radius : 0.5 * model.lattice.body.spacing;
}

}  // namespace

void validate(const PenetrationSettings& s) {
  if (!s.cutting_direction.allFinite() || s.cutting_direction.squaredNorm() == 0)
    throw std::invalid_argument(
        "penetration.cutting_direction: must be a finite, non-zero direction");
  if (!std::isfinite(s.force_threshold) || !(s.force_threshold > 0))
    reject("force_threshold", s.force_threshold, "must be > 0");
  if (!std::isfinite(s.max_angle_degrees) || !(s.max_angle_degrees > 0) ||
      !(s.max_angle_degrees < 90))
    reject("max_angle_degrees", s.max_angle_degrees, "must lie in (0, 90)");
  if (!std::isfinite(s.push_radius) || s.push_radius < 0)
    reject("push_radius", s.push_radius, "must be >= 0 (0: half the spacing)");
}

Vec3 cutting_direction_at(const PenetrationSettings& s, const BladePose& pose) {
  const Vec3 d = s.cutting_direction.normalized();
  const Vec3 across = d - d.dot(pose.edge) * pose.edge;
  // Within 1e-6 rad of the edge the direction would come from round-off.
  if (across.norm() < 1e-6)
    throw std::invalid_argument(
        "penetration.cutting_direction: is parallel to the blade's edge (it must point "
        "across the edge, the way the sharp side faces)");
  return across.normalized();
}

Real force_against_edge(const PenetrationSettings& s, const BladePose& pose, const Vec3& reaction) {
  return -reaction.dot(cutting_direction_at(s, pose));
}

bool moves_edge_first(const PenetrationSettings& s, const Blade& blade, const BladePose& from,
                      const BladePose& to) {
  const Vec3 motion = edge_point(to, 0.5 * blade.length) - edge_point(from, 0.5 * blade.length);
  const Real length = motion.norm();
  if (!(length > 0)) return false;
  const Real cos_max = std::cos(s.max_angle_degrees * std::numbers::pi / 180);
  return motion.dot(cutting_direction_at(s, to)) >= cos_max * length;
}

PenetratingScalpel::PenetratingScalpel(const Model& model, const PenetrationSettings& settings,
                                       const ScalpelPath& path, const Blade& blade)
    : settings_((validate(settings), settings)),
      path_((validate(path, blade), path)),
      blade_(blade),
      contact_(Capsule{path.keyframes.front().tip,
                       path.keyframes.front().tip +
                           blade.length * pose_at(path, path.keyframes.front().time).edge,
                       push_radius(settings, model)},
               tip_translation(path)),
      previous_(pose_at(path, path.keyframes.front().time)) {
  // Every keyframe's edge must admit a cutting direction.
  for (const ScalpelKeyframe& k : path.keyframes)
    cutting_direction_at(settings_, BladePose{k.tip, k.edge.normalized()});
}

void PenetratingScalpel::before_step(const Model& model, const State& state, Real t_next,
                                     const ContactGrid* grid) {
  changed_ = false;
  if (cutting_) return;
  const Vec3 a = path_.keyframes.front().tip;
  contact_.reshape(
      Capsule{a, a + blade_.length * pose_at(path_, t_next).edge, push_radius(settings_, model)});
  if (grid)
    contact_.update(model, state, t_next, *grid);
  else
    contact_.update(model, state, t_next);
  // A blade that approaches the tissue meets it at a depth of about its motion per step;
  // particles found deeper than half the push radius were inside already (a cut went
  // through them, or the path starts inside): they are not snapped onto the edge.
  if (contact_.indentation() > 0.5 * push_radius(settings_, model)) contact_.release();
  changed_ = contact_.changed();
  pushed_ = pushed_ || !contact_.held().particles.empty();
}

bool PenetratingScalpel::after_step(Model& model, State& state, CuttingSession& session) {
  contact_.after_step(model, state);
  changed_ = changed_ || contact_.changed();
  const BladePose pose = pose_at(path_, state.time);
  const bool edge_first = moves_edge_first(settings_, blade_, previous_, pose);
  previous_ = pose;
  const Vec3 force = reaction(model, state);
  peak_force_ = std::max(peak_force_, force.norm());
  // The tissue pressed against the sharp edge, not the force on the blade's flat.
  const bool pressed_through =
      force_against_edge(settings_, pose, force) > settings_.force_threshold;
  bool edited = false;
  if (session.blade_in_body() || edge_first || pressed_through) {
    if (!contact_.held().particles.empty()) {
      contact_.release();
      changed_ = true;
    }
    edited = session.move_to(model, state, pose);
  }
  cutting_ = session.blade_in_body();
  return edited;
}

PenetratingScalpelProgress PenetratingScalpel::progress() const {
  return {contact_.progress(), previous_, cutting_, changed_, pushed_, peak_force_};
}

void PenetratingScalpel::restore(const PenetratingScalpelProgress& p) {
  contact_.restore(p.contact);
  previous_ = p.previous;
  cutting_ = p.cutting;
  changed_ = p.changed;
  pushed_ = p.pushed;
  peak_force_ = p.peak_force;
}

Vec3 PenetratingScalpel::reaction(const Model& model, const State& state) const {
  return contact_.reaction(model, state);
}

}  // namespace sphcut
