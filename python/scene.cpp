// Scenes: loaded from a file, JSON text or a dict (through json.dumps), with the text kept;
// the model and initial state built from them.
#include <fstream>
#include <sstream>
#include <type_traits>
#include <variant>

#include "bindings.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/shape/region.hpp"

namespace sphcut::python {

namespace {

PyScene from_text(std::string text) {
  PyScene s;
  s.scene = parse_scene(text);
  s.text = std::move(text);
  return s;
}

// load_scene's errors (they name the file as `sphcut run` does), then the text it parsed.
PyScene from_file(const std::filesystem::path& path) {
  PyScene s;
  s.scene = load_scene(path);
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  if (!file) throw SceneError("scene " + path.string() + ": cannot read the file again");
  s.text = text.str();
  return s;
}

// A clamp's region as the scene's JSON spells it: {"box": {"min": .., "max": ..}} and so
// on; a mesh region gives its name (the file it was read from), not its triangles.
py::dict region_dict(const Region& region) {
  py::dict d;
  std::visit(
      [&](const auto& r) {
        using R = std::decay_t<decltype(r)>;
        py::dict inner;
        if constexpr (std::is_same_v<R, BoxRegion>) {
          inner["min"] = r.min;
          inner["max"] = r.max;
          d["box"] = inner;
        } else if constexpr (std::is_same_v<R, SphereRegion>) {
          inner["centre"] = r.centre;
          inner["radius"] = r.radius;
          d["sphere"] = inner;
        } else if constexpr (std::is_same_v<R, HalfSpaceRegion>) {
          inner["point"] = r.point;
          inner["normal"] = r.normal;
          d["half_space"] = inner;
        } else {
          inner["name"] = r.name;
          inner["triangles"] = r.mesh.triangles.size();
          d["mesh"] = inner;
        }
      },
      region);
  return d;
}

// The instrument a scene entry describes, ready to step (as the run loop builds it).
py::object make_instrument(const SceneInstrument& s) {
  if (s.kind == InstrumentKind::Probe) return py::cast(BluntProbe(s.shape, s.path));
  return py::cast(Grasper(s.shape, s.path, s.close_time, s.open_time));
}

PyScene from_dict(const py::dict& d) {
  const std::string text = py::module_::import("json").attr("dumps")(d).cast<std::string>();
  return from_text(text);
}

}  // namespace

void bind_scene(py::module_& m) {
  py::class_<Probe>(m, "Probe", "A named point whose displacement a run records.")
      .def_readonly("name", &Probe::name, "Its name (probes.csv columns NAME_dx, ...).")
      .def_readonly("position", &Probe::position, "Where it is (3,).");
  py::class_<SceneCutting>(m, "SceneCutting", "A scene's scripted scalpel (key \"cutting\").")
      .def_readonly("settings", &SceneCutting::settings, "CuttingSettings.")
      .def_readonly("path", &SceneCutting::path, "ScalpelPath.")
      .def_readonly("penetration", &SceneCutting::penetration,
                    "PenetrationSettings (key \"cutting.penetration\"), or None: the blade "
                    "cuts wherever it meets the body.");
  py::class_<SceneClamp>(m, "SceneClamp",
                         "A scene's clamp (key \"clamps\"): a region and its motion.")
      .def_readonly("name", &SceneClamp::name, "Its name (clamps.csv columns NAME_fx, ...).")
      .def_property_readonly(
          "region", [](const SceneClamp& c) { return region_dict(c.region); },
          "The region as the scene spells it, e.g. {'box': {'min': ..., 'max': ...}}.")
      .def_readonly("motion", &SceneClamp::motion, "PrescribedMotion.")
      .def(
          "clamp",
          [](const SceneClamp& c, const Model& model) {
            Clamp clamp;
            clamp.name = c.name;
            clamp.particles = particles_in(c.region, model);
            clamp.motion = c.motion;
            return clamp;
          },
          py::arg("model"),
          "A Clamp holding the particles of `model` in the region, as the run loop makes it.");
  py::enum_<InstrumentKind>(m, "InstrumentKind", "What a scene's instrument is.")
      .value("PROBE", InstrumentKind::Probe, "A blunt probe (\"probe\").")
      .value("GRASPER", InstrumentKind::Grasper, "A grasper (\"grasper\").");
  py::class_<SceneInstrument>(m, "SceneInstrument",
                              "A scene's instrument (key \"instruments\"): a probe or a grasper.")
      .def_readonly("name", &SceneInstrument::name, "Its name (instruments.csv).")
      .def_readonly("kind", &SceneInstrument::kind, "InstrumentKind.")
      .def_readonly("shape", &SceneInstrument::shape, "Capsule at rest.")
      .def_readonly("path", &SceneInstrument::path, "Its translation over time (PrescribedMotion).")
      .def_readonly("close_time", &SceneInstrument::close_time, "When a grasper closes.")
      .def_readonly("open_time", &SceneInstrument::open_time, "When a grasper opens (inf: never).")
      .def("make", &make_instrument,
           "A BluntProbe or Grasper of this entry, ready to step, as the run loop makes it.");

  py::class_<PyScene>(m, "Scene", R"(A parsed and validated scene (docs/scene-format.md).

Build one with load_scene(path), parse_scene(text), Scene.from_dict(d) or default_scene().
Scenes are read-only: to vary a parameter, edit the dict (scene.to_dict()) and build a new
scene from it, so that the JSON text a run stores in its checkpoints is the scene that ran.)")
      .def_static("from_file", &from_file, py::arg("path"),
                  "Loads a scene file; SceneError names the file, key and value.")
      .def_static("from_json", &from_text, py::arg("text"), "Parses a scene from JSON text.")
      .def_static("from_dict", &from_dict, py::arg("scene"),
                  "A scene from a dict of the JSON layout (through json.dumps).")
      .def_property_readonly(
          "text", [](const PyScene& s) { return s.text; }, "The JSON text it was parsed from.")
      .def(
          "to_dict",
          [](const PyScene& s) { return py::module_::import("json").attr("loads")(s.text); },
          "The scene as a dict (json.loads of its text): edit it and call Scene.from_dict.")
      .def_property_readonly(
          "name", [](const PyScene& s) { return s.scene.name; }, "Scene name.")
      .def_property_readonly(
          "description", [](const PyScene& s) { return s.scene.description; }, "Description.")
      .def_property_readonly(
          "dt", [](const PyScene& s) { return s.scene.dt; }, "Time step (time.dt).")
      .def_property_readonly(
          "steps", [](const PyScene& s) { return s.scene.steps; }, "Steps (time.steps).")
      .def_property_readonly(
          "integrator", [](const PyScene& s) { return s.scene.integrator; },
          "IntegratorSettings (time.integrator, time.startup).")
      .def_property_readonly(
          "output_interval", [](const PyScene& s) { return s.scene.output_interval; },
          "Steps between .vtu frames (output.interval).")
      .def_property_readonly(
          "material", [](const PyScene& s) { return s.scene.model.material; }, "Material.")
      .def_property_readonly(
          "body", [](const PyScene& s) { return s.scene.model.body; }, "BoxBody.")
      .def_property_readonly(
          "smoothing_ratio", [](const PyScene& s) { return s.scene.model.smoothing_ratio; },
          "h / dx (kernel.smoothing_ratio).")
      .def_property_readonly(
          "operator", [](const PyScene& s) { return s.scene.model.operator_kind; }, "OperatorKind.")
      .def_property_readonly(
          "gravity", [](const PyScene& s) { return s.scene.model.gravity; }, "Gravity (3,).")
      .def_property_readonly(
          "probes", [](const PyScene& s) { return s.scene.probes; }, "Probes (a list).")
      .def_property_readonly(
          "cutting", [](const PyScene& s) { return s.scene.cutting; },
          "SceneCutting, or None when the scene has no scalpel.")
      .def_property_readonly(
          "surface", [](const PyScene& s) { return s.scene.surface; },
          "SurfaceSettings, or None when the scene writes no surface.")
      .def_property_readonly(
          "clamps", [](const PyScene& s) { return s.scene.clamps; }, "SceneClamps (a list).")
      .def_property_readonly(
          "instruments", [](const PyScene& s) { return s.scene.instruments; },
          "SceneInstruments (a list).")
      .def(
          "__repr__", [](const PyScene& s) { return "<sphcut.Scene '" + s.scene.name + "'>"; },
          "Short description.");

  m.def("load_scene", &from_file, py::arg("path"),
        "Loads a scene file (as `sphcut run FILE`); SceneError names the file, key and value.");
  m.def("parse_scene", &from_text, py::arg("text"), "Parses a scene from JSON text.");
  m.def(
      "default_scene", [] { return from_text(std::string(default_scene_json())); },
      "The scene `sphcut run` runs without a file (scenes/thesis_vertical_cut.json).");

  auto model = py::reinterpret_borrow<py::class_<Model>>(m.attr("Model"));
  model.def(py::init([](const PyScene& s) { return build_model(s.scene.model); }), py::arg("scene"),
            "Builds the model of a scene (lattice, pairs, operator).");
  m.def(
      "initial_state", [](const Model& mo, const PyScene& s) { return initial_state(mo, s.scene); },
      py::arg("model"), py::arg("scene"),
      "The scene's initial state: its initial displacement on the material particles.");
  m.def(
      "nearest_material_particle",
      [](const Model& mo, const Vec3& point) { return nearest_material_particle(mo, point); },
      py::arg("model"), py::arg("point"),
      "The particle with state nearest to a point (probes snap to it; ties: lowest index).");
}

}  // namespace sphcut::python
