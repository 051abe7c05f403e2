// The organ surface: its settings (scene key "surface"), the incremental OrganSurface, the
// surface of a state as (V, F) arrays, triangle meshes and their analysis.
#include "bindings.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "sphcut/surface/organ_surface.hpp"

namespace sphcut::python {

namespace {

static_assert(sizeof(std::array<Index, 3>) == 3 * sizeof(Index), "triangles are (n, 3) int32");

// (triangles, 3) int32 view of a mesh's triangles owned by `owner`.
py::array triangles_view(std::vector<std::array<Index, 3>>& t, py::handle owner, bool writable) {
  py::array_t<Index> a(
      {static_cast<py::ssize_t>(t.size()), py::ssize_t{3}},
      {static_cast<py::ssize_t>(sizeof(t[0])), static_cast<py::ssize_t>(sizeof(Index))},
      t.empty() ? nullptr : t.data()->data(), owner);
  if (!writable) a.attr("flags").attr("writeable") = false;
  return a;
}

// (V, F) of a mesh taken over by a capsule: views of its memory, no copy.
py::tuple mesh_arrays(TriangleMesh mesh) {
  auto* owned = new TriangleMesh(std::move(mesh));
  py::capsule owner(owned, [](void* p) { delete static_cast<TriangleMesh*>(p); });
  return py::make_tuple(vec3_view(owned->vertices, owner, true),
                        triangles_view(owned->triangles, owner, true));
}

}  // namespace

void bind_surface(py::module_& m) {
  py::enum_<SurfaceField>(m, "SurfaceField", "What the iso-surface is taken of (surface.field).")
      .value("DENSITY", SurfaceField::Density)
      .value("VOLUME_FRACTION", SurfaceField::VolumeFraction);
  py::enum_<DensityUpdateMode>(m, "DensityUpdateMode",
                               "How the density grid is updated (surface.update.mode).")
      .value("FULL", DensityUpdateMode::Full)
      .value("MOVED_PARTICLES", DensityUpdateMode::MovedParticles)
      .value("NEAR_ISO", DensityUpdateMode::NearIso);
  py::enum_<DisplayKernelKind>(m, "DisplayKernelKind", "Kernel of the density field.")
      .value("CONE", DisplayKernelKind::Cone)
      .value("M5", DisplayKernelKind::M5);
  py::enum_<MeshFormat>(m, "MeshFormat", "Mesh file formats.")
      .value("OBJ", MeshFormat::Obj)
      .value("PLY", MeshFormat::Ply)
      .value("VTP", MeshFormat::Vtp);

  py::class_<DensityFieldSettings>(m, "DensityFieldSettings",
                                   "The density field's kernel, grid and update mode.")
      .def(py::init<>(), "The defaults (docs/scene-format.md, \"surface\").")
      .def_readwrite("kernel", &DensityFieldSettings::kernel, "DisplayKernelKind.")
      .def_readwrite("support_ratio", &DensityFieldSettings::support_ratio, "R / dx.")
      .def_readwrite("resolution", &DensityFieldSettings::resolution,
                     "Cells across the body's longest side.")
      .def_readwrite("slack_cells", &DensityFieldSettings::slack_cells, "Cells beyond R per side.")
      .def_readwrite("shrink_cells", &DensityFieldSettings::shrink_cells,
                     "Refit when a side has this many spare cells.")
      .def_readwrite("iso", &DensityFieldSettings::iso, "Iso-value, fraction of rest density.")
      .def_readwrite("mode", &DensityFieldSettings::mode, "DensityUpdateMode.")
      .def_readwrite("move_tolerance", &DensityFieldSettings::move_tolerance,
                     "Incremental modes: moves in dx, weights relative.")
      .def_readwrite("iso_band", &DensityFieldSettings::iso_band, "Mode NEAR_ISO: the band.")
      .def_readwrite("full_every", &DensityFieldSettings::full_every,
                     "Mode NEAR_ISO: a full pass every this many updates.");

  py::class_<SurfaceSettings>(m, "SurfaceSettings", "The organ surface's settings (\"surface\").")
      .def(py::init<>(), "The defaults: density field, resolution 20, face offset, VTP.")
      .def_readwrite("field", &SurfaceSettings::field, "SurfaceField.")
      .def_readwrite("density", &SurfaceSettings::density, "DensityFieldSettings (edit in place).")
      .def_readwrite("face_offset", &SurfaceSettings::face_offset,
                     "Move the iso-surface out onto the material face.")
      .def_readwrite("update_every", &SurfaceSettings::update_every,
                     "Runs: steps between updates (0: at output frames).")
      .def_readwrite("formats", &SurfaceSettings::formats,
                     "MeshFormats a run writes per frame (a list copy).")
      .def(
          "validate", [](const SurfaceSettings& s) { validate(s); },
          "Raises ValueError naming the field and value when not usable.");

  py::class_<TriangleMesh>(m, "TriangleMesh", R"(An indexed triangle mesh (the organ surface).

vertices (n, 3) float64, normals (n, 3) float64 (unit, outward) and triangles (m, 3) int32
(counter-clockwise seen from outside) are writable VIEWS of the mesh's memory.)")
      .def(py::init<>(), "An empty mesh.")
      .def(py::init([](const py::object& vertices, const py::object& triangles,
                       const py::object& normals) {
             TriangleMesh mesh;
             mesh.vertices = to_vec3(vertices, "vertices", -1);
             mesh.normals =
                 !normals.is_none()
                     ? to_vec3(normals, "normals", static_cast<py::ssize_t>(mesh.vertices.size()))
                     : std::vector<Vec3>(mesh.vertices.size(), Vec3::Zero());
             auto t =
                 py::array_t<Index, py::array::c_style | py::array::forcecast>::ensure(triangles);
             if (!t || t.ndim() != 2 || t.shape(1) != 3)
               throw std::invalid_argument("triangles: expected an (m, 3) integer array");
             mesh.triangles.resize(static_cast<std::size_t>(t.shape(0)));
             for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
               for (std::size_t k = 0; k < 3; ++k) mesh.triangles[i][k] = t.data()[3 * i + k];
             return mesh;
           }),
           py::arg("vertices"), py::arg("triangles"), py::arg("normals") = py::none(),
           "A mesh of (n, 3) vertices, (m, 3) triangles and optional (n, 3) normals (copied).")
      .def_property_readonly(
          "vertices",
          [](py::object self) {
            return vec3_view(self.cast<TriangleMesh&>().vertices, self, true);
          },
          "(n, 3) float64 VIEW of the vertices.")
      .def_property_readonly(
          "normals",
          [](py::object self) { return vec3_view(self.cast<TriangleMesh&>().normals, self, true); },
          "(n, 3) float64 VIEW of the unit outward vertex normals.")
      .def_property_readonly(
          "triangles",
          [](py::object self) {
            return triangles_view(self.cast<TriangleMesh&>().triangles, self, true);
          },
          "(m, 3) int32 VIEW of the vertex indices of each triangle.")
      .def(
          "__repr__",
          [](const TriangleMesh& t) {
            return "<sphcut.TriangleMesh: " + std::to_string(t.vertices.size()) + " vertices, " +
                   std::to_string(t.triangles.size()) + " triangles>";
          },
          "Short description.");

  py::class_<MeshComponent>(m, "MeshComponent", "Triangles connected through shared edges.")
      .def_readonly("triangles", &MeshComponent::triangles, "Triangles in it.")
      .def_readonly("area", &MeshComponent::area, "Its area.")
      .def_readonly("volume", &MeshComponent::volume, "Signed enclosed volume (closed ones).");
  py::class_<MeshAnalysis>(m, "MeshAnalysis", "Topology and geometry of a triangle mesh.")
      .def_readonly("vertices", &MeshAnalysis::vertices, "Vertices some triangle uses.")
      .def_readonly("edges", &MeshAnalysis::edges, "Undirected edges.")
      .def_readonly("triangles", &MeshAnalysis::triangles, "Triangles.")
      .def_readonly("boundary_edges", &MeshAnalysis::boundary_edges, "Edges in one triangle.")
      .def_readonly("non_manifold_edges", &MeshAnalysis::non_manifold_edges,
                    "Edges in more than two triangles.")
      .def_readonly("closed_manifold", &MeshAnalysis::closed_manifold,
                    "Every edge in two triangles, every vertex one ring.")
      .def_readonly("consistently_oriented", &MeshAnalysis::consistently_oriented,
                    "Each shared edge traversed once in each direction.")
      .def_readonly("euler_characteristic", &MeshAnalysis::euler_characteristic, "V - E + F.")
      .def_readonly("components", &MeshAnalysis::components, "MeshComponents (a list copy).")
      .def_readonly("area", &MeshAnalysis::area, "Total area.")
      .def_readonly("volume", &MeshAnalysis::volume, "Total enclosed volume.");
  m.def("analyse_mesh", &analyse_mesh, py::arg("mesh"),
        "Connectivity and geometry of a TriangleMesh (normals are not read).");

  py::class_<OrganSurface>(m, "OrganSurface", R"(The organ's surface kept up to date.

Marching cubes on the density of the material and hybrid particles at their current
positions, moved out onto the material face; the incremental modes of the settings carry
history between updates, so keep one OrganSurface per simulation.)")
      .def(py::init<const SurfaceSettings&, Real>(), py::arg("settings"), py::arg("spacing"),
           "A surface for a body of lattice spacing dx (Model.spacing).")
      .def(
          "update",
          [](OrganSurface& o, const Model& mo, const State& s) {
            check_matches(mo, s);
            return o.update(mo, s);
          },
          py::arg("model"), py::arg("state"), py::return_value_policy::copy,
          "Recomputes the surface of the state; returns it as a new TriangleMesh (a copy).")
      .def_property_readonly(
          "mesh", [](const OrganSurface& o) { return o.mesh(); },
          "The latest surface (a TriangleMesh copy).")
      .def_property_readonly("has_mesh", &OrganSurface::has_mesh, "Whether update() ran.")
      .def_property_readonly("face_offset", &OrganSurface::face_offset,
                             "How far vertices are moved out (0 when off).")
      .def_property_readonly("update_count", &OrganSurface::update_count, "Updates so far.")
      .def_property_readonly("settings", &OrganSurface::settings, "SurfaceSettings.");

  m.def(
      "extract_surface",
      [](const Model& mo, const State& s, std::optional<SurfaceSettings> settings) {
        check_matches(mo, s);
        OrganSurface organ(settings.value_or(SurfaceSettings{}), mo.lattice.body.spacing);
        TriangleMesh mesh = organ.update(mo, s);
        return mesh_arrays(std::move(mesh));
      },
      py::arg("model"), py::arg("state"), py::arg("settings") = py::none(),
      "The organ surface of a state as (V, F): V (n, 3) float64 vertices, F (m, 3) int32 "
      "triangles (counter-clockwise from outside). settings: SurfaceSettings (default: the "
      "scene defaults; pass scene.surface for a scene's).");
}

}  // namespace sphcut::python
