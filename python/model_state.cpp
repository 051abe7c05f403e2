// The core: material, body, model (immutable description, edited only by cuts), state
// (the per-particle arrays as NumPy views), the step and the diagnostics a run reports.
#include <cmath>
#include <stdexcept>
#include <string>

#include "bindings.hpp"
#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/stability.hpp"

namespace sphcut::python {

static_assert(sizeof(Vec3) == 3 * sizeof(Real), "Vec3 arrays are viewed as (n, 3) float64");
static_assert(sizeof(ParticleKind) == 1, "kinds are viewed as uint8");

py::array vec3_view(std::vector<Vec3>& v, py::handle owner, bool writable) {
  const py::ssize_t n = static_cast<py::ssize_t>(v.size());
  py::array_t<Real> a(
      {n, py::ssize_t{3}},
      {static_cast<py::ssize_t>(sizeof(Vec3)), static_cast<py::ssize_t>(sizeof(Real))},
      v.empty() ? nullptr : v.data()->data(), owner);
  if (!writable) a.attr("flags").attr("writeable") = false;
  return a;
}

py::array_t<Real> vec3_copy(const std::vector<Vec3>& v) {
  py::array_t<Real> a({static_cast<py::ssize_t>(v.size()), py::ssize_t{3}});
  auto out = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int k = 0; k < 3; ++k) out(static_cast<py::ssize_t>(i), k) = v[i][k];
  return a;
}

namespace {

// values as a C-contiguous float64 array of shape (rows, 3), or a ValueError naming `what`.
py::array_t<Real, py::array::c_style | py::array::forcecast> as_rows_of_3(const py::object& values,
                                                                          const std::string& what,
                                                                          py::ssize_t rows) {
  auto a = py::array_t<Real, py::array::c_style | py::array::forcecast>::ensure(values);
  if (!a) throw std::invalid_argument(what + ": not convertible to a float64 array");
  auto shape_text = [&a] {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
  };
  if (a.ndim() != 2 || a.shape(1) != 3 || (rows >= 0 && a.shape(0) != rows))
    throw std::invalid_argument(what + ": shape " + shape_text() + ", expected (" +
                                (rows >= 0 ? std::to_string(rows) : std::string("n")) + ", 3)");
  return a;
}

}  // namespace

void assign_vec3(std::vector<Vec3>& v, const py::object& values, const std::string& what) {
  const auto a = as_rows_of_3(values, what, static_cast<py::ssize_t>(v.size()));
  const Real* p = a.data();
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
}

std::vector<Vec3> to_vec3(const py::object& values, const std::string& what, py::ssize_t rows) {
  const auto a = as_rows_of_3(values, what, rows);
  std::vector<Vec3> v(static_cast<std::size_t>(a.shape(0)));
  const Real* p = a.data();
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return v;
}

void check_matches(const Model& model, const State& state) {
  const std::size_t n = static_cast<std::size_t>(model.particle_count());
  if (state.displacement.size() != n)
    throw std::invalid_argument("state has " + std::to_string(state.displacement.size()) +
                                " particles, the model " + std::to_string(n) +
                                ": a state belongs to the model it was made for");
}

namespace {

void check_particle(const Model& model, Index particle) {
  if (particle < 0 || particle >= model.particle_count())
    throw py::index_error("particle " + std::to_string(particle) + " is outside [0, " +
                          std::to_string(model.particle_count()) + ")");
}

// A property of one of State's d and u: a writable view; assignment copies into it (same
// shape) and marks the acceleration stale.
template <std::vector<Vec3> State::*Field>
void def_state_array(py::class_<State>& cls, const char* name, const char* doc) {
  cls.def_property(
      name, [](py::object self) { return vec3_view(self.cast<State&>().*Field, self, true); },
      [name](State& s, const py::object& values) {
        assign_vec3(s.*Field, values, std::string("State.") + name);
        mark_topology_change(s);
      },
      doc);
}

}  // namespace

void bind_model_state(py::module_& m) {
  py::enum_<ParticleKind>(m, "ParticleKind",
                          "What a particle is (the values of Model.kinds): MATERIAL 0, GHOST 1 "
                          "(passive, boundary), HYBRID 2 (material next to a cut).")
      .value("MATERIAL", ParticleKind::Material)
      .value("GHOST", ParticleKind::Ghost)
      .value("HYBRID", ParticleKind::Hybrid);
  py::enum_<OperatorKind>(m, "OperatorKind", "The elasticity operator (scene key \"operator\").")
      .value("CORRECTED", OperatorKind::Corrected)
      .value("THESIS", OperatorKind::Thesis)
      .value("VARIATIONAL", OperatorKind::Variational);
  py::enum_<IntegratorKind>(m, "IntegratorKind", "Time integrator (scene key time.integrator).")
      .value("BEEMAN", IntegratorKind::Beeman)
      .value("EULER_CROMER", IntegratorKind::EulerCromer)
      .value("BACKWARD_EULER", IntegratorKind::BackwardEuler)
      .value("NEWMARK", IntegratorKind::Newmark);
  py::enum_<StartupKind>(m, "StartupKind", "How Beeman's history is started (time.startup).")
      .value("EULER_CROMER", StartupKind::EulerCromer)
      .value("EXTRAPOLATED", StartupKind::Extrapolated);

  py::class_<IntegratorSettings>(m, "IntegratorSettings", "Integrator and its start-up.")
      .def(py::init([](IntegratorKind kind, StartupKind startup) {
             IntegratorSettings settings;
             settings.kind = kind;
             settings.startup = startup;
             return settings;
           }),
           py::arg("kind") = IntegratorKind::Beeman, py::arg("startup") = StartupKind::EulerCromer,
           "Integrator settings (default: Beeman started with one Euler-Cromer step).")
      .def_readwrite("kind", &IntegratorSettings::kind, "IntegratorKind.")
      .def_readwrite("startup", &IntegratorSettings::startup, "StartupKind.")
      .def_readwrite("solver", &IntegratorSettings::solver,
                     "SolverSettings of the implicit integrators (time.solver).");

  py::enum_<MaterialModel>(m, "MaterialModel",
                           "Constitutive model (scene key material.model, docs/nonlinear.md).")
      .value("LINEAR", MaterialModel::Linear)
      .value("COROTATIONAL", MaterialModel::Corotational)
      .value("NEO_HOOKEAN", MaterialModel::NeoHookean);
  py::class_<Material>(m, "Material", "Linear viscoelastic material (Hooke + Kelvin-Voigt).")
      .def(py::init<>(), "The thesis material: E = 0.7, nu = 0.3, T = 0.2, rho = 1.")
      .def_readwrite("youngs_modulus", &Material::youngs_modulus, "E.")
      .def_readwrite("poisson_ratio", &Material::poisson_ratio, "nu, in (-1, 0.5).")
      .def_readwrite("relaxation_time", &Material::relaxation_time, "Kelvin-Voigt T, >= 0.")
      .def_readwrite("density", &Material::density, "rho, > 0.")
      .def_readwrite("model", &Material::model,
                     "MaterialModel: LINEAR (the default) or a rotation-invariant one.")
      .def(
          "__repr__",
          [](const Material& mt) {
            return "Material(E=" + std::to_string(mt.youngs_modulus) +
                   ", nu=" + std::to_string(mt.poisson_ratio) +
                   ", T=" + std::to_string(mt.relaxation_time) +
                   ", rho=" + std::to_string(mt.density) + ")";
          },
          "Short description.");

  py::class_<LameParameters>(m, "LameParameters", "Lame constants lambda and mu (Eq. 2.14).")
      .def_readonly("lam", &LameParameters::lambda, "lambda.")
      .def_readonly("mu", &LameParameters::mu, "mu, the shear modulus.");

  py::class_<BoxBody>(m, "BoxBody", "A box sampled on a regular lattice (scene key \"body\").")
      .def_readonly("origin", &BoxBody::origin, "Lower corner of the body's surface (3,).")
      .def_readonly("counts", &BoxBody::counts, "Material particles along x, y, z.")
      .def_readonly("spacing", &BoxBody::spacing, "Lattice spacing dx.")
      .def("extent", &BoxBody::extent, "counts * spacing: the body's edge lengths.");

  py::class_<StabilityEstimate>(m, "StabilityEstimate", "Explicit stability limits of a model.")
      .def_readonly("kappa_max", &StabilityEstimate::kappa_max,
                    "Largest |eigenvalue| of the operator (power iteration).")
      .def_readonly("dt_beeman", &StabilityEstimate::dt_beeman, "Largest stable dt for Beeman.")
      .def_readonly("dt_euler_cromer", &StabilityEstimate::dt_euler_cromer,
                    "Largest stable dt for Euler-Cromer.")
      .def_readonly("iterations", &StabilityEstimate::iterations, "Power iterations used.")
      .def_readonly("growth_rate", &StabilityEstimate::growth_rate,
                    "> 0: a boundary mode that grows at any dt.")
      .def("dt_limit", &StabilityEstimate::dt_limit, py::arg("kind"),
           "The stable limit for an IntegratorKind.");

  py::class_<Model> model(m, "Model", R"(The immutable description of a simulation.

Lattice, kinds, reference positions, neighbour pairs and the compiled operator, built once
from a scene with Model(scene). Only cuts edit it (CuttingSession, apply_cut,
convert_under_blade). Model.copy() gives an independent copy.)");
  model
      .def_property_readonly("particle_count", &Model::particle_count,
                             "All particles, ghosts included.")
      .def("count", &Model::count, py::arg("kind"), "Particles of one ParticleKind.")
      .def_property_readonly(
          "kinds",
          [](py::object self) {
            Model& mo = self.cast<Model&>();
            py::array_t<std::uint8_t> a({static_cast<py::ssize_t>(mo.kind.size())},
                                        {static_cast<py::ssize_t>(1)},
                                        reinterpret_cast<std::uint8_t*>(mo.kind.data()), self);
            a.attr("flags").attr("writeable") = false;
            return a;
          },
          "(particles,) uint8 read-only VIEW of the kinds (ParticleKind values); cuts change it "
          "in place.")
      .def_property_readonly(
          "reference_positions",
          [](py::object self) {
            return vec3_view(self.cast<Model&>().reference_position, self, false);
          },
          "(particles, 3) float64 read-only VIEW of the reference positions xi.")
      .def_property_readonly(
          "state_particles", [](const Model& mo) { return mo.op.rows; },
          "Indices of the particles with state (material and hybrid), increasing (a list copy).")
      .def_property_readonly(
          "lattice_coords",
          [](const Model& mo) {
            py::array_t<Index> a({static_cast<py::ssize_t>(mo.particle_count()), py::ssize_t{3}});
            auto out = a.mutable_unchecked<2>();
            for (Index p = 0; p < mo.particle_count(); ++p) {
              const Int3 c = mo.lattice.coord_of(p);
              for (int k = 0; k < 3; ++k) out(p, k) = c[static_cast<std::size_t>(k)];
            }
            return a;
          },
          "(particles, 3) int32 COPY: lattice coordinates (0 .. counts-1 are material, ghost "
          "layers outside).")
      .def(
          "index_of",
          [](const Model& mo, Index i, Index j, Index k) {
            const Int3 d = mo.lattice.dims();
            const Int3 c{i, j, k};
            for (int a = 0; a < 3; ++a)
              if (c[a] < -mo.lattice.layers || c[a] >= d[a] - mo.lattice.layers)
                throw py::index_error("lattice coordinate (" + std::to_string(i) + ", " +
                                      std::to_string(j) + ", " + std::to_string(k) +
                                      ") is outside the lattice");
            return mo.lattice.index_of(c);
          },
          py::arg("i"), py::arg("j"), py::arg("k"),
          "The particle at lattice coordinate (i, j, k); ghost layers have negative coordinates "
          "or ones >= counts.")
      .def_property_readonly(
          "body", [](const Model& mo) { return mo.spec.body; }, "The BoxBody.")
      .def_property_readonly(
          "spacing", [](const Model& mo) { return mo.lattice.body.spacing; }, "Lattice spacing dx.")
      .def_property_readonly(
          "ghost_layers", [](const Model& mo) { return mo.lattice.layers; },
          "Ghost layers around the body.")
      .def_property_readonly(
          "material", [](const Model& mo) { return mo.spec.material; }, "The Material (a copy).")
      .def_property_readonly(
          "operator", [](const Model& mo) { return mo.spec.operator_kind; }, "The OperatorKind.")
      .def_property_readonly(
          "gravity", [](const Model& mo) { return mo.spec.gravity; }, "Body acceleration (3,).")
      .def_readonly("lame", &Model::lame, "LameParameters.")
      .def_readonly("smoothing_length", &Model::smoothing_length, "h.")
      .def_readonly("particle_volume", &Model::particle_volume, "V = dx^3.")
      .def_readonly("particle_mass", &Model::particle_mass, "m = rho V.")
      .def_property_readonly("memory_bytes", &Model::memory_bytes, "Memory the model uses.")
      .def_property_readonly(
          "pair_count", [](const Model& mo) { return mo.pairs.neighbor.size(); },
          "Neighbour pairs.")
      .def_property_readonly(
          "severed_pair_count",
          [](const Model& mo) {
            std::size_t n = 0;
            for (std::uint8_t s : mo.pairs.severed) n += s != 0;
            return n;
          },
          "Neighbour pairs a cut lies between.")
      .def(
          "copy", [](const Model& mo) { return Model(mo); }, "An independent copy.")
      .def(
          "__copy__", [](const Model& mo) { return Model(mo); }, "An independent copy.")
      .def(
          "__deepcopy__", [](const Model& mo, py::dict) { return Model(mo); }, py::arg("memo"),
          "An independent copy.")
      .def(
          "__repr__",
          [](const Model& mo) {
            return "<sphcut.Model: " + std::to_string(mo.count(ParticleKind::Material)) +
                   " material, " + std::to_string(mo.count(ParticleKind::Hybrid)) + " hybrid, " +
                   std::to_string(mo.count(ParticleKind::Ghost)) + " ghost particles>";
          },
          "Short description.");

  py::class_<State> state(m, "State", R"(The mutable state a step advances.

displacement and velocity are (particles, 3) float64 writable VIEWS of the state's memory
(no copy): writing into them changes the state. acceleration and previous_acceleration are
copies (the integrator rotates those buffers every step). Assigning a whole array
(state.displacement = a) copies it in (same shape) and marks the acceleration stale, so the
next step recomputes it and restarts with Euler-Cromer; after writing into a view in place,
call mark_topology_change() for the same. Ghost entries stay zero.)");
  state.def(py::init([](const Model& mo) { return make_state(mo); }), py::arg("model"),
            "A state at rest (d = u = 0) for `model`.");
  def_state_array<&State::displacement>(state, "displacement",
                                        "(particles, 3) float64 writable VIEW of d.");
  def_state_array<&State::velocity>(state, "velocity",
                                    "(particles, 3) float64 writable VIEW of u.");
  // Copies: the integrator rotates the acceleration buffers (swaps them with its scratch
  // arrays) every step, so a view would show another array after the next step.
  state
      .def_property_readonly(
          "acceleration", [](const State& s) { return vec3_copy(s.acceleration); },
          "(particles, 3) float64 COPY of a(t) (the integrator rotates its buffers).")
      .def_property_readonly(
          "previous_acceleration",
          [](const State& s) { return vec3_copy(s.previous_acceleration); },
          "(particles, 3) float64 COPY of a(t - dt).");
  state.def_readwrite("time", &State::time, "Simulated time t.")
      .def_readwrite("step", &State::step, "Steps taken.")
      .def_readonly("acceleration_valid", &State::acceleration_valid,
                    "Whether `acceleration` belongs to the current d, u and operator.")
      .def_readonly("history", &State::history, "Steps of acceleration history (Beeman needs 1).")
      .def_readonly("solve", &State::solve,
                    "SolveReport of the latest implicit step (iterations, residual, ...).")
      .def_property_readonly(
          "particle_count", [](const State& s) { return s.displacement.size(); },
          "Particles the arrays span.")
      .def("mark_topology_change", &mark_topology_change,
           "Marks the acceleration stale: the next step recomputes it and uses Euler-Cromer "
           "until Beeman's history is rebuilt (what a cut does).")
      .def(
          "copy", [](const State& s) { return State(s); }, "An independent copy.")
      .def(
          "__copy__", [](const State& s) { return State(s); }, "An independent copy.")
      .def(
          "__deepcopy__", [](const State& s, py::dict) { return State(s); }, py::arg("memo"),
          "An independent copy.")
      .def(
          "__repr__",
          [](const State& s) {
            return "<sphcut.State: step " + std::to_string(s.step) +
                   ", t = " + std::to_string(s.time) + ">";
          },
          "Short description.");

  m.def(
      "step",
      [](const Model& mo, State& s, Real dt, const IntegratorSettings& settings,
         std::int64_t count) {
        check_matches(mo, s);
        require_dt(dt);
        require_count(count);
        py::gil_scoped_release release;
        for (std::int64_t i = 0; i < count; ++i) step(mo, s, dt, settings);
      },
      py::arg("model"), py::arg("state"), py::arg("dt"),
      py::arg("integrator") = IntegratorSettings{}, py::arg("count") = 1,
      "Advances the state by `count` steps of size dt (the library's step(); releases the GIL).");
  m.def(
      "evaluate_acceleration",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        std::vector<Vec3> work(s.displacement.size(), Vec3::Zero());
        std::vector<Vec3> acc(s.displacement.size(), Vec3::Zero());
        evaluate_acceleration(mo, s.displacement, s.velocity, work, acc);
        return vec3_copy(acc);
      },
      py::arg("model"), py::arg("state"),
      "a = K (d + T u) + c for the state's d and u, as a (particles, 3) COPY.");
  m.def(
      "kinetic_energy",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return kinetic_energy(mo, s);
      },
      py::arg("model"), py::arg("state"), "Kinetic energy of the particles with state.");
  m.def(
      "elastic_energy",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return elastic_energy(mo, s);
      },
      py::arg("model"), py::arg("state"), "Elastic energy (corrected gradients, ghosts included).");
  m.def(
      "max_displacement",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return max_displacement(mo, s);
      },
      py::arg("model"), py::arg("state"), "Largest |d| of a particle with state.");
  m.def(
      "first_non_finite",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return first_non_finite(mo, s);
      },
      py::arg("model"), py::arg("state"), "First particle with a non-finite d, u or a, or None.");
  m.def(
      "displacement_gradient",
      [](const Model& mo, const State& s, Index particle) {
        check_matches(mo, s);
        check_particle(mo, particle);
        if (!has_state(mo.kind[static_cast<std::size_t>(particle)]))
          throw std::invalid_argument("particle " + std::to_string(particle) +
                                      " is a ghost: it has no displacement gradient");
        return Mat3(displacement_gradient(mo, s.displacement, particle));
      },
      py::arg("model"), py::arg("state"), py::arg("particle"),
      "Displacement gradient (3, 3) at a particle with state (corrected SPH gradient).");
  m.def(
      "estimate_stability", [](const Model& mo) { return estimate_stability(mo); },
      py::arg("model"), "Stable dt limits of the model (power iteration, about a second).");
}

}  // namespace sphcut::python
