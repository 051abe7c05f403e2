// Clamps and instruments (docs/shapes.md, docs/python.md): regions that select particles,
// prescribed motions, the clamped step and its reaction forces, the blunt probe, the
// grasper and the scalpel that pushes before it cuts. Forces are (3,) float64 arrays.
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "bindings.hpp"
#include "sphcut/core/clamp.hpp"
#include "sphcut/instruments/instrument.hpp"
#include "sphcut/instruments/penetrating_scalpel.hpp"
#include "sphcut/shape/region.hpp"

namespace sphcut::python {
namespace {

py::array_t<Real> vec3_array(const Vec3& v) {
  py::array_t<Real> a(3);
  auto w = a.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < 3; ++i) w(i) = v[static_cast<Eigen::Index>(i)];
  return a;
}

py::array_t<Index> index_array(const std::vector<Index>& v) {
  py::array_t<Index> a(static_cast<py::ssize_t>(v.size()));
  auto w = a.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < static_cast<py::ssize_t>(v.size()); ++i)
    w(i) = v[static_cast<std::size_t>(i)];
  return a;
}

std::vector<Index> particle_list(const Model& model, const py::object& values) {
  const auto a = py::array_t<Index, py::array::c_style | py::array::forcecast>::ensure(values);
  if (!a || a.ndim() != 1)
    throw std::invalid_argument("particles: expected a 1-d array of indices");
  std::vector<Index> v(a.data(), a.data() + a.size());
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  for (Index p : v)
    if (p < 0 || p >= model.particle_count() || !has_state(model.kind[p]))
      throw std::invalid_argument("particles: " + std::to_string(p) +
                                  " is not a particle with state of this model");
  return v;
}

// A translation path from [(time, [x, y, z]), ...].
InstrumentPath path_of(const std::vector<std::pair<Real, Vec3>>& keyframes) {
  if (keyframes.empty())
    throw std::invalid_argument("path: needs at least 1 keyframe (time, translation)");
  InstrumentPath p;
  p.affine.clear();
  for (const auto& [t, x] : keyframes) {
    AffineKeyframe k;
    k.time = t;
    k.field.offset = x;
    p.affine.push_back(k);
  }
  validate(p, "path");
  return p;
}

void check_clamps(const Model& model, const std::vector<Clamp>& clamps) {
  for (const Clamp& c : clamps) {
    for (Index p : c.particles)
      if (p < 0 || p >= model.particle_count())
        throw std::invalid_argument("clamp " + c.name + ": particle " + std::to_string(p) +
                                    " is not a particle of this model");
    if (!c.offset.empty() && c.offset.size() != c.particles.size())
      throw std::invalid_argument("clamp " + c.name + ": offset has " +
                                  std::to_string(c.offset.size()) + " entries for " +
                                  std::to_string(c.particles.size()) + " particles");
  }
}

}  // namespace

void bind_instruments(py::module_& m) {
  py::class_<PrescribedMotion>(m, "PrescribedMotion", R"(A displacement over time (clamps).

Build one with PrescribedMotion.constant(offset), .affine(keyframes) or
.rigid(keyframes, pivot); between keyframes it is interpolated (affine fields linearly,
rigid placements by linear translation and slerp), held before the first and after the
last.)")
      .def(py::init<>(), "At rest: a zero displacement.")
      .def_static(
          "constant",
          [](const Vec3& offset) {
            PrescribedMotion p;
            p.affine.front().field.offset = offset;
            validate(p, "motion");
            return p;
          },
          py::arg("offset"), "A constant displacement [dx, dy, dz].")
      .def_static(
          "affine",
          [](const std::vector<std::tuple<Real, Mat3, Vec3>>& keyframes) {
            PrescribedMotion p;
            p.affine.clear();
            for (const auto& [t, g, o] : keyframes) p.affine.push_back({t, AffineField{g, o}});
            validate(p, "motion");
            return p;
          },
          py::arg("keyframes"),
          "Keyframes [(time, gradient 3x3, offset 3), ...]: d(xi, t) = G(t) xi + c(t).")
      .def_static(
          "rigid",
          [](const std::vector<std::tuple<Real, Vec3, Vec3>>& keyframes, const Vec3& pivot) {
            PrescribedMotion p;
            p.kind = MotionKind::Rigid;
            p.pivot = pivot;
            for (const auto& [t, x, r] : keyframes) p.rigid.push_back({t, x, r});
            validate(p, "motion");
            return p;
          },
          py::arg("keyframes"), py::arg("pivot") = Vec3::Zero(),
          "Keyframes [(time, translation, rotation vector in radians), ...] about `pivot`.")
      .def_static("translation", &path_of, py::arg("keyframes"),
                  "An instrument's path: keyframes [(time, [x, y, z]), ...] of a translation.")
      .def(
          "displacement",
          [](const PrescribedMotion& p, const Vec3& xi, Real t) {
            return vec3_array(p.displacement(xi, t));
          },
          py::arg("xi"), py::arg("t"), "The displacement of reference point xi at time t.")
      .def(
          "velocity",
          [](const PrescribedMotion& p, const Vec3& xi, Real t) {
            return vec3_array(p.velocity(xi, t));
          },
          py::arg("xi"), py::arg("t"), "The velocity of reference point xi at time t.");

  m.def(
      "particles_in_box",
      [](const Model& model, const Vec3& lo, const Vec3& hi) {
        const Region r = BoxRegion{lo, hi};
        validate(r, "box");
        return index_array(particles_in(r, model));
      },
      py::arg("model"), py::arg("min"), py::arg("max"),
      "Particles with state whose reference position lies in the box [min, max] (int32, the "
      "library's Index).");
  m.def(
      "particles_in_sphere",
      [](const Model& model, const Vec3& centre, Real radius) {
        const Region r = SphereRegion{centre, radius};
        validate(r, "sphere");
        return index_array(particles_in(r, model));
      },
      py::arg("model"), py::arg("centre"), py::arg("radius"),
      "Particles with state whose reference position lies in the ball (int32, the library's "
      "Index).");
  m.def(
      "particles_in_half_space",
      [](const Model& model, const Vec3& point, const Vec3& normal) {
        const Region r = HalfSpaceRegion{point, normal};
        validate(r, "half_space");
        return index_array(particles_in(r, model));
      },
      py::arg("model"), py::arg("point"), py::arg("normal"),
      "Particles with state behind the plane: (xi - point) . normal <= 0 (int32, the library's "
      "Index).");

  py::class_<Clamp>(m, "Clamp", R"(Particles held to a prescribed motion (docs/shapes.md).

Clamp(model, name, particles, motion): `particles` an array of particles with state (sorted
and deduplicated here). Step with step_with_clamps and read clamp_reaction.)")
      .def(py::init([](const Model& model, const std::string& name, const py::object& particles,
                       const PrescribedMotion& motion) {
             Clamp c;
             c.name = name;
             c.particles = particle_list(model, particles);
             c.motion = motion;
             return c;
           }),
           py::arg("model"), py::arg("name"), py::arg("particles"),
           py::arg("motion") = PrescribedMotion{},
           "Holds `particles` (particles with state of `model`) to `motion`.")
      .def_readwrite("name", &Clamp::name, "The clamp's name (clamps.csv columns).")
      .def_property_readonly(
          "particles", [](const Clamp& c) { return index_array(c.particles); },
          "The held particles, increasing (int32 copy).")
      .def_readwrite("motion", &Clamp::motion, "The prescribed motion (set it to move the clamp).");

  py::class_<ClampWorkspace>(m, "ClampWorkspace",
                             "What step_with_clamps keeps between steps; invalidate() after "
                             "changing which particles a clamp holds.")
      .def(py::init<>(), "An empty workspace.")
      .def(
          "invalidate", [](ClampWorkspace& w) { w.valid = false; },
          "Makes the next step rebuild the list of free particles.");

  m.def(
      "step_with_clamps",
      [](const Model& model, const std::vector<Clamp>& clamps, State& state, Real dt,
         const IntegratorSettings& settings, ClampWorkspace& workspace, std::int64_t count) {
        check_matches(model, state);
        check_clamps(model, clamps);
        require_dt(dt);
        require_count(count);
        py::gil_scoped_release release;
        for (std::int64_t i = 0; i < count; ++i)
          step_with_clamps(model, clamps, state, dt, settings, workspace);
      },
      py::arg("model"), py::arg("clamps"), py::arg("state"), py::arg("dt"),
      py::arg("integrator") = IntegratorSettings{}, py::arg("workspace"), py::arg("count") = 1,
      "Advances `count` steps with the clamped particles held to their motions (as "
      "`sphcut run` does for scene clamps; releases the GIL).");
  m.def(
      "clamp_reaction",
      [](const Model& model, const Clamp& clamp, const State& state) {
        check_matches(model, state);
        check_clamps(model, {clamp});
        return vec3_array(clamp_reaction(model, clamp, state));
      },
      py::arg("model"), py::arg("clamp"), py::arg("state"),
      "The force (3,) the tissue exerts on the clamp, from the last force evaluation.");

  py::class_<Capsule>(m, "Capsule", R"(The points within `radius` of the segment a-b.

Capsule(a, b, radius); Capsule.sphere(centre, radius) is a capsule with a == b.)")
      .def(py::init([](const Vec3& a, const Vec3& b, Real radius) {
             return Capsule{a, b, radius};
           }),
           py::arg("a"), py::arg("b"), py::arg("radius"),
           "The points within `radius` of the segment a-b.")
      .def_static(
          "sphere",
          [](const Vec3& c, Real radius) {
            return Capsule{c, c, radius};
          },
          py::arg("centre"), py::arg("radius"), "A ball: a capsule whose ends coincide.")
      .def_readwrite("a", &Capsule::a, "One end of the axis.")
      .def_readwrite("b", &Capsule::b, "The other end of the axis.")
      .def_readwrite("radius", &Capsule::radius, "The radius, > 0.");

  py::class_<BluntProbe>(m, "BluntProbe", R"(A blunt probe (sphere or capsule) that pushes tissue.

BluntProbe(shape, path): `shape` a Capsule at rest, `path` a PrescribedMotion.translation.
Per step: probe.update(model, state, t + dt); step_with_clamps(..., [..., probe.held], ...);
probe.after_step(model, state); invalidate the workspace when `changed`. reaction() is the
force the tissue exerts on it.)")
      .def(py::init<const Capsule&, InstrumentPath>(), py::arg("shape"), py::arg("path"),
           "A probe of `shape` (at rest) moving along `path` (PrescribedMotion.translation).")
      .def("update", py::overload_cast<const Model&, const State&, Real>(&BluntProbe::update),
           py::arg("model"), py::arg("state"), py::arg("t_next"),
           "Takes up the particles that enter the probe at t_next.")
      .def("after_step", &BluntProbe::after_step, py::arg("model"), py::arg("state"),
           "Lets go of the particles the tissue pulls off the probe.")
      .def_property_readonly(
          "held", &BluntProbe::held,
          "The held particles, as a Clamp (the instrument's own, kept up to date).")
      .def_property_readonly("changed", &BluntProbe::changed,
                             "Whether the held set changed in the last update/after_step.")
      .def_property_readonly("indentation", &BluntProbe::indentation,
                             "Deepest penetration of the undisturbed tissue at the last update.")
      .def("set_path", &BluntProbe::set_path, py::arg("path"),
           "Moves along a new path from now on (keep it continuous with the old one).")
      .def(
          "reaction",
          [](const BluntProbe& p, const Model& model, const State& state) {
            check_matches(model, state);
            return vec3_array(p.reaction(model, state));
          },
          py::arg("model"), py::arg("state"), "The force (3,) the tissue exerts on the probe.");

  py::class_<Grasper>(m, "Grasper", R"(Closes on the particles within its jaws and drags them.

Grasper(jaws, path, close_time, open_time=inf): per step grasper.update(model, state,
t + dt), then step_with_clamps with grasper.held.)")
      .def(py::init<const Capsule&, InstrumentPath, Real, Real>(), py::arg("jaws"), py::arg("path"),
           py::arg("close_time"), py::arg("open_time") = std::numeric_limits<Real>::infinity(),
           "Jaws of shape `jaws` moving along `path`, closing at close_time, opening at "
           "open_time.")
      .def("update", &Grasper::update, py::arg("model"), py::arg("state"), py::arg("t_next"),
           "Closes (or opens) when t_next reaches the close (open) time.")
      .def_property_readonly(
          "held", &Grasper::held,
          "The held particles, as a Clamp (the instrument's own, kept up to date).")
      .def_property_readonly("changed", &Grasper::changed,
                             "Whether the held set changed in the last update.")
      .def_property_readonly("closed", &Grasper::closed, "Whether the jaws hold now.")
      .def("set_path", &Grasper::set_path, py::arg("path"),
           "Moves along a new path from now on (keep it continuous with the old one).")
      .def(
          "reaction",
          [](const Grasper& g, const Model& model, const State& state) {
            check_matches(model, state);
            return vec3_array(g.reaction(model, state));
          },
          py::arg("model"), py::arg("state"), "The force (3,) the tissue exerts on the jaws.");

  py::class_<PenetrationSettings>(m, "PenetrationSettings",
                                  "A scalpel that pushes before it cuts (\"cutting.penetration\").")
      .def(py::init([](const Vec3& d, Real threshold, Real angle, Real radius) {
             PenetrationSettings s{d, threshold, angle, radius};
             validate(s);
             return s;
           }),
           py::arg("cutting_direction"), py::arg("force_threshold"),
           py::arg("max_angle_degrees") = 30.0, py::arg("push_radius") = 0.0,
           "Checked settings; ValueError names a bad field.")
      .def_readonly("cutting_direction", &PenetrationSettings::cutting_direction,
                    "The way the sharp edge faces.")
      .def_readonly("force_threshold", &PenetrationSettings::force_threshold,
                    "Force above which a pressing blade cuts.")
      .def_readonly("max_angle_degrees", &PenetrationSettings::max_angle_degrees,
                    "Largest angle between motion and cutting direction that is edge-first.")
      .def_readonly("push_radius", &PenetrationSettings::push_radius,
                    "Radius of the contact around the edge (0: half the spacing).");

  py::class_<PenetratingScalpel>(m, "PenetratingScalpel",
                                 R"(A scripted scalpel that pushes before it cuts.

PenetratingScalpel(model, settings, path, blade): per step scalpel.before_step(model, state,
t + dt); step_with_clamps(..., [..., scalpel.held], ...); scalpel.after_step(model, state,
session) (which cuts through the CuttingSession when the blade moves edge-first or the
force exceeds the threshold).)")
      .def(py::init<const Model&, const PenetrationSettings&, const ScalpelPath&, const Blade&>(),
           py::arg("model"), py::arg("settings"), py::arg("path"), py::arg("blade"),
           "A scripted scalpel (path, blade) that pushes before it cuts.")
      .def(
          "before_step",
          [](PenetratingScalpel& s, const Model& model, const State& state, Real t_next) {
            s.before_step(model, state, t_next);
          },
          py::arg("model"), py::arg("state"), py::arg("t_next"),
          "The pressing blade takes up the particles it meets.")
      .def("after_step", &PenetratingScalpel::after_step, py::arg("model"), py::arg("state"),
           py::arg("session"), "Releases, then cuts or keeps pushing; returns whether it cut.")
      .def_property_readonly("held", &PenetratingScalpel::held, "The pushed particles (Clamp).")
      .def_property_readonly("changed", &PenetratingScalpel::changed,
                             "Whether the held set changed in the last call.")
      .def_property_readonly("cutting", &PenetratingScalpel::cutting, "Whether it is cutting.")
      .def_property_readonly("peak_force", &PenetratingScalpel::peak_force,
                             "The largest |reaction| seen so far.")
      .def(
          "reaction",
          [](const PenetratingScalpel& s, const Model& model, const State& state) {
            check_matches(model, state);
            return vec3_array(s.reaction(model, state));
          },
          py::arg("model"), py::arg("state"), "The force (3,) the tissue exerts on the blade.");
}

}  // namespace sphcut::python
