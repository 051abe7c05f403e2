#pragma once
// Runs a scene headless: the loop behind `sphcut run`, with its outputs
// (particles_NNNNNN.vtu + particles.pvd, probes.csv, summary.json, checkpoint.bin), all
// written atomically. A run stopped by a blow-up keeps its last good state as
// last_good_checkpoint.bin.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/io/replay.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

struct RunOptions {
  std::filesystem::path output_directory = "out";
  std::optional<std::int64_t> steps;  // overrides the scene's
  int threads = 0;                    // 0: the OpenMP default
  bool force = false;                 // run even with dt above the stability limit
  // Steps between checkpoints (DIR/checkpoint.bin, also written at the last step);
  // 0: none. Unset: none for a new run, the stored interval for a resumed one.
  std::optional<std::int64_t> checkpoint_every;
  // Steps between checks of the total energy against its bound (also checked at frames,
  // checkpoints and the last step); 0: no energy check. A check (the elastic energy
  // evaluates every ghost rule per pair) costs about two steps of the variational operator,
  // four of the corrected one: 2-6 % of the run at 50, 15-30 % at 10. Non-finite values
  // and runaways are checked every step.
  std::int64_t energy_check_interval = 50;
  // Called after every step (for progress display); may be empty.
  std::function<void(std::int64_t step, std::int64_t total)> progress;
  // Called once with the model and state the run ended with (tests compare them); may be
  // empty.
  std::function<void(const Model& model, const State& state)> finished;
};

enum class RunStatus { Completed, Diverged };

// The organ surface of a run (scenes with "surface"): the last one written.
struct SurfaceSummary {
  std::int64_t updates = 0;  // surface updates of this call
  Real seconds = 0;          // time they took
  Index vertices = 0;
  Index triangles = 0;
  Index components = 0;  // connected pieces (a full cut makes two)
  bool closed_manifold = false;
  Real volume = 0;           // enclosed by the surface
  Real material_volume = 0;  // material and hybrid particles times dx^3, for comparison
  Real face_offset = 0;      // how far the iso-surface was moved out onto the material face
};

// The implicit integrators' solves of a run (this call's steps).
struct SolverSummary {
  KrylovMethod method = KrylovMethod::Automatic;  // the latest step's
  bool symmetric = false;                         // the latest operator measured symmetric
  Real asymmetry = 0;                             // its relative asymmetry
  std::int64_t solves = 0;
  std::int64_t iterations_total = 0;
  int iterations_max = 0;
  Real residual_max = 0;         // largest relative residual a step ended with
  std::int64_t unconverged = 0;  // steps whose solve stopped at max_iterations (or broke down)
  PreconditionerKind preconditioner = PreconditionerKind::BlockJacobi;  // the latest step's
  std::int64_t factorisations = 0;  // of a factorisation preconditioner
  void add(const SolveReport& report, const KrylovWorkspace& work) {
    method = report.method;
    preconditioner = report.preconditioner;
    if (report.refactored) ++factorisations;
    symmetric = work.symmetric;
    asymmetry = work.asymmetry;
    ++solves;
    iterations_total += report.iterations;
    iterations_max = std::max(iterations_max, report.iterations);
    residual_max = std::max(residual_max, report.residual);
    if (!report.converged) ++unconverged;
  }
};

// An instrument at the end of a run (instruments.csv has every step's force).
struct InstrumentSummary {
  std::string name;
  std::string type;           // "probe", "grasper" or "scalpel"
  Index held_particles = 0;   // at the last step
  Vec3 force = Vec3::Zero();  // the force the tissue exerts on it at the last step
  Real peak_force = 0;        // largest |force| over the run's steps
};

// A clamp at the end of a run (scenes with "clamps").
struct ClampSummary {
  std::string name;
  Index particles = 0;           // held particles
  Vec3 reaction = Vec3::Zero();  // force the tissue exerts on the clamp at the last step
};

struct RunSummary {
  RunStatus status = RunStatus::Completed;
  std::string message;     // why it diverged
  std::int64_t steps = 0;  // the step the run ended at
  // The step of the checkpoint a resumed run started from.
  std::optional<std::int64_t> resumed_from;
  Real simulated_time = 0;
  Real wall_time = 0;            // seconds
  Index material_particles = 0;  // at the start
  Index ghost_particles = 0;     // at the start
  Index hybrid_particles = 0;    // at the end (cut scenes)
  // What the scalpel did (scenes with "cutting"); unset otherwise.
  std::optional<CutStatistics> cutting;
  std::optional<SurfaceSummary> surface;
  std::optional<SolverSummary> solver;  // implicit integrators only
  std::vector<ClampSummary> clamps;  // scenes with "clamps", in scene order
  // Scenes with "instruments" or cutting.penetration: probes, graspers, then the scalpel.
  std::vector<InstrumentSummary> instruments;
  Real max_displacement = 0;
  Real kinetic_energy = 0;
  Real elastic_energy = 0;
  StabilityEstimate stability;
  // The total energy that stops the run (0: not checked).
  Real energy_bound = 0;
  int frames = 0;       // .vtu frames of the whole run (a resumed run counts the earlier ones)
  int checkpoints = 0;  // checkpoint.bin writes of this call
  // Where the last good state went when a blow-up stopped the run; empty otherwise.
  std::filesystem::path last_good_checkpoint;
  // Steps taken by this call (the rate figures divide by it).
  std::int64_t steps_taken() const { return steps - resumed_from.value_or(0); }
};

// Refusals before the first step (dt above the limit, unusable output directory, a
// resume target below the checkpoint's step).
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

// Without the scene's JSON text a run cannot write checkpoints (a checkpoint stores the
// text): checkpoint_every > 0 is refused, and a blow-up keeps no last good state.
RunSummary run_scene(const Scene& scene, const RunOptions& options);
// `scene` must be parse_scene(scene_text).
RunSummary run_scene(const Scene& scene, std::string_view scene_text, const RunOptions& options);

// Plays a replay (io/replay.hpp) headless: its scene from its initial state for
// replay.steps steps (options.steps overrides), its events applied at their steps as the
// viewer applied them, with the outputs of run_scene (cut surfaces included). The
// particles are bit-identical to those of the session it was recorded from. Writes no
// checkpoints (checkpoint_every > 0 is refused) and keeps no last good state.
RunSummary run_replay(const Replay& replay, const RunOptions& options);

// Continues the run stored in a checkpoint (the cuts made so far and the scalpel's
// progress included), with the scene stored in it, up to
// options.steps as the new total (default: the stored total), appending to the outputs
// in options.output_directory. The result is bit-identical to that of a run never
// interrupted. The stability refusal is not repeated: the stored run passed it (or was
// forced). Throws CheckpointError for an unusable checkpoint.
RunSummary resume_run(const std::filesystem::path& checkpoint, const RunOptions& options);

// The likely cause of a blow-up, for the stop message: dt above the material's stable
// limit, a growing boundary mode, or too little damping after a cut (a model edit at
// `last_model_edit_step`).
std::string likely_blow_up_cause(const Scene& scene, const StabilityEstimate& stability,
                                 std::optional<std::int64_t> last_model_edit_step);

}  // namespace sphcut
