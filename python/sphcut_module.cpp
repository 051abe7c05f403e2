// The Python module `sphcut` (docs/python.md): the library's scenes, model, state, step,
// cutting, organ surface, output files and runs, with NumPy arrays for the per-particle
// data. Each concept is bound in its own file of python/.
#include "bindings.hpp"

PYBIND11_MODULE(sphcut, m) {
  using namespace sphcut::python;
  m.doc() = R"(sphcut: SPH soft-tissue simulation with cutting, from Python.

A thin layer over the C++ library (docs/python.md). The usual script:

    import sphcut
    scene = sphcut.load_scene("scenes/thesis_vertical_cut.json")   # or Scene.from_dict(d)
    model = sphcut.Model(scene)             # the immutable description (edited by cuts)
    state = sphcut.initial_state(model, scene)
    sphcut.step(model, state, scene.dt, scene.integrator, count=100)
    d = state.displacement                  # (particles, 3) float64 view, no copy
    session = sphcut.CuttingSession(model, scene.cutting.settings)
    session.move_to(model, state, sphcut.pose_at(scene.cutting.path, state.time))
    V, F = sphcut.extract_surface(model, state)
    sphcut.write_particles_vtu("frame.vtu", model, state)
    summary = sphcut.run(scene, "out", steps=200)   # what `sphcut run` does

Per-particle arrays span every particle (ghosts included; ghosts have no state of their
own and their entries stay zero). Errors raise Python exceptions with the library's
messages: SceneError (a ValueError) for bad scenes, ValueError for bad arguments,
RunError and CheckpointError (RuntimeErrors) for refused runs and unusable checkpoints.)";
  m.attr("__version__") = "0.1.0";
  // In dependency order, so that every signature names the Python classes of its types.
  bind_errors(m);
  bind_solver(m);
  bind_model_state(m);
  bind_cutting(m);
  bind_instruments(m);
  bind_surface(m);
  bind_scene(m);
  bind_io(m);
  bind_driver(m);
}
