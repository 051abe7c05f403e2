#pragma once
// Scene files (JSON, docs/scene-format.md) parsed and validated into plain data.
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sphcut/core/boundary.hpp"
#include "sphcut/core/clamp.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/instruments/instrument.hpp"
#include "sphcut/instruments/penetrating_scalpel.hpp"
#include "sphcut/io/mesh_import.hpp"
#include "sphcut/shape/region.hpp"
#include "sphcut/surface/organ_surface.hpp"

namespace sphcut {

// A named point whose displacement is recorded (snapped to the nearest material particle).
struct Probe {
  std::string name;
  Vec3 position = Vec3::Zero();
};

// A scripted scalpel (scene key "cutting"): how it cuts and the path its blade follows.
struct SceneCutting {
  CuttingSettings settings;
  ScalpelPath path;
  // Scene key "cutting.penetration": the blade pushes before it cuts (thesis 7.3); none: it
  // cuts wherever it meets the body, as the thesis's.
  std::optional<PenetrationSettings> penetration;
};

// A clamp (scene key "clamps"): the particles of a region held to a prescribed motion.
struct SceneClamp {
  std::string name;
  Region region;
  PrescribedMotion motion;
};

// An instrument (scene key "instruments"): a blunt probe or a grasper, its shape at rest
// and its translation over time; a grasper closes at close_time and opens at open_time.
enum class InstrumentKind : std::uint8_t { Probe, Grasper };
struct SceneInstrument {
  std::string name;
  InstrumentKind kind = InstrumentKind::Probe;
  Capsule shape;
  InstrumentPath path;
  Real close_time = 0;                                     // graspers
  Real open_time = std::numeric_limits<Real>::infinity();  // graspers; infinity: never
};

// Where a mesh body came from (scene key "body.mesh"); the sampled body is model.body.
struct SceneBodyMesh {
  std::filesystem::path file;  // as resolved against the scene's directory
  MeshPlacement placement;
};

struct Scene {
  std::string name = "scene";
  std::string description;
  ModelSpec model;
  AffineField initial_displacement;  // d at t = 0 on material particles
  Real dt = 0.01;
  std::int64_t steps = 1000;
  IntegratorSettings integrator;
  std::int64_t output_interval = 10;  // steps between .vtu frames; 0: first and last only
  std::vector<Probe> probes;
  std::optional<SceneCutting> cutting;  // none: the body is not cut
  // The organ surface written at every output frame (scene key "surface"); none: no surface.
  std::optional<SurfaceSettings> surface;
  std::optional<SceneBodyMesh> body_mesh;  // none: a box body
  std::vector<SceneClamp> clamps;
  std::vector<SceneInstrument> instruments;
  // What mesh paths were resolved against: parse_scene's base_directory made absolute
  // (checkpoints store it, so that a resumed run finds the meshes from anywhere).
  std::filesystem::path base_directory = ".";
};

// Thrown for any malformed scene; what() names the key path and the offending value,
// e.g. "scene: material.poisson_ratio = 0.5: Poisson's ratio must be < 0.5 ...".
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Mesh files named in the scene ("body.mesh", clamp regions) are read relative to
// base_directory (load_scene: the scene file's directory); an absolute path as it is.
Scene parse_scene(std::string_view json_text);
Scene parse_scene(std::string_view json_text, const std::filesystem::path& base_directory);
Scene load_scene(const std::filesystem::path& path);
Scene default_scene();

}  // namespace sphcut
