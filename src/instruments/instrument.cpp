#include "sphcut/instruments/instrument.hpp"

#include <algorithm>
#include <stdexcept>

#include "sphcut/core/model.hpp"
#include "sphcut/instruments/contact_grid.hpp"

namespace sphcut {
namespace {

Vec3 closest_on_segment(const Vec3& a, const Vec3& b, const Vec3& x) {
  const Vec3 ab = b - a;
  const Real length2 = ab.squaredNorm();
  const Real s = length2 > 0 ? std::clamp((x - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
  return a + s * ab;
}

void check(const Capsule& c, const InstrumentPath& path) {
  if (!c.a.allFinite() || !c.b.allFinite() || !(c.radius > 0))
    throw std::invalid_argument("instrument: the capsule needs finite ends and a radius > 0");
  validate(path, "instrument.path");
  if (path.kind != MotionKind::Affine)
    throw std::invalid_argument("instrument.path: keyframes of a translation (affine offsets)");
  for (const AffineKeyframe& k : path.affine)
    if (!k.field.gradient.isZero())
      throw std::invalid_argument("instrument.path: a translation has zero gradients");
}

}  // namespace

Vec3 translation_at(const InstrumentPath& path, Real t) {
  return path.displacement(Vec3::Zero(), t);
}

BluntProbe::BluntProbe(const Capsule& shape, InstrumentPath path) : shape_(shape) {
  check(shape, path);
  held_.name = "probe";
  held_.motion = std::move(path);
}

Vec3 BluntProbe::axis_point(const Vec3& x, Real t) const {
  const Vec3 move = translation_at(held_.motion, t);
  return closest_on_segment(shape_.a + move, shape_.b + move, x);
}

void BluntProbe::take_up(const Model& model, const State& state, Index p, const Vec3& move) {
  if (std::binary_search(held_.particles.begin(), held_.particles.end(), p)) return;
  // Where the particle would be without the probe (first order over the step).
  const Vec3 x = model.reference_position[p] + state.displacement[p];
  const Vec3 c = closest_on_segment(shape_.a + move, shape_.b + move, x);
  const Real distance = (x - c).norm();
  if (distance >= shape_.radius) return;
  indentation_ = std::max(indentation_, shape_.radius - distance);
  const Vec3 n = distance > 0 ? Vec3((x - c) / distance) : Vec3::UnitZ();
  const Vec3 surface = c + shape_.radius * n;
  const auto at = std::lower_bound(held_.particles.begin(), held_.particles.end(), p);
  const std::size_t k = static_cast<std::size_t>(at - held_.particles.begin());
  held_.particles.insert(at, p);
  held_.offset.insert(held_.offset.begin() + static_cast<std::ptrdiff_t>(k),
                      surface - model.reference_position[p] - move);
  changed_ = true;
}

void BluntProbe::update(const Model& model, const State& state, Real t_next) {
  changed_ = false;
  indentation_ = 0;
  const Vec3 move = translation_at(held_.motion, t_next);
  for (Index p : model.op.rows) take_up(model, state, p, move);
}

void BluntProbe::update(const Model& model, const State& state, Real t_next,
                        const ContactGrid& grid) {
  changed_ = false;
  indentation_ = 0;
  const Vec3 move = translation_at(held_.motion, t_next);
  // The capsule's bounding box, a little grown: a position the brute force finds inside
  // (distance < radius, computed from the same values) lies within it.
  const Vec3 a = shape_.a + move, b = shape_.b + move;
  const Vec3 margin = Vec3::Constant(shape_.radius * (1 + 1e-9) + 1e-12);
  grid.candidates(a.cwiseMin(b) - margin, a.cwiseMax(b) + margin, candidates_);
  // In increasing index order, as the brute force takes them up.
  for (Index p : candidates_) take_up(model, state, p, move);
}

void BluntProbe::after_step(const Model& model, const State& state) {
  std::vector<Index> particles;
  std::vector<Vec3> offset;
  for (std::size_t k = 0; k < held_.particles.size(); ++k) {
    const Index p = held_.particles[k];
    if (!has_state(model.kind[p])) continue;
    const Vec3 x = model.reference_position[p] + state.displacement[p];
    const Vec3 outward = x - axis_point(x, state.time);
    // The tissue pulls the particle off the probe: no adhesion, let it go.
    if (state.acceleration[p].dot(outward) > 0) continue;
    particles.push_back(p);
    offset.push_back(held_.offset[k]);
  }
  if (particles.size() != held_.particles.size()) changed_ = true;
  held_.particles = std::move(particles);
  held_.offset = std::move(offset);
}

void BluntProbe::reshape(const Capsule& shape) {
  if (!shape.a.allFinite() || !shape.b.allFinite() || !(shape.radius > 0))
    throw std::invalid_argument("instrument: the capsule needs finite ends and a radius > 0");
  shape_ = shape;
}

void BluntProbe::set_path(InstrumentPath path) {
  check(shape_, path);
  held_.motion = std::move(path);
}

void Grasper::set_path(InstrumentPath path) {
  check(jaws_, path);
  held_.motion = std::move(path);
}

void BluntProbe::release() {
  changed_ = changed_ || !held_.particles.empty();
  held_.particles.clear();
  held_.offset.clear();
}

InstrumentProgress BluntProbe::progress() const {
  InstrumentProgress p;
  p.particles = held_.particles;
  p.offset = held_.offset;
  p.shape = shape_;
  p.indentation = indentation_;
  p.changed = changed_;
  return p;
}

namespace {
void check_held(const InstrumentProgress& p, const char* who, bool increasing) {
  if (p.offset.size() != p.particles.size() ||
      (increasing &&
       (!std::is_sorted(p.particles.begin(), p.particles.end()) ||
        std::adjacent_find(p.particles.begin(), p.particles.end()) != p.particles.end())))
    throw std::invalid_argument(std::string(who) + ": restored held particles must be " +
                                (increasing ? "increasing, " : "") + "one offset each");
}
}  // namespace

void BluntProbe::restore(const InstrumentProgress& p) {
  check_held(p, "probe", true);
  reshape(p.shape);
  held_.particles = p.particles;
  held_.offset = p.offset;
  indentation_ = p.indentation;
  changed_ = p.changed;
}

InstrumentProgress Grasper::progress() const {
  InstrumentProgress p;
  p.particles = held_.particles;
  p.offset = held_.offset;
  p.shape = jaws_;
  p.changed = changed_;
  p.closed = closed_;
  p.opened = opened_;
  return p;
}

void Grasper::restore(const InstrumentProgress& p) {
  check_held(p, "grasper", false);
  held_.particles = p.particles;
  held_.offset = p.offset;
  changed_ = p.changed;
  closed_ = p.closed;
  opened_ = p.opened;
}

Vec3 BluntProbe::reaction(const Model& model, const State& state) const {
  return clamp_reaction(model, held_, state);
}

Grasper::Grasper(const Capsule& jaws, InstrumentPath path, Real close_time, Real open_time)
    : jaws_(jaws), close_time_(close_time), open_time_(open_time) {
  check(jaws, path);
  if (!(open_time > close_time)) throw std::invalid_argument("grasper: opens before it closes");
  held_.name = "grasper";
  held_.motion = std::move(path);
}

void Grasper::update(const Model& model, const State& state, Real t_next) {
  changed_ = false;
  if (!closed_ && t_next >= close_time_) {
    closed_ = changed_ = true;
    const Vec3 move = translation_at(held_.motion, state.time);
    for (Index p : model.op.rows) {
      const Vec3 x = model.reference_position[p] + state.displacement[p];
      if ((x - closest_on_segment(jaws_.a + move, jaws_.b + move, x)).norm() > jaws_.radius)
        continue;
      held_.particles.push_back(p);
      held_.offset.push_back(state.displacement[p] - move);
    }
  }
  if (closed_ && !opened_ && t_next >= open_time_) {
    opened_ = changed_ = true;
    held_.particles.clear();
    held_.offset.clear();
  }
}

Vec3 Grasper::reaction(const Model& model, const State& state) const {
  return clamp_reaction(model, held_, state);
}

}  // namespace sphcut
