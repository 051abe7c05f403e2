// Runs: what `sphcut run` and `sphcut info` do (the library's driver), with its outputs.
#include "bindings.hpp"
#include "sphcut/driver/run.hpp"

namespace sphcut::python {

namespace {

// The run's options; the callback runs with the GIL held and stops the run on Ctrl-C (or
// any exception it raises), which propagates to the caller.
RunOptions options_of(const std::filesystem::path& out, std::optional<std::int64_t> steps,
                      int threads, bool force, std::optional<std::int64_t> checkpoint_every,
                      std::int64_t energy_check_every, const py::object& progress) {
  if (steps) require(*steps >= 0, "steps", *steps, "must be >= 0");
  require(threads >= 0, "threads", threads, "must be >= 0");
  require(energy_check_every >= 0, "energy_check_every", energy_check_every, "must be >= 0");
  RunOptions o;
  o.output_directory = out;
  o.steps = steps;
  o.threads = threads;
  o.force = force;
  o.checkpoint_every = checkpoint_every;
  o.energy_check_interval = energy_check_every;
  o.progress = [progress](std::int64_t step, std::int64_t total) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (!progress.is_none()) progress(step, total);
  };
  return o;
}

}  // namespace

void bind_driver(py::module_& m) {
  py::enum_<RunStatus>(m, "RunStatus", "How a run ended.")
      .value("COMPLETED", RunStatus::Completed)
      .value("DIVERGED", RunStatus::Diverged);
  py::class_<SurfaceSummary>(m, "SurfaceSummary", "The last organ surface a run wrote.")
      .def_readonly("updates", &SurfaceSummary::updates, "Surface updates.")
      .def_readonly("seconds", &SurfaceSummary::seconds, "Time they took.")
      .def_readonly("vertices", &SurfaceSummary::vertices, "Vertices.")
      .def_readonly("triangles", &SurfaceSummary::triangles, "Triangles.")
      .def_readonly("components", &SurfaceSummary::components, "Connected pieces.")
      .def_readonly("closed_manifold", &SurfaceSummary::closed_manifold, "Closed and oriented.")
      .def_readonly("volume", &SurfaceSummary::volume, "Enclosed volume.")
      .def_readonly("material_volume", &SurfaceSummary::material_volume,
                    "Material and hybrid particles times dx^3.")
      .def_readonly("face_offset", &SurfaceSummary::face_offset, "Face offset used.");
  // Clamps and instruments at the end of a run (python/instruments.cpp binds them).
  py::class_<ClampSummary>(m, "ClampSummary", "A clamp at the end of a run.")
      .def_readonly("name", &ClampSummary::name, "The clamp's name.")
      .def_readonly("particles", &ClampSummary::particles, "Held particles.")
      .def_property_readonly(
          "reaction",
          [](const ClampSummary& c) { return vec3_copy({c.reaction}).attr("reshape")(3); },
          "The force (3,) the tissue exerts on it at the last step.");
  py::class_<InstrumentSummary>(m, "InstrumentSummary", "An instrument at the end of a run.")
      .def_readonly("name", &InstrumentSummary::name, "The instrument's name.")
      .def_readonly("type", &InstrumentSummary::type, "\"probe\", \"grasper\" or \"scalpel\".")
      .def_readonly("held_particles", &InstrumentSummary::held_particles, "At the last step.")
      .def_property_readonly(
          "force",
          [](const InstrumentSummary& i) { return vec3_copy({i.force}).attr("reshape")(3); },
          "The force (3,) the tissue exerts on it at the last step.")
      .def_readonly("peak_force", &InstrumentSummary::peak_force, "Largest |force| of the run.");
  py::class_<RunSummary>(m, "RunSummary", "What a run did (summary.json holds the same).")
      .def_readonly("status", &RunSummary::status, "RunStatus.")
      .def_readonly("message", &RunSummary::message, "Why it diverged (empty otherwise).")
      .def_readonly("steps", &RunSummary::steps, "The step it ended at.")
      .def_readonly("resumed_from", &RunSummary::resumed_from, "Checkpoint step, or None.")
      .def_readonly("simulated_time", &RunSummary::simulated_time, "t at the end.")
      .def_readonly("wall_time", &RunSummary::wall_time, "Seconds.")
      .def_readonly("material_particles", &RunSummary::material_particles, "At the start.")
      .def_readonly("ghost_particles", &RunSummary::ghost_particles, "At the start.")
      .def_readonly("hybrid_particles", &RunSummary::hybrid_particles, "At the end.")
      .def_readonly("cutting", &RunSummary::cutting, "CutStatistics, or None without cutting.")
      .def_readonly("surface", &RunSummary::surface, "SurfaceSummary, or None.")
      .def_readonly("clamps", &RunSummary::clamps, "ClampSummary of each scene clamp.")
      .def_readonly("instruments", &RunSummary::instruments,
                    "InstrumentSummary of each instrument (probes, graspers, then the scalpel).")
      .def_readonly("max_displacement", &RunSummary::max_displacement, "Largest |d|.")
      .def_readonly("kinetic_energy", &RunSummary::kinetic_energy, "At the end.")
      .def_readonly("elastic_energy", &RunSummary::elastic_energy, "At the end.")
      .def_readonly("stability", &RunSummary::stability, "StabilityEstimate of the model.")
      .def_readonly("energy_bound", &RunSummary::energy_bound, "Energy that stops the run.")
      .def_readonly("frames", &RunSummary::frames, ".vtu frames written.")
      .def_readonly("checkpoints", &RunSummary::checkpoints, "checkpoint.bin writes.")
      .def_property_readonly(
          "last_good_checkpoint",
          [](const RunSummary& r) -> py::object {
            if (r.last_good_checkpoint.empty()) return py::none();
            return py::cast(r.last_good_checkpoint);
          },
          "Where a blow-up's last good state went, or None.")
      .def("steps_taken", &RunSummary::steps_taken, "Steps of this call.");
  py::class_<SceneInfo>(m, "SceneInfo", "What `sphcut info` prints.")
      .def_readonly("material_particles", &SceneInfo::material_particles, "Material particles.")
      .def_readonly("ghost_particles", &SceneInfo::ghost_particles, "Ghost particles.")
      .def_readonly("pairs", &SceneInfo::pairs, "Neighbour pairs.")
      .def_readonly("model_bytes", &SceneInfo::model_bytes, "Model memory.")
      .def_readonly("state_bytes", &SceneInfo::state_bytes, "State memory.")
      .def_readonly("stability", &SceneInfo::stability, "StabilityEstimate.");

  m.def(
      "run",
      [](const PyScene& scene, const std::filesystem::path& out, std::optional<std::int64_t> steps,
         int threads, bool force, std::optional<std::int64_t> checkpoint_every,
         std::int64_t energy_check_every, const py::object& progress) {
        const RunOptions o =
            options_of(out, steps, threads, force, checkpoint_every, energy_check_every, progress);
        py::gil_scoped_release release;
        return run_scene(scene.scene, scene.text, o);
      },
      py::arg("scene"), py::arg("out") = "out", py::arg("steps") = py::none(),
      py::arg("threads") = 0, py::arg("force") = false, py::arg("checkpoint_every") = py::none(),
      py::arg("energy_check_every") = 50, py::arg("progress") = py::none(),
      R"(Runs a scene headless, as `sphcut run`: writes particles_NNNNNN.vtu + particles.pvd,
probes.csv, summary.json (and cut surfaces, surface meshes, checkpoints) into `out`.
steps overrides the scene's; threads 0 is the OpenMP default; progress(step, total) is
called after every step. Returns a RunSummary; a blow-up returns status DIVERGED. Raises
RunError when refused (e.g. dt above the stable limit without force).)");
  m.def(
      "resume",
      [](const std::filesystem::path& checkpoint, std::optional<std::filesystem::path> out,
         std::optional<std::int64_t> steps, int threads,
         std::optional<std::int64_t> checkpoint_every, std::int64_t energy_check_every,
         const py::object& progress) {
        std::filesystem::path dir = out.value_or(checkpoint.parent_path());
        if (dir.empty()) dir = ".";
        const RunOptions o =
            options_of(dir, steps, threads, false, checkpoint_every, energy_check_every, progress);
        py::gil_scoped_release release;
        return resume_run(checkpoint, o);
      },
      py::arg("checkpoint"), py::arg("out") = py::none(), py::arg("steps") = py::none(),
      py::arg("threads") = 0, py::arg("checkpoint_every") = py::none(),
      py::arg("energy_check_every") = 50, py::arg("progress") = py::none(),
      "Continues the run stored in a checkpoint, as `sphcut run --resume`, appending to the "
      "outputs in `out` (default: the checkpoint's directory) up to `steps` in total. Raises "
      "CheckpointError for an unusable checkpoint.");
  m.def(
      "describe", [](const PyScene& s) { return describe(s.scene); }, py::arg("scene"),
      "Particle counts, memory and stable dt of a scene (`sphcut info`).");
}

}  // namespace sphcut::python
