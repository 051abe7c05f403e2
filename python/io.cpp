// Output files: particles as VTK unstructured grids, cut surfaces as VTK polydata, .pvd
// time series and organ-surface meshes (OBJ, PLY, VTP). Every file is written atomically.
#include "bindings.hpp"
#include "sphcut/io/mesh_files.hpp"
#include "sphcut/io/vtk.hpp"

namespace sphcut::python {

namespace {

// A MeshFormat or its name ("obj", "ply", "vtp").
MeshFormat format_of(const py::object& format) {
  if (py::isinstance<py::str>(format)) return parse_mesh_format(format.cast<std::string>());
  return format.cast<MeshFormat>();
}

}  // namespace

void bind_io(py::module_& m) {
  m.def(
      "write_particles_vtu",
      [](const std::filesystem::path& file, const Model& mo, const State& s) {
        check_matches(mo, s);
        write_particles_vtu(file, mo, s);
      },
      py::arg("file"), py::arg("model"), py::arg("state"),
      "Writes every particle as a VTK .vtu (points xi + d; displacement, velocity, kind, id), "
      "as `sphcut run` writes its frames.");
  m.def(
      "particles_vtu",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return particles_vtu(mo, s);
      },
      py::arg("model"), py::arg("state"), "The .vtu text write_particles_vtu writes.");
  m.def("write_cut_surfaces_vtp", &write_cut_surfaces_vtp, py::arg("file"), py::arg("surfaces"),
        "Writes CutSurfaces as VTK polydata (one quadrilateral each, cell data \"surface\").");
  m.def("cut_surfaces_vtp", &cut_surfaces_vtp, py::arg("surfaces"),
        "The .vtp text write_cut_surfaces_vtp writes.");
  m.def(
      "write_mesh",
      [](const std::filesystem::path& file, const TriangleMesh& mesh, const py::object& format) {
        write_mesh_file(file, mesh, format_of(format));
      },
      py::arg("file"), py::arg("mesh"), py::arg("format") = MeshFormat::Vtp,
      "Writes a TriangleMesh as OBJ, PLY or VTP (a MeshFormat or \"obj\", \"ply\", \"vtp\").");
  m.def(
      "mesh_file_contents",
      [](const TriangleMesh& mesh, const py::object& format) {
        return py::bytes(mesh_file_contents(mesh, format_of(format)));
      },
      py::arg("mesh"), py::arg("format") = MeshFormat::Vtp, "The bytes write_mesh writes.");
  m.def("parse_mesh_format", &parse_mesh_format, py::arg("name"),
        "\"obj\", \"ply\" or \"vtp\" as a MeshFormat; anything else raises ValueError.");

  py::class_<PvdIndex>(m, "PvdIndex", "A ParaView .pvd time series of frame files.")
      .def(py::init<>(), "An empty index.")
      .def("add", &PvdIndex::add, py::arg("time"), py::arg("file"),
           "Adds a frame: its time and file name relative to the .pvd.")
      .def("text", &PvdIndex::text, "The .pvd text.")
      .def("write", &PvdIndex::write, py::arg("file"), "Writes the .pvd.");
}

}  // namespace sphcut::python
