#include "sphcut/core/clamp.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <stdexcept>

#include "sphcut/core/implicit_integrator.hpp"
#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

// The segment of keyframes around t and the fraction s in [0, 1] along it; a = b outside.
template <class K>
void segment(const std::vector<K>& keys, Real t, std::size_t& a, std::size_t& b, Real& s,
             Real& span) {
  if (t <= keys.front().time) {
    a = b = 0;
  } else if (t >= keys.back().time) {
    a = b = keys.size() - 1;
  } else {
    b = 1;
    while (keys[b].time < t) ++b;
    a = b - 1;
  }
  span = keys[b].time - keys[a].time;
  s = a == b ? 0 : (t - keys[a].time) / span;
}

Eigen::Quaternion<Real> rotation_of(const Vec3& v) {
  const Real angle = v.norm();
  if (angle == 0) return Eigen::Quaternion<Real>::Identity();
  return Eigen::Quaternion<Real>(Eigen::AngleAxis<Real>(angle, v / angle));
}

}  // namespace

Vec3 PrescribedMotion::displacement(const Vec3& xi, Real t) const {
  std::size_t a = 0, b = 0;
  Real s = 0, span = 0;
  if (kind == MotionKind::Affine) {
    segment(affine, t, a, b, s, span);
    return (1 - s) * affine[a].field.at(xi) + s * affine[b].field.at(xi);
  }
  segment(rigid, t, a, b, s, span);
  const Eigen::Quaternion<Real> q =
      rotation_of(rigid[a].rotation_vector).slerp(s, rotation_of(rigid[b].rotation_vector));
  const Vec3 translation = (1 - s) * rigid[a].translation + s * rigid[b].translation;
  return q * (xi - pivot) + pivot + translation - xi;
}

Vec3 PrescribedMotion::velocity(const Vec3& xi, Real t) const {
  std::size_t a = 0, b = 0;
  Real s = 0, span = 0;
  if (kind == MotionKind::Affine) {
    segment(affine, t, a, b, s, span);
    if (a == b) return Vec3::Zero();
    return (affine[b].field.at(xi) - affine[a].field.at(xi)) / span;
  }
  segment(rigid, t, a, b, s, span);
  if (a == b) return Vec3::Zero();
  const Eigen::Quaternion<Real> qa = rotation_of(rigid[a].rotation_vector);
  const Eigen::Quaternion<Real> qb = rotation_of(rigid[b].rotation_vector);
  const Eigen::Quaternion<Real> q = qa.slerp(s, qb);
  // Slerp turns at a constant rate about the axis of qa^-1 qb (in qa's frame).
  const Eigen::AngleAxis<Real> relative((qa.conjugate() * qb).normalized());
  Real angle = relative.angle();
  Vec3 axis = relative.axis();
  if (angle > 3.14159265358979323846) {  // slerp takes the short way
    angle = 2 * 3.14159265358979323846 - angle;
    axis = -axis;
  }
  const Vec3 omega = qa * (axis * (angle / span));
  return omega.cross(q * (xi - pivot)) + (rigid[b].translation - rigid[a].translation) / span;
}

void validate(const PrescribedMotion& m, const std::string& field) {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(field + ": " + what); };
  auto check_times = [&](const auto& keys) {
    if (keys.empty()) fail("needs at least one keyframe");
    for (std::size_t k = 0; k < keys.size(); ++k) {
      if (!std::isfinite(keys[k].time))
        fail("keyframe " + std::to_string(k) + " time is not finite");
      if (k > 0 && !(keys[k].time > keys[k - 1].time))
        fail("keyframe " + std::to_string(k) + " time does not increase");
    }
  };
  if (m.kind == MotionKind::Affine) {
    check_times(m.affine);
    for (std::size_t k = 0; k < m.affine.size(); ++k)
      if (!m.affine[k].field.gradient.allFinite() || !m.affine[k].field.offset.allFinite())
        fail("keyframe " + std::to_string(k) + " is not finite");
  } else {
    check_times(m.rigid);
    if (!m.pivot.allFinite()) fail("pivot is not finite");
    for (std::size_t k = 0; k < m.rigid.size(); ++k)
      if (!m.rigid[k].translation.allFinite() || !m.rigid[k].rotation_vector.allFinite())
        fail("keyframe " + std::to_string(k) + " is not finite");
  }
}

void apply_clamps(const Model& model, const std::vector<Clamp>& clamps, Real t, State& state) {
  for (const Clamp& c : clamps)
    for (std::size_t k = 0; k < c.particles.size(); ++k) {
      const Index p = c.particles[k];
      if (!has_state(model.kind[p])) continue;  // converted by a cut
      const Vec3& xi = model.reference_position[p];
      state.displacement[p] = c.motion.displacement(xi, t);
      if (!c.offset.empty()) state.displacement[p] += c.offset[k];
      state.velocity[p] = c.motion.velocity(xi, t);
      // The integrator's scratch copies: the force evaluation of a step reads the predicted
      // velocity (Beeman) and the extrapolated start-up reads both.
      state.scratch_velocity[p] = state.velocity[p];
      state.scratch_displacement[p] = state.displacement[p];
    }
}

void step_with_clamps(const Model& model, const std::vector<Clamp>& clamps, State& state, Real dt,
                      const IntegratorSettings& settings, ClampWorkspace& ws) {
  if (!state.acceleration_valid || !ws.valid) {
    std::vector<std::uint8_t> held(model.kind.size(), 0);
    for (const Clamp& c : clamps)
      for (Index p : c.particles) held[static_cast<std::size_t>(p)] = 1;
    ws.active.clear();
    ws.held_rows.clear();
    for (Index r = 0; r < model.op.row_count(); ++r) {
      const Index p = model.op.rows[r];
      if (!held[static_cast<std::size_t>(p)])
        ws.active.push_back(p);
      else
        ws.held_rows.push_back(r);
    }
    // Only particles with state (rows): a clamped particle converted by a cut is not held.
    ws.held.assign(held.size(), 0);
    for (Index r : ws.held_rows) ws.held[static_cast<std::size_t>(model.op.rows[r])] = 1;
    ws.valid = true;
  }
  if (is_implicit(settings.kind)) {
    implicit_step_with_clamps(model, clamps, ws, state, dt, settings);
    return;
  }
  std::vector<Vec3>& work = state.work;
  const AccelerationFunction acceleration =
      [&model, &work](const std::vector<Vec3>& d, const std::vector<Vec3>& u,
                      std::vector<Vec3>& a) { evaluate_acceleration(model, d, u, work, a); };
  if (!state.acceleration_valid) {
    apply_clamps(model, clamps, state.time, state);
    acceleration(state.displacement, state.velocity, state.acceleration);
    state.acceleration_valid = true;
  }
  apply_clamps(model, clamps, state.time + dt, state);
  integrate_step(acceleration, ws.active, state, dt, settings);
}

Vec3 clamp_reaction(const Model& model, const Clamp& clamp, const State& state) {
  Vec3 sum = Vec3::Zero();
  for (Index p : clamp.particles)
    if (has_state(model.kind[p])) sum += state.acceleration[p];
  return model.particle_mass * sum;
}

}  // namespace sphcut
