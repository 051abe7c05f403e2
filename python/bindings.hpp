#pragma once
// The Python module's shared pieces: one bind_* function per concept file of python/, the
// scene as Python holds it, and the NumPy views of the library's arrays.
//
// Views: an array of the library's memory (no copy) whose `base` is the Python object that
// owns that memory, so the memory lives as long as any view of it. Only arrays that keep
// their size for the life of their owner are viewed (State's per-particle arrays, a
// Model's reference positions and kinds, a mesh's arrays): nothing in the library or this
// module resizes them, so a view never dangles.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/core/types.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut::python {

namespace py = pybind11;

// A scene and the JSON text it was parsed from: a run that writes checkpoints stores the
// text, and Scene.to_dict() gives it back.
struct PyScene {
  Scene scene;
  std::string text;
};

void bind_errors(py::module_& m);
void bind_scene(py::module_& m);
void bind_solver(py::module_& m);  // before bind_model_state, whose types use it
void bind_model_state(py::module_& m);
void bind_cutting(py::module_& m);
void bind_surface(py::module_& m);
void bind_io(py::module_& m);
void bind_driver(py::module_& m);
void bind_instruments(py::module_& m);

// (n, 3) float64 view of `v` owned by `owner`; read-only unless `writable`.
py::array vec3_view(std::vector<Vec3>& v, py::handle owner, bool writable);
// (n, 3) float64 copy.
py::array_t<Real> vec3_copy(const std::vector<Vec3>& v);
// Copies an (n, 3) array into `v`, whose size it must have; `what` names the argument in
// the ValueError otherwise.
void assign_vec3(std::vector<Vec3>& v, const py::object& values, const std::string& what);
// An (n, 3) array as a vector of Vec3 (copy); `rows` < 0: any n.
std::vector<Vec3> to_vec3(const py::object& values, const std::string& what, py::ssize_t rows);

// Throws std::invalid_argument (ValueError) "NAME = VALUE: RULE" unless `ok`: every range
// check of the module's arguments names the argument and the value it got.
template <class Number>
void require(bool ok, const std::string& name, Number value, const std::string& rule) {
  if (!ok) throw std::invalid_argument(name + " = " + std::to_string(value) + ": " + rule);
}
// The two checks that several bindings share.
inline void require_count(std::int64_t count) {
  require(count >= 0, "count", count, "must be >= 0");
}
inline void require_dt(Real dt) {
  require(std::isfinite(dt) && dt > 0, "dt", dt, "must be finite and > 0");
}

// Throws std::invalid_argument (ValueError) unless the state has one entry per particle of
// the model: a state of another model would read outside its arrays.
void check_matches(const Model& model, const State& state);

}  // namespace sphcut::python
