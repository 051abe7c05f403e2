// Errors as Python exceptions carrying the library's messages (the ones the CLI prints
// after "sphcut: "). pybind11 already maps std::invalid_argument, std::domain_error and
// std::length_error to ValueError, std::out_of_range to IndexError and any other
// std::exception to RuntimeError; the library's own error types get classes of their own.
#include "bindings.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"

namespace sphcut::python {

void bind_errors(py::module_& m) {
  // A malformed scene is a bad value, whichever file or dict it came from.
  auto scene_error = py::register_exception<SceneError>(m, "SceneError", PyExc_ValueError);
  scene_error.doc() =
      "A malformed scene (a ValueError): the message names the key path and the offending "
      "value, e.g. \"scene: material.poisson_ratio = 0.5: ...\", as `sphcut run` prints it.";
  auto run_error = py::register_exception<RunError>(m, "RunError", PyExc_RuntimeError);
  run_error.doc() =
      "A run refused before its first step (dt above the stable limit, an unusable output "
      "directory, a resume target below the checkpoint's step); a RuntimeError.";
  auto checkpoint_error =
      py::register_exception<CheckpointError>(m, "CheckpointError", PyExc_RuntimeError);
  checkpoint_error.doc() =
      "A checkpoint that cannot be used (unreadable, truncated, corrupt, of another format or "
      "not matching its scene); a RuntimeError naming the file.";
}

}  // namespace sphcut::python
