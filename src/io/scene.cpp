#include "sphcut/io/scene.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>

#include "json_fields.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/shape/mesh_body.hpp"

namespace sphcut {
namespace {

using nlohmann::json;

using namespace json_fields;  // NOLINT: the field readers are this file's vocabulary

// A constant [dx, dy, dz] or an affine field {"gradient": rows, "offset": [..]}.
AffineField displacement(const json& v, const std::string& path) {
  AffineField field;
  if (v.is_array()) {
    field.offset = vec3(v, path);
    return field;
  }
  if (!v.is_object())
    fail(path, v, "expected an array of 3 numbers or an object with \"gradient\" and \"offset\"");
  const Object o(v, path, {"gradient", "offset"});
  if (const json* g = o.find("gradient")) field.gradient = mat3_rows(*g, o.path("gradient"));
  if (const json* c = o.find("offset")) field.offset = vec3(*c, o.path("offset"));
  return field;
}

void parse_material(const json& v, Material& m) {
  const Object o(v, "material",
                 {"youngs_modulus", "poisson_ratio", "relaxation_time", "density", "model"});
  if (const json* x = o.find("youngs_modulus"))
    m.youngs_modulus = number(*x, o.path("youngs_modulus"));
  if (const json* x = o.find("poisson_ratio"))
    m.poisson_ratio = number(*x, o.path("poisson_ratio"));
  if (const json* x = o.find("relaxation_time"))
    m.relaxation_time = number(*x, o.path("relaxation_time"));
  if (const json* x = o.find("density")) m.density = number(*x, o.path("density"));
  if (const json* x = o.find("model"))
    m.model = choice<MaterialModel>(*x, o.path("model"),
                                    {{"linear", MaterialModel::Linear},
                                     {"corotational", MaterialModel::Corotational},
                                     {"neo_hookean", MaterialModel::NeoHookean}});
}

// Largest mesh file read (a scene names it; fuzzed scenes must not read devices or more).
constexpr std::uintmax_t max_mesh_file_bytes = 256u << 20;

// A mesh file named at `path`, read relative to `base`, placed by the sibling keys "scale",
// "rotate_degrees" and "translate" of `o`.
TriangleMesh scene_mesh(const json& file_value, const std::string& path,
                        const std::filesystem::path& base, const Object& o,
                        std::filesystem::path& resolved, MeshPlacement& placement) {
  const std::filesystem::path file = string(file_value, path);
  resolved = file.is_absolute() ? file : base / file;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(resolved, ec))
    fail(path, file_value, "no such mesh file (" + resolved.string() + ")");
  if (std::filesystem::file_size(resolved, ec) > max_mesh_file_bytes)
    fail(path, file_value, "mesh file larger than 256 MiB");
  if (const json* x = o.find("scale")) {
    placement.scale = number(*x, o.path("scale"));
    if (!(placement.scale > 0)) fail(o.path("scale"), *x, "must be > 0");
  }
  if (const json* x = o.find("rotate_degrees"))
    placement.rotate_degrees = vec3(*x, o.path("rotate_degrees"));
  if (const json* x = o.find("translate")) placement.translate = vec3(*x, o.path("translate"));
  try {
    return place_mesh(read_mesh_file(resolved), placement);
  } catch (const std::exception& e) {
    fail(path, file_value, e.what());
  }
}

// A body sampled from a mesh: "mesh", "spacing" and the placement keys.
void parse_mesh_body(const Object& o, const json& v, const std::filesystem::path& base, Scene& s) {
  for (const char* key : {"particles", "extent", "origin"})
    if (o.find(key) != nullptr)
      fail("body", v, std::string("a body with \"mesh\" takes no \"") + key + "\"");
  const Real spacing = number(o.require("spacing"), o.path("spacing"));
  if (!(spacing > 0)) fail(o.path("spacing"), o.require("spacing"), "must be > 0");
  SceneBodyMesh mesh;
  const TriangleMesh placed =
      scene_mesh(*o.find("mesh"), o.path("mesh"), base, o, mesh.file, mesh.placement);
  // Bounded before sampling: the winding number costs points x triangles.
  Vec3 lo = Vec3::Constant(std::numeric_limits<Real>::infinity()), hi = -lo;
  for (const Vec3& x : placed.vertices) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  if (!placed.vertices.empty() && ((hi - lo) / spacing).array().ceil().prod() > 2e7)
    fail(o.path("spacing"), o.require("spacing"),
         "the mesh's bounding box holds more than 2e7 lattice points at this spacing");
  try {
    s.model.body =
        sample_mesh_body(placed, spacing, o.path("mesh") + " (" + mesh.file.string() + ")");
  } catch (const std::invalid_argument& e) {
    fail(std::string("body.mesh: ") + e.what());
  }
  s.body_mesh = std::move(mesh);
}

// Returns the key path the counts came from, for errors found after validation.
std::string parse_body(const json& v, const std::filesystem::path& base, Scene& s) {
  BoxBody& body = s.model.body;
  const Object o(
      v, "body",
      {"particles", "extent", "spacing", "origin", "mesh", "scale", "rotate_degrees", "translate"});
  if (o.find("mesh") != nullptr) {
    parse_mesh_body(o, v, base, s);
    return "body";
  }
  for (const char* key : {"scale", "rotate_degrees", "translate"})
    if (o.find(key) != nullptr)
      fail("body", v, std::string("\"") + key + "\" places a mesh; this body has no \"mesh\"");
  const json* particles = o.find("particles");
  const json* extent = o.find("extent");
  if ((particles == nullptr) == (extent == nullptr))
    fail("body", v, "give exactly one of \"particles\" and \"extent\"");
  body.spacing = number(o.require("spacing"), o.path("spacing"));
  if (const json* x = o.find("origin")) body.origin = vec3(*x, o.path("origin"));
  constexpr auto max_count = std::numeric_limits<Index>::max();

  if (particles != nullptr) {
    const std::string path = o.path("particles");
    array(*particles, path, 3, "an array of 3 positive integers");
    for (std::size_t i = 0; i < 3; ++i) {
      const std::string p = indexed(path, i);
      const std::int64_t n = integer((*particles)[i], p);
      if (n < 1) fail(p, (*particles)[i], "must be >= 1 (a body needs a particle along each axis)");
      if (n > max_count) fail(p, (*particles)[i], "too many particles");
      body.counts[i] = static_cast<Index>(n);
    }
    return path;
  }

  const std::string path = o.path("extent");
  const Vec3 length = vec3(*extent, path);
  // Checked here, not left to validate(): the counts are divided by it.
  if (!(body.spacing > 0)) fail(o.path("spacing"), o.require("spacing"), "must be > 0");
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string p = indexed(path, i);
    const Real l = length[static_cast<Eigen::Index>(i)];
    if (!(l > 0)) fail(p, (*extent)[i], "must be > 0");
    const Real ratio = l / body.spacing;
    if (ratio > max_count) fail(p, (*extent)[i], "too many particles");
    const Real whole = std::round(ratio);
    if (whole < 1 || std::abs(ratio - whole) > 1e-9 * ratio)
      fail(p, (*extent)[i],
           "not a whole number of spacings (" + show(l) + " / " + show(body.spacing) + " = " +
               show(ratio) + ")");
    body.counts[i] = static_cast<Index>(whole);
  }
  return path;
}

void parse_boundaries(const json& v, BoxBoundaries& b) {
  const Object o(v, "boundaries", {"-x", "+x", "-y", "+y", "-z", "+z"});
  for (int f = 0; f < face_count; ++f) {
    const json* face = o.find(face_name(f));
    if (face == nullptr) continue;
    const std::string path = o.path(face_name(f));
    const Object fo(*face, path, {"type", "displacement"});
    FaceCondition& c = b.faces[static_cast<std::size_t>(f)];
    if (const json* t = fo.find("type"))
      c.type = choice<FaceType>(
          *t, fo.path("type"), {{"fixed", FaceType::Fixed}, {"stress_free", FaceType::StressFree}});
    if (const json* d = fo.find("displacement")) {
      if (c.type != FaceType::Fixed)
        fail(fo.path("displacement"), *d,
             "only a face of type \"fixed\" takes a displacement (this one is stress_free)");
      c.displacement = displacement(*d, fo.path("displacement"));
    }
  }
}

// time.solver: the linear solver of the implicit integrators.
void parse_solver(const json& v, const std::string& path, SolverSettings& solver) {
  const Object o(v, path, {"method", "tolerance", "max_iterations", "preconditioner"});
  if (const json* x = o.find("preconditioner"))
    solver.preconditioner =
        choice<PreconditionerKind>(*x, o.path("preconditioner"),
                                   {{"block_jacobi", PreconditionerKind::BlockJacobi},
                                    {"incomplete_cholesky", PreconditionerKind::IncompleteCholesky},
                                    {"cholesky", PreconditionerKind::Cholesky},
                                    {"multigrid", PreconditionerKind::Multigrid}});
  if (const json* x = o.find("method"))
    solver.method = choice<KrylovMethod>(*x, o.path("method"),
                                         {{"auto", KrylovMethod::Automatic},
                                          {"cg", KrylovMethod::ConjugateGradient},
                                          {"bicgstab", KrylovMethod::BiCgStab}});
  if (const json* x = o.find("tolerance")) {
    solver.tolerance = number(*x, o.path("tolerance"));
    // Below 1e-14 the residual cannot get: round-off of |b| is about 1e-16 per entry.
    if (!(solver.tolerance >= 1e-14 && solver.tolerance < 1))
      fail(o.path("tolerance"), *x, "must lie in [1e-14, 1) (relative residual)");
  }
  if (const json* x = o.find("max_iterations")) {
    const std::int64_t n = integer(*x, o.path("max_iterations"));
    if (n < 1 || n > 100000) fail(o.path("max_iterations"), *x, "must lie in [1, 100000]");
    solver.max_iterations = static_cast<int>(n);
  }
}

void parse_time(const json& v, Scene& s) {
  const Object o(v, "time", {"dt", "steps", "integrator", "startup", "solver"});
  if (const json* x = o.find("dt")) {
    s.dt = number(*x, o.path("dt"));
    if (!(s.dt > 0)) fail(o.path("dt"), *x, "must be > 0");
  }
  if (const json* x = o.find("steps")) {
    s.steps = integer(*x, o.path("steps"));
    if (s.steps < 0) fail(o.path("steps"), *x, "must be >= 0");
  }
  if (const json* x = o.find("integrator"))
    s.integrator.kind = choice<IntegratorKind>(*x, o.path("integrator"),
                                               {{"beeman", IntegratorKind::Beeman},
                                                {"euler_cromer", IntegratorKind::EulerCromer},
                                                {"backward_euler", IntegratorKind::BackwardEuler},
                                                {"newmark", IntegratorKind::Newmark}});
  if (const json* x = o.find("startup"))
    s.integrator.startup = choice<StartupKind>(
        *x, o.path("startup"),
        {{"euler_cromer", StartupKind::EulerCromer}, {"extrapolated", StartupKind::Extrapolated}});
  if (const json* x = o.find("solver")) {
    if (!is_implicit(s.integrator.kind))
      fail(o.path("solver"), *x,
           "only the implicit integrators (\"backward_euler\", \"newmark\") take a solver");
    parse_solver(*x, o.path("solver"), s.integrator.solver);
  }
}

void parse_probes(const json& v, std::vector<Probe>& probes) {
  if (!v.is_array()) fail("probes", v, "expected an array of {\"name\", \"position\"}");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Object o(v[i], indexed("probes", i), {"name", "position"});
    Probe p;
    const json& name = o.require("name");
    p.name = string(name, o.path("name"));
    if (p.name.empty()) fail(o.path("name"), name, "must not be empty");
    for (std::size_t k = 0; k < probes.size(); ++k)
      if (probes[k].name == p.name)
        fail(o.path("name"), name, "duplicate probe name (also " + indexed("probes", k) + ")");
    p.position = vec3(o.require("position"), o.path("position"));
    probes.push_back(std::move(p));
  }
}

// The surface's core checks name DensityFieldSettings fields or SurfaceSettings fields;
// the scene nests the update schedule under "update".
[[noreturn]] void fail_surface(std::string core_message) {
  const std::string prefix = "DensityFieldSettings.";
  if (core_message.rfind(prefix, 0) == 0) core_message = core_message.substr(prefix.size());
  for (const char* field : {"mode", "move_tolerance", "iso_band", "full_every"})
    if (core_message.rfind(std::string(field) + " ", 0) == 0) {
      core_message = "update." + core_message;
      break;
    }
  if (core_message.rfind("update_every ", 0) == 0)
    core_message = "update.every" + core_message.substr(12);
  fail("surface." + core_message);
}

bool boolean(const json& v, const std::string& path) {
  if (!v.is_boolean()) fail(path, v, "expected true or false");
  return v.get<bool>();
}

SurfaceSettings parse_surface(const json& v) {
  const Object o(v, "surface",
                 {"formats", "field", "kernel", "support_ratio", "iso", "resolution", "face_offset",
                  "update"});
  SurfaceSettings s;
  DensityFieldSettings& d = s.density;
  if (const json* x = o.find("field"))
    s.field = choice<SurfaceField>(
        *x, o.path("field"),
        {{"density", SurfaceField::Density}, {"volume_fraction", SurfaceField::VolumeFraction}});
  if (const json* x = o.find("formats")) {
    const std::string path = o.path("formats");
    if (!x->is_array() || x->empty())
      fail(path, *x, "expected a non-empty array of \"vtp\", \"obj\", \"ply\"");
    s.formats.clear();
    for (std::size_t i = 0; i < x->size(); ++i) {
      const MeshFormat f = choice<MeshFormat>(
          (*x)[i], indexed(path, i),
          {{"vtp", MeshFormat::Vtp}, {"obj", MeshFormat::Obj}, {"ply", MeshFormat::Ply}});
      if (std::find(s.formats.begin(), s.formats.end(), f) != s.formats.end())
        fail(indexed(path, i), (*x)[i], "listed twice");
      s.formats.push_back(f);
    }
  }
  if (const json* x = o.find("kernel"))
    d.kernel = choice<DisplayKernelKind>(
        *x, o.path("kernel"), {{"cone", DisplayKernelKind::Cone}, {"m5", DisplayKernelKind::M5}});
  if (const json* x = o.find("support_ratio"))
    d.support_ratio = number(*x, o.path("support_ratio"));
  if (const json* x = o.find("iso")) d.iso = number(*x, o.path("iso"));
  if (const json* x = o.find("resolution")) {
    const std::int64_t n = integer(*x, o.path("resolution"));
    // 512 cells across a cube make a grid of about 2^27 points (1 GiB of values): beyond
    // that an update takes seconds, and the grid would soon pass the 2^28-point limit.
    if (n < 1 || n > 512) fail(o.path("resolution"), *x, "must be in [1, 512]");
    d.resolution = static_cast<Index>(n);
  }
  if (const json* x = o.find("face_offset")) s.face_offset = boolean(*x, o.path("face_offset"));
  if (const json* x = o.find("update")) {
    const Object u(*x, o.path("update"),
                   {"every", "mode", "move_tolerance", "iso_band", "full_every"});
    if (const json* e = u.find("every")) {
      s.update_every = integer(*e, u.path("every"));
      if (s.update_every < 0) fail(u.path("every"), *e, "must be >= 0");
    }
    if (const json* m = u.find("mode"))
      d.mode = choice<DensityUpdateMode>(*m, u.path("mode"),
                                         {{"full", DensityUpdateMode::Full},
                                          {"moved_particles", DensityUpdateMode::MovedParticles},
                                          {"near_iso", DensityUpdateMode::NearIso}});
    if (const json* m = u.find("move_tolerance"))
      d.move_tolerance = number(*m, u.path("move_tolerance"));
    if (const json* m = u.find("iso_band")) d.iso_band = number(*m, u.path("iso_band"));
    if (const json* m = u.find("full_every")) {
      const std::int64_t n = integer(*m, u.path("full_every"));
      if (n < 1 || n > std::numeric_limits<Index>::max())
        fail(u.path("full_every"), *m, "must be >= 1");
      d.full_every = static_cast<Index>(n);
    }
  }
  try {
    validate(s);
    // The face offset needs an iso-value the kernel's density reaches.
    if (s.face_offset) planar_face_offset(d.kernel, d.support_ratio, 1.0, d.iso);
  } catch (const std::invalid_argument& e) {
    fail_surface(e.what());
  }
  return s;
}

// The JSON value at a key path such as "cutting.path[1].edge", or nullptr when the path
// does not lead anywhere (used to show the value the file gave when the core refuses one).
const json* value_at(const json& root, std::string_view path) {
  const json* v = &root;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      if (close == path.npos || !v->is_array()) return nullptr;
      std::size_t k = 0;
      for (std::size_t c = i + 1; c < close; ++c) {
        if (path[c] < '0' || path[c] > '9') return nullptr;
        k = 10 * k + static_cast<std::size_t>(path[c] - '0');
      }
      if (k >= v->size()) return nullptr;
      v = &(*v)[k];
      i = close + 1;
      continue;
    }
    if (path[i] == '.') ++i;
    const std::size_t end = std::min(path.find_first_of(".[", i), path.size());
    if (!v->is_object()) return nullptr;
    const auto it = v->find(path.substr(i, end - i));
    if (it == v->end()) return nullptr;
    v = &*it;
    i = end;
  }
  return v;
}

// Rethrows a core message "FIELD = VALUE: REQUIREMENT" about the cutting section with the
// scene's key path (the core says "scalpel.path[2].time" or "blade.length") and the value
// as the file wrote it (the core sees the edges normalised).
[[noreturn]] void fail_cutting(const json& root, const std::string& core_message) {
  const auto eq = core_message.find(" = ");
  if (eq == std::string::npos) fail("cutting: " + core_message);
  std::string field = core_message.substr(0, eq);
  if (field.rfind("scalpel.", 0) == 0) field = field.substr(8);
  const std::string path = join("cutting", field);
  const std::string rest = core_message.substr(eq + 3);
  const auto colon = rest.find(": ");
  if (const json* v = value_at(root, path); v != nullptr && colon != std::string::npos)
    fail(path, *v, rest.substr(colon + 2));
  fail(path + " = " + rest);
}

// A keyframe's edge direction, normalised. Scaled by its largest component first, so that
// neither a tiny ([1e-200, 0, 0]) nor a huge direction under- or overflows.
Vec3 edge_direction(const json& v, const std::string& path) {
  const Vec3 e = vec3(v, path);
  const Real largest = e.cwiseAbs().maxCoeff();
  if (!(largest > 0)) fail(path, v, "edge direction must be non-zero");
  return (e / largest).normalized();
}

// "cutting.penetration" (docs/shapes.md#scalpel-penetration).
PenetrationSettings parse_penetration(const json& v, const ScalpelPath& path) {
  const Object o(v, "cutting.penetration",
                 {"cutting_direction", "force_threshold", "max_angle_degrees", "push_radius"});
  PenetrationSettings p;
  p.cutting_direction = vec3(o.require("cutting_direction"), o.path("cutting_direction"));
  if (!(p.cutting_direction.cwiseAbs().maxCoeff() > 0))
    fail(o.path("cutting_direction"), *o.find("cutting_direction"), "must be non-zero");
  p.force_threshold = number(o.require("force_threshold"), o.path("force_threshold"));
  if (!(p.force_threshold > 0))
    fail(o.path("force_threshold"), *o.find("force_threshold"), "must be > 0 (a force)");
  if (const json* x = o.find("max_angle_degrees")) {
    p.max_angle_degrees = number(*x, o.path("max_angle_degrees"));
    if (!(p.max_angle_degrees > 0 && p.max_angle_degrees < 90))
      fail(o.path("max_angle_degrees"), *x, "must lie in (0, 90)");
  }
  if (const json* x = o.find("push_radius")) {
    p.push_radius = number(*x, o.path("push_radius"));
    if (p.push_radius < 0) fail(o.path("push_radius"), *x, "must be >= 0 (0: half the spacing)");
  }
  for (std::size_t i = 0; i < path.keyframes.size(); ++i) {
    const ScalpelKeyframe& k = path.keyframes[i];
    try {
      cutting_direction_at(p, BladePose{k.tip, k.edge});
    } catch (const std::invalid_argument&) {
      fail(o.path("cutting_direction"), *o.find("cutting_direction"),
           "is parallel to the edge of cutting.path[" + std::to_string(i) +
               "] (it must point across the edge, the way the sharp side faces)");
    }
  }
  return p;
}

SceneCutting parse_cutting(const json& v) {
  const Object o(v, "cutting", {"method", "positions", "blade", "path", "penetration"});
  SceneCutting c;
  if (const json* x = o.find("method"))
    c.settings.method = choice<CutMethod>(
        *x, o.path("method"), {{"split", CutMethod::Split}, {"convert", CutMethod::Convert}});
  if (const json* x = o.find("positions"))
    c.settings.positions = choice<CutPositions>(
        *x, o.path("positions"),
        {{"reference", CutPositions::Reference}, {"current", CutPositions::Current}});
  const Object blade(o.require("blade"), o.path("blade"), {"length"});
  c.settings.blade.length = number(blade.require("length"), blade.path("length"));

  const std::string path = o.path("path");
  const json& keys = o.require("path");
  if (!keys.is_array())
    fail(path, keys, "expected an array of keyframes {\"time\", \"tip\", \"edge\"}");
  // One keyframe would be a blade that never moves: a split needs motion to sweep a cut
  // surface, so it would cut nothing. A resting blade is two keyframes with the same pose.
  if (keys.size() < 2)
    fail(path, keys,
         "needs at least 2 keyframes, has " + std::to_string(keys.size()) +
             " (the blade must move to cut; for a blade at rest give two keyframes with the "
             "same tip and edge)");
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const Object k(keys[i], indexed(path, i), {"time", "tip", "edge"});
    ScalpelKeyframe key;
    key.time = number(k.require("time"), k.path("time"));
    key.tip = vec3(k.require("tip"), k.path("tip"));
    key.edge = edge_direction(k.require("edge"), k.path("edge"));
    c.path.keyframes.push_back(key);
  }
  if (const json* x = o.find("penetration")) c.penetration = parse_penetration(*x, c.path);
  return c;
}

Region parse_region(const json& v, const std::string& path, const std::filesystem::path& base) {
  const Object o(v, path, {"box", "sphere", "half_space", "mesh"});
  if (v.size() != 1)
    fail(path, v, "give exactly one of \"box\", \"sphere\", \"half_space\" and \"mesh\"");
  Region region;
  if (const json* x = o.find("box")) {
    const Object b(*x, o.path("box"), {"min", "max"});
    region =
        BoxRegion{vec3(b.require("min"), b.path("min")), vec3(b.require("max"), b.path("max"))};
  } else if (const json* y = o.find("sphere")) {
    const Object b(*y, o.path("sphere"), {"centre", "radius"});
    region = SphereRegion{vec3(b.require("centre"), b.path("centre")),
                          number(b.require("radius"), b.path("radius"))};
  } else if (const json* z = o.find("half_space")) {
    const Object b(*z, o.path("half_space"), {"point", "normal"});
    region = HalfSpaceRegion{vec3(b.require("point"), b.path("point")),
                             vec3(b.require("normal"), b.path("normal"))};
  } else {
    const json& m = *o.find("mesh");
    const Object b(m, o.path("mesh"), {"file", "scale", "rotate_degrees", "translate"});
    std::filesystem::path resolved;
    MeshPlacement placement;
    MeshRegion mesh;
    mesh.mesh = scene_mesh(b.require("file"), b.path("file"), base, b, resolved, placement);
    mesh.name = b.path("file") + " (" + resolved.string() + ")";
    region = std::move(mesh);
  }
  try {
    validate(region, path);
  } catch (const std::invalid_argument& e) {
    fail(path, v, e.what());
  }
  return region;
}

PrescribedMotion parse_motion(const json& v, const std::string& path) {
  const Object o(v, path, {"constant", "affine", "rigid"});
  if (v.size() != 1) fail(path, v, "give exactly one of \"constant\", \"affine\" and \"rigid\"");
  PrescribedMotion m;
  if (const json* x = o.find("constant")) {
    m.affine.front().field.offset = vec3(*x, o.path("constant"));
  } else if (const json* y = o.find("affine")) {
    const std::string p = o.path("affine");
    if (!y->is_array() || y->empty())
      fail(p, *y, "expected an array of keyframes {\"time\", \"displacement\"}");
    m.affine.clear();
    for (std::size_t i = 0; i < y->size(); ++i) {
      const Object k((*y)[i], indexed(p, i), {"time", "displacement"});
      m.affine.push_back({number(k.require("time"), k.path("time")),
                          displacement(k.require("displacement"), k.path("displacement"))});
    }
  } else {
    const json& r = *o.find("rigid");
    const Object b(r, o.path("rigid"), {"pivot", "keyframes"});
    m.kind = MotionKind::Rigid;
    if (const json* pv = b.find("pivot")) m.pivot = vec3(*pv, b.path("pivot"));
    const json& keys = b.require("keyframes");
    const std::string p = b.path("keyframes");
    if (!keys.is_array() || keys.empty())
      fail(p, keys, "expected an array of keyframes {\"time\", \"translate\", \"rotate_degrees\"}");
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const Object k(keys[i], indexed(p, i), {"time", "translate", "rotate_degrees"});
      RigidKeyframe key;
      key.time = number(k.require("time"), k.path("time"));
      if (const json* t = k.find("translate")) key.translation = vec3(*t, k.path("translate"));
      if (const json* t = k.find("rotate_degrees"))
        key.rotation_vector = vec3(*t, k.path("rotate_degrees")) * (3.14159265358979323846 / 180);
      m.rigid.push_back(key);
    }
  }
  try {
    validate(m, path);
  } catch (const std::invalid_argument& e) {
    fail(path, v, e.what());
  }
  return m;
}

void parse_clamps(const json& v, const std::filesystem::path& base, std::vector<SceneClamp>& out) {
  if (!v.is_array())
    fail("clamps", v, "expected an array of clamps {\"name\", \"region\", \"motion\"}");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string path = indexed("clamps", i);
    const Object o(v[i], path, {"name", "region", "motion"});
    SceneClamp c;
    c.name = "clamp" + std::to_string(i);
    if (const json* x = o.find("name")) c.name = string(*x, o.path("name"));
    for (const SceneClamp& earlier : out)
      if (earlier.name == c.name)
        fail(o.path("name"), *o.find("name"), "a second clamp of this name");
    c.region = parse_region(o.require("region"), o.path("region"), base);
    if (const json* x = o.find("motion")) c.motion = parse_motion(*x, o.path("motion"));
    out.push_back(std::move(c));
  }
}

// "instruments" (docs/shapes.md#instruments): probes and graspers.
void parse_instruments(const json& v, std::vector<SceneInstrument>& out) {
  if (!v.is_array())
    fail("instruments", v,
         "expected an array of instruments {\"name\", \"type\", \"sphere\" or \"capsule\", "
         "\"path\"}");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string path = indexed("instruments", i);
    const Object o(v[i], path,
                   {"name", "type", "sphere", "capsule", "path", "close_time", "open_time"});
    SceneInstrument s;
    s.kind = choice<InstrumentKind>(
        o.require("type"), o.path("type"),
        {{"probe", InstrumentKind::Probe}, {"grasper", InstrumentKind::Grasper}});
    s.name = std::string(s.kind == InstrumentKind::Probe ? "probe" : "grasper") + std::to_string(i);
    if (const json* x = o.find("name")) {
      s.name = string(*x, o.path("name"));
      if (s.name.empty() || s.name.find_first_of(",\"\n\r") != std::string::npos)
        fail(o.path("name"), *x, "must be non-empty, without commas, quotes or line breaks");
    }
    for (const SceneInstrument& earlier : out)
      if (earlier.name == s.name)
        fail(o.path("name"), *o.find("name"), "a second instrument of this name");
    const json* sphere = o.find("sphere");
    const json* capsule = o.find("capsule");
    if ((sphere != nullptr) == (capsule != nullptr))
      fail(path +
           ": give exactly one of \"sphere\" {\"centre\", \"radius\"} and \"capsule\" "
           "{\"a\", \"b\", \"radius\"}");
    std::string radius_path;
    const json* radius = nullptr;
    if (sphere) {
      const Object b(*sphere, o.path("sphere"), {"centre", "radius"});
      s.shape.a = s.shape.b = vec3(b.require("centre"), b.path("centre"));
      radius = &b.require("radius");
      radius_path = b.path("radius");
    } else {
      const Object b(*capsule, o.path("capsule"), {"a", "b", "radius"});
      s.shape.a = vec3(b.require("a"), b.path("a"));
      s.shape.b = vec3(b.require("b"), b.path("b"));
      radius = &b.require("radius");
      radius_path = b.path("radius");
    }
    s.shape.radius = number(*radius, radius_path);
    if (!(s.shape.radius > 0)) fail(radius_path, *radius, "must be > 0");
    if (const json* x = o.find("path")) {
      const std::string p = o.path("path");
      if (!x->is_array() || x->empty())
        fail(p, *x, "expected an array of keyframes {\"time\", \"translate\"}");
      s.path.affine.clear();
      for (std::size_t k = 0; k < x->size(); ++k) {
        const Object key((*x)[k], indexed(p, k), {"time", "translate"});
        AffineKeyframe frame;
        frame.time = number(key.require("time"), key.path("time"));
        frame.field.offset = vec3(key.require("translate"), key.path("translate"));
        if (k > 0 && !(frame.time > s.path.affine.back().time))
          fail(key.path("time"), key.require("time"), "keyframe times must increase");
        s.path.affine.push_back(frame);
      }
    }
    const bool grasper = s.kind == InstrumentKind::Grasper;
    for (const char* key : {"close_time", "open_time"})
      if (!grasper && o.find(key))
        fail(o.path(key), *o.find(key), "only a grasper closes and opens (type \"grasper\")");
    if (grasper) {
      s.close_time = number(o.require("close_time"), o.path("close_time"));
      if (const json* x = o.find("open_time")) {
        s.open_time = number(*x, o.path("open_time"));
        if (!(s.open_time > s.close_time))
          fail(o.path("open_time"), *x, "must be later than close_time = " + show(s.close_time));
      }
    }
    out.push_back(std::move(s));
  }
}

// Checks that need a valid body: done after validate(), which vouches for it.
void check_against_body(const Scene& s, const json& root, const std::string& counts_path) {
  const BoxBody& body = s.model.body;
  double total = 1;
  const Index layers = ghost_layers_for(s.model.smoothing_ratio);
  for (int axis = 0; axis < 3; ++axis)
    total *= static_cast<double>(body.counts[static_cast<std::size_t>(axis)]) + 2.0 * layers;
  if (total > static_cast<double>(std::numeric_limits<Index>::max()))
    fail(counts_path + ": " + show(total) +
         " lattice particles (ghosts included) exceed the particle index range (" +
         std::to_string(std::numeric_limits<Index>::max()) + ")");

  const Vec3 lo = body.origin, hi = body.origin + body.extent();
  const Real slack = 1e-12 * body.extent().maxCoeff();
  for (std::size_t i = 0; i < s.probes.size(); ++i) {
    const Vec3& x = s.probes[i].position;
    if (((x.array() >= lo.array() - slack) && (x.array() <= hi.array() + slack)).all()) continue;
    std::ostringstream box;
    for (Eigen::Index a = 0; a < 3; ++a)
      box << (a ? " x " : "") << "[" << show(lo[a]) << ", " << show(hi[a]) << "]";
    const std::string path = indexed("probes", i) + ".position";
    fail(path, root["probes"][i]["position"], "outside the body " + box.str());
  }
}

// The cutting section against the core's checks and the rest of the scene.
void check_cutting(const Scene& s, const json& root) {
  const SceneCutting& c = *s.cutting;
  try {
    validate(c.settings);
    validate(c.path, c.settings.blade);
  } catch (const std::invalid_argument& e) {
    fail_cutting(root, e.what());
  }
  // split_along refuses these: a traction-free ghost's rule reads particles several layers
  // along its face, so across a cut. Conversion is refused with them too: a face ghost whose
  // rule read a converted particle is relinked to a copy of the nearest one, so the face is
  // no longer traction-free there (and the core tests conversion with the copy rule only).
  // Refused here, with the scene's keys, rather than mid-run.
  const ModelSpec& m = s.model;
  if (m.operator_kind != OperatorKind::Variational &&
      m.boundaries.stress_free_rule == StressFreeRule::TractionFree) {
    const bool rule_given = root.contains("stress_free_rule");
    fail("operator", root.at("operator"),
         "a scene with \"cutting\" cannot use it with stress_free_rule \"traction_free\"" +
             std::string(rule_given ? "" : " (the default)") +
             ": its ghost rules reach across the cut; use operator \"variational\" or "
             "stress_free_rule \"copy\"");
  }
}


Scene scene_of(std::string_view json_text, const std::filesystem::path& base_directory) {
  const json root = json_fields::parse(json_text);
  const Object o(root, "",
                 {"name", "description", "material", "body", "kernel", "operator",
                  "stress_free_rule", "boundaries", "gravity", "initial", "time", "output",
                  "probes", "cutting", "surface", "clamps", "instruments"});
  Scene s;
  {
    std::error_code ec;
    const std::filesystem::path absolute = std::filesystem::absolute(base_directory, ec);
    s.base_directory = ec ? base_directory : absolute.lexically_normal();
  }
  ModelSpec& m = s.model;
  if (const json* x = o.find("name")) s.name = string(*x, "name");
  if (const json* x = o.find("description")) s.description = string(*x, "description");
  if (const json* x = o.find("material")) parse_material(*x, m.material);
  std::string counts_path = "body";
  if (const json* x = o.find("body")) counts_path = parse_body(*x, base_directory, s);
  if (const json* x = o.find("kernel")) {
    const Object k(*x, "kernel", {"smoothing_ratio"});
    if (const json* r = k.find("smoothing_ratio"))
      m.smoothing_ratio = number(*r, k.path("smoothing_ratio"));
  }
  if (const json* x = o.find("operator"))
    m.operator_kind = choice<OperatorKind>(*x, "operator",
                                           {{"corrected", OperatorKind::Corrected},
                                            {"thesis", OperatorKind::Thesis},
                                            {"variational", OperatorKind::Variational}});
  if (const json* x = o.find("stress_free_rule"))
    m.boundaries.stress_free_rule = choice<StressFreeRule>(
        *x, "stress_free_rule",
        {{"traction_free", StressFreeRule::TractionFree}, {"copy", StressFreeRule::Copy}});
  if (const json* x = o.find("boundaries")) parse_boundaries(*x, m.boundaries);
  if (const json* x = o.find("gravity")) m.gravity = vec3(*x, "gravity");
  if (const json* x = o.find("initial")) {
    const Object i(*x, "initial", {"displacement"});
    if (const json* d = i.find("displacement"))
      s.initial_displacement = displacement(*d, i.path("displacement"));
  }
  if (const json* x = o.find("time")) parse_time(*x, s);
  if (const json* x = o.find("output")) {
    const Object out(*x, "output", {"interval"});
    if (const json* n = out.find("interval")) {
      s.output_interval = integer(*n, out.path("interval"));
      if (s.output_interval < 0) fail(out.path("interval"), *n, "must be >= 0");
    }
  }
  if (const json* x = o.find("probes")) parse_probes(*x, s.probes);
  if (const json* x = o.find("cutting")) s.cutting = parse_cutting(*x);
  if (const json* x = o.find("surface")) s.surface = parse_surface(*x);
  if (const json* x = o.find("clamps")) parse_clamps(*x, base_directory, s.clamps);
  if (const json* x = o.find("instruments")) parse_instruments(*x, s.instruments);
  // Instruments hold particles as clamps do (and a pressing scalpel as a probe does).
  if ((!s.instruments.empty() || (s.cutting && s.cutting->penetration)) &&
      is_implicit(s.integrator.kind))
    fail("time.integrator", root.at("time").at("integrator"),
         "instruments and cutting.penetration need an explicit integrator (\"beeman\" or "
         "\"euler_cromer\") for now");

  // Physical ranges are the core's to judge; its field names match our key paths except
  // for the kernel ratio, which the scene nests under "kernel", and the particle counts,
  // which the scene calls "particles" (or derives from "extent").
  try {
    validate(m);
  } catch (const std::invalid_argument& e) {
    std::string what = e.what();
    if (what.rfind("smoothing_ratio", 0) == 0) what = "kernel." + what;
    if (what.rfind("body.counts", 0) == 0) what = counts_path + what.substr(11);
    fail(what);
  }
  check_against_body(s, root, counts_path);
  if (s.cutting) check_cutting(s, root);
  return s;
}

}  // namespace

Scene parse_scene(std::string_view json_text) { return parse_scene(json_text, "."); }

Scene parse_scene(std::string_view json_text, const std::filesystem::path& base_directory) {
  try {
    return scene_of(json_text, base_directory);
  } catch (const FieldError& e) {
    throw SceneError(std::string("scene: ") + e.what());
  }
}

Scene load_scene(const std::filesystem::path& path) {
  const std::string prefix = "scene " + path.string() + ": ";
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw SceneError(prefix + "is a directory");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw SceneError(prefix + "cannot open the file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw SceneError(prefix + "cannot read the file (" + std::strerror(errno) + ")");
  try {
    return parse_scene(text.str(), path.parent_path().empty() ? "." : path.parent_path());
  } catch (const SceneError& e) {
    const std::string_view what = e.what();
    throw SceneError(prefix + std::string(what.substr(what.rfind("scene: ", 0) == 0 ? 7 : 0)));
  }
}

Scene default_scene() { return parse_scene(default_scene_json()); }

}  // namespace sphcut
