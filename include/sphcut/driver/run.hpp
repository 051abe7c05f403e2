#pragma once
// Runs a scene headless: the loop behind `sphcut run`, with its outputs
// (particles_NNNNNN.vtu + particles.pvd, probes.csv, summary.json), all written atomically.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

struct RunOptions {
  std::filesystem::path output_directory = "out";
  std::optional<std::int64_t> steps;  // overrides the scene's
  int threads = 0;                    // 0: the OpenMP default
  bool force = false;                 // run even with dt above the stability limit
  // Called after every step (for progress display); may be empty.
  std::function<void(std::int64_t step, std::int64_t total)> progress;
};

enum class RunStatus { Completed, Diverged };

struct RunSummary {
  RunStatus status = RunStatus::Completed;
  std::string message;  // why it diverged
  std::int64_t steps = 0;
  Real simulated_time = 0;
  Real wall_time = 0;  // seconds
  Index material_particles = 0;
  Index ghost_particles = 0;
  Real max_displacement = 0;
  Real kinetic_energy = 0;
  Real elastic_energy = 0;
  StabilityEstimate stability;
  int frames = 0;
};

// Refusals before the first step (dt above the limit, unusable output directory).
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What `sphcut info` prints.
struct SceneInfo {
  Index material_particles = 0;
  Index ghost_particles = 0;
  std::size_t pairs = 0;
  std::size_t model_bytes = 0;
  std::size_t state_bytes = 0;
  StabilityEstimate stability;
};

SceneInfo describe(const Scene& scene);

// The initial state of a scene: its initial displacement on the material particles.
State initial_state(const Model& model, const Scene& scene);

// The material particle nearest to a point (probes snap to it).
Index nearest_material_particle(const Model& model, const Vec3& point);

RunSummary run_scene(const Scene& scene, const RunOptions& options);

}  // namespace sphcut
