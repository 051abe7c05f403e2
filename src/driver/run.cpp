#include "sphcut/driver/run.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "clamp_run.hpp"
#include "instrument_run.hpp"
#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/driver/live_simulation.hpp"
#include "sphcut/io/atomic_file.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/mesh_files.hpp"
#include "sphcut/io/vtk.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "sphcut/surface/organ_surface.hpp"

namespace sphcut {
namespace {

const char* integrator_name(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::Beeman:
      return "beeman";
    case IntegratorKind::EulerCromer:
      return "euler_cromer";
    case IntegratorKind::BackwardEuler:
      return "backward_euler";
    case IntegratorKind::Newmark:
      return "newmark";
  }
  return "unknown";
}

const char* method_name(KrylovMethod m) {
  switch (m) {
    case KrylovMethod::Automatic:
      return "auto";
    case KrylovMethod::ConjugateGradient:
      return "cg";
    case KrylovMethod::BiCgStab:
      return "bicgstab";
  }
  return "unknown";
}

const char* preconditioner_name(PreconditionerKind p) {
  switch (p) {
    case PreconditionerKind::BlockJacobi:
      return "block_jacobi";
    case PreconditionerKind::IncompleteCholesky:
      return "incomplete_cholesky";
    case PreconditionerKind::Cholesky:
      return "cholesky";
    case PreconditionerKind::Multigrid:
      return "multigrid";
  }
  return "unknown";
}

std::string cut_frame_name(std::int64_t step) {
  char name[48];
  std::snprintf(name, sizeof name, "cut_surfaces_%06lld.vtp", static_cast<long long>(step));
  return name;
}

std::string surface_frame_name(std::int64_t step, MeshFormat format) {
  char name[48];
  std::snprintf(name, sizeof name, "surface_%06lld", static_cast<long long>(step));
  return name + std::string(extension(format));
}

// The step of a frame file named by frame_name (checkpoints store the names).
std::int64_t frame_step(const std::string& name) {
  long long step = -1;
  if (std::sscanf(name.c_str(), "particles_%lld.vtu", &step) != 1) return -1;
  return step;
}

std::string frame_name(std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "particles_%06lld.vtu", static_cast<long long>(step));
  return name;
}

std::string describe_particle(const Model& model, Index p) {
  const Int3 c = model.lattice.coord_of(p);
  std::ostringstream s;
  s << "particle " << p << " (lattice " << c[0] << "," << c[1] << "," << c[2] << ")";
  return s.str();
}

// Moves the blade along `path` over the step that went from `step_start` to state.time:
// through every keyframe inside the step, as a corner (CutSurfaceGenerator::corner), then
// to the pose at the new time. So the scalpel reaches each keyframe (a turning point
// included) whatever the step, and the cut does not depend on where the steps fall.
bool move_along(CuttingSession& cutter, Model& model, State& state, const ScalpelPath& path,
                Real step_start) {
  bool edited = false;
  bool at_keyframe = false;
  for (const ScalpelKeyframe& k : path.keyframes) {
    if (k.time <= step_start || k.time > state.time) continue;
    if (k.time == state.time) {
      at_keyframe = true;
      break;
    }
    edited = cutter.move_to(model, state, BladePose{k.tip, k.edge.normalized()}, true) || edited;
  }
  return cutter.move_to(model, state, pose_at(path, state.time), at_keyframe) || edited;
}

// Probe recorder: snaps each probe once, appends one CSV line per step. The text is kept
// whole so that a checkpoint can store it and a resumed run continue it.
class ProbeRecorder {
 public:
  // `particles`: the particle each probe snapped to. `solver`: add the implicit solve's
  // iterations and relative residual of each step (0 on the initial row).
  ProbeRecorder(const std::vector<Probe>& probes, std::vector<Index> particles, bool solver)
      : particles_(std::move(particles)), solver_(solver) {
    csv_ = "step,time";
    for (const Probe& p : probes) csv_ += ',' + p.name + "_dx," + p.name + "_dy," + p.name + "_dz";
    if (solver_) csv_ += ",solver_iterations,solver_residual";
    csv_ += '\n';
  }
  // %.17g: the text an ostream with precision 17 writes, enough to round-trip.
  void record(const State& s) {
    append("%lld", static_cast<long long>(s.step));
    append(",%.17g", s.time);
    for (Index p : particles_)
      for (int k = 0; k < 3; ++k) append(",%.17g", s.displacement[p][k]);
    if (solver_) {
      append(",%d", s.step == 0 ? 0 : s.solve.iterations);
      append(",%.17g", s.step == 0 ? 0.0 : s.solve.residual);
    }
    csv_ += '\n';
  }
  const std::string& text() const { return csv_; }
  const std::vector<Index>& particles() const { return particles_; }
  // Continues a stored CSV: it must have this recorder's header and one row per step
  // 0 .. `step`.
  bool restore(std::string text, std::int64_t step) {
    const std::size_t header = csv_.size();
    if (text.compare(0, header, csv_) != 0) return false;
    const auto rows =
        std::count(text.begin() + static_cast<std::ptrdiff_t>(header), text.end(), '\n');
    if (rows != step + 1 || (!text.empty() && text.back() != '\n')) return false;
    csv_ = std::move(text);
    return true;
  }

 private:
  template <class T>
  void append(const char* format, T value) {
    char buffer[40];
    const int n = std::snprintf(buffer, sizeof buffer, format, value);
    csv_.append(buffer, static_cast<std::size_t>(n));
  }
  std::vector<Index> particles_;
  bool solver_ = false;
  std::string csv_;
};

nlohmann::json summary_json(const Scene& scene, const RunSummary& r,
                            const std::vector<Index>& probe_particles, int threads) {
  nlohmann::json j;
  j["scene"] = scene.name;
  j["status"] = r.status == RunStatus::Completed ? "completed" : "diverged";
  if (!r.message.empty()) j["message"] = r.message;
  j["particles"] = {{"material", r.material_particles},
                    {"ghost", r.ghost_particles},
                    {"total", r.material_particles + r.ghost_particles}};
  j["steps"] = r.steps;
  if (r.resumed_from) j["resumed_from"] = *r.resumed_from;
  j["dt"] = scene.dt;
  j["integrator"] = integrator_name(scene.integrator.kind);
  j["simulated_time"] = r.simulated_time;
  j["wall_time_s"] = r.wall_time;
  const Real sps = r.wall_time > 0 ? static_cast<Real>(r.steps_taken()) / r.wall_time : 0;
  j["steps_per_second"] = sps;
  j["particle_steps_per_second"] = sps * r.material_particles;
  j["threads"] = threads;
  j["max_displacement"] = r.max_displacement;
  j["kinetic_energy"] = r.kinetic_energy;
  j["elastic_energy"] = r.elastic_energy;
  j["stability"] = {{"kappa_max", r.stability.kappa_max},
                    {"dt_limit_beeman", r.stability.dt_beeman},
                    {"dt_limit_euler_cromer", r.stability.dt_euler_cromer},
                    {"growth_rate", r.stability.growth_rate}};
  if (r.solver) {
    const SolverSummary& v = *r.solver;
    const SolverSettings& set = scene.integrator.solver;
    j["solver"] = {
        {"method", method_name(v.method)},
        {"requested_method", method_name(set.method)},
        {"operator_symmetric", v.symmetric},
        {"operator_asymmetry", v.asymmetry},
        {"tolerance", set.tolerance},
        {"max_iterations", set.max_iterations},
        {"solves", v.solves},
        {"iterations_total", v.iterations_total},
        {"iterations_per_step",
         v.solves > 0 ? static_cast<Real>(v.iterations_total) / static_cast<Real>(v.solves) : 0.0},
        {"iterations_max", v.iterations_max},
        {"residual_max", v.residual_max},
        {"unconverged_steps", v.unconverged},
        {"preconditioner", preconditioner_name(v.preconditioner)},
        {"requested_preconditioner", preconditioner_name(set.preconditioner)},
        {"factorisations", v.factorisations}};
  }
  j["energy_bound"] = r.energy_bound;
  j["frames"] = r.frames;
  if (!r.clamps.empty()) {
    nlohmann::json clamps = nlohmann::json::array();
    for (const ClampSummary& c : r.clamps)
      clamps.push_back({{"name", c.name},
                        {"particles", c.particles},
                        {"reaction", {c.reaction.x(), c.reaction.y(), c.reaction.z()}}});
    j["clamps"] = clamps;
  }
  if (!r.instruments.empty()) {
    nlohmann::json instruments = nlohmann::json::array();
    for (const InstrumentSummary& i : r.instruments)
      instruments.push_back({{"name", i.name},
                             {"type", i.type},
                             {"held_particles", i.held_particles},
                             {"force", {i.force.x(), i.force.y(), i.force.z()}},
                             {"peak_force", i.peak_force}});
    j["instruments"] = instruments;
  }
  if (r.cutting) {
    const CutStatistics& c = *r.cutting;
    j["cutting"] = {
        {"method", scene.cutting->settings.method == CutMethod::Split ? "split" : "convert"},
        {"cut_surfaces", c.surfaces},
        {"pairs_severed", c.pairs_severed},
        {"edge_links", c.edge_links},
        {"hybrid_particles", r.hybrid_particles},
        {"converted_particles", c.converted},
        {"volume_lost", c.volume_lost},
        {"rows_recompiled", c.rows_recompiled},
        {"seconds", c.seconds}};
  }
  if (r.surface) {
    const SurfaceSummary& m = *r.surface;
    j["surface"] = {{"updates", m.updates},        {"seconds", m.seconds},
                    {"vertices", m.vertices},      {"triangles", m.triangles},
                    {"components", m.components},  {"closed_manifold", m.closed_manifold},
                    {"volume", m.volume},          {"material_volume", m.material_volume},
                    {"face_offset", m.face_offset}};
  }
  if (!r.last_good_checkpoint.empty()) j["last_good_checkpoint"] = r.last_good_checkpoint.string();
  nlohmann::json probes = nlohmann::json::array();
  for (std::size_t i = 0; i < scene.probes.size(); ++i)
    probes.push_back({{"name", scene.probes[i].name}, {"particle", probe_particles[i]}});
  j["probes"] = probes;
  return j;
}

// The largest displacement the fixed faces prescribe anywhere on the body (at a corner:
// the fields are affine).
Real largest_imposed_displacement(const Scene& scene) {
  const BoxBody& body = scene.model.body;
  Real imposed = 0;
  for (const FaceCondition& face : scene.model.boundaries.faces) {
    if (face.type != FaceType::Fixed) continue;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 x = body.origin + Vec3((corner & 1) ? body.extent().x() : 0,
                                        (corner & 2) ? body.extent().y() : 0,
                                        (corner & 4) ? body.extent().z() : 0);
      imposed = std::max(imposed, face.displacement.at(x).norm());
    }
  }
  // Instruments drag or push the tissue as far as their paths go (a pressing scalpel as
  // far as its tip travels).
  for (const SceneInstrument& i : scene.instruments)
    for (const AffineKeyframe& k : i.path.affine)
      imposed = std::max(imposed, k.field.offset.norm());
  if (scene.cutting && scene.cutting->penetration)
    for (const ScalpelKeyframe& k : scene.cutting->path.keyframes)
      imposed = std::max(imposed, (k.tip - scene.cutting->path.keyframes.front().tip).norm());
  return imposed;
}

// A linear model displaced by many body sizes beyond what its initial and prescribed
// displacements account for has blown up, whatever the numbers say.
Real runaway_displacement(const Scene& scene, const Model& model, const State& initial) {
  const Real imposed =
      std::max(max_displacement(model, initial), largest_imposed_displacement(scene));
  return 10 * scene.model.body.extent().maxCoeff() + 2 * imposed;
}

// Energy enters a Kelvin-Voigt solid only as the initial state, the work of gravity and the
// static field the fixed faces prescribe; damping only removes it. So a sound run stays
// within a small multiple of the largest of these (the discrete energy is not exactly the
// operator's, hence the generous factor applied to it). Gravity can do at most m |g| times
// a body size before the runaway check fires anyway; the prescribed field is bounded by a
// uniform strain of twice the largest prescribed displacement over the smallest extent.
Real reference_energy(const Scene& scene, const Model& model, const State& initial) {
  const Vec3 extent = scene.model.body.extent();
  const Index material = model.count(ParticleKind::Material);
  const Real volume = model.particle_volume * material;
  const Real initial_energy = kinetic_energy(model, initial) + elastic_energy(model, initial);
  const Real gravity_work =
      model.particle_mass * material * scene.model.gravity.norm() * extent.maxCoeff();
  const Real strain = 2 * largest_imposed_displacement(scene) / extent.minCoeff();
  const Real stiffness = model.lame.mu + 1.5 * std::abs(model.lame.lambda);  // psi <= this |eps|^2
  const Real prescribed = volume * stiffness * strain * strain;
  // A run at rest has no energy at all; strain 1e-6 keeps the bound above rounding.
  const Real floor = volume * model.lame.mu * 1e-12;
  return std::max({initial_energy, gravity_work, prescribed}) + floor;
}

constexpr Real energy_growth_factor = 100;

Index largest_norm(const Model& model, const std::vector<Vec3>& v) {
  Index best = model.op.rows.empty() ? 0 : model.op.rows.front();
  Real largest = -1;
  for (Index p : model.op.rows)
    if (v[p].squaredNorm() > largest) {
      largest = v[p].squaredNorm();
      best = p;
    }
  return best;
}

// The dynamic part of a state (the scratch arrays are not needed to continue).
void copy_dynamic(const State& from, State& to) {
  to.displacement = from.displacement;
  to.velocity = from.velocity;
  to.acceleration = from.acceleration;
  to.previous_acceleration = from.previous_acceleration;
  to.time = from.time;
  to.step = from.step;
  to.acceleration_valid = from.acceleration_valid;
  to.history = from.history;
}

// What a run takes from the model as built from its scene, before any cut: a resumed run
// of a cut scene takes it from the rebuilt model before the cuts are restored, so that it
// has the same probe particles, bounds and counts as the run it continues.
struct Baseline {
  Index material_particles = 0;
  Index ghost_particles = 0;
  std::vector<Index> probe_particles;  // (probes)
  Real runaway_bound = 0;
  Real energy_reference = 0;
  Index built_rules = 0;  // source rules; the cuts' rules are appended after them
};

Baseline baseline_of(const Scene& scene, const Model& model) {
  Baseline b;
  b.material_particles = model.count(ParticleKind::Material);
  b.ghost_particles = model.count(ParticleKind::Ghost);
  for (const Probe& p : scene.probes)
    b.probe_particles.push_back(nearest_material_particle(model, p.position));
  // Both bounds from the scene's initial state, so that a resumed run has the same ones.
  const State initial = initial_state(model, scene);
  b.runaway_bound = runaway_displacement(scene, model, initial);
  b.energy_reference = reference_energy(scene, model, initial);
  b.built_rules = model.rules.size();
  return b;
}

// Everything a run needs besides its options: a new one starts at the scene's initial
// state, a resumed one at the checkpoint's.
struct RunStart {
  RunStart(const Scene& s, std::string_view text, Model& m, const StabilityEstimate& e, Baseline b)
      : scene(s), scene_text(text), model(m), stability(e), baseline(std::move(b)) {}
  const Scene& scene;
  std::string_view scene_text;  // empty: no checkpoints can be written
  Model& model;                 // edited by the scalpel of a scene with cutting
  StabilityEstimate stability;
  Baseline baseline;
  std::int64_t total = 0;
  std::int64_t checkpoint_every = 0;
  State state;
  std::optional<std::string> probes_csv;  // set when resumed
  std::vector<CheckpointFrame> frames;
  // Set when a cut scene is resumed; `model` already has its edits.
  std::optional<CheckpointCutting> cutting;
  // Set when a scene with instruments is resumed; clamps_csv when one with clamps is.
  std::optional<CheckpointInstruments> instruments;
  std::optional<std::string> clamps_csv;
  std::optional<std::int64_t> resumed_from;
  // Set for `run --replay`: its events move the scalpel and change parameters instead of
  // the scene's path (the scene has "cutting" with the replay's scalpel and no path).
  const Replay* replay = nullptr;
};

void check_checkpoint_interval(std::int64_t every, bool have_scene_text) {
  if (every < 0) throw RunError("checkpoint interval " + std::to_string(every) + " is negative");
  if (every > 0 && !have_scene_text)
    throw RunError("checkpoints need the scene's JSON text (run_scene with scene_text)");
}

// A state and how far the outputs had got with it: what checkpoint.bin and
// last_good_checkpoint.bin are written from.
struct Snapshot {
  State state;
  std::size_t csv_size = 0;
  std::size_t frame_count = 0;
  std::size_t cut_frame_count = 0;
  std::optional<CheckpointCutting> cutting;  // scenes with "cutting"
  std::int64_t edits_taken = -1;             // the model edit count when cutting->model was taken
  std::optional<CheckpointInstruments> instruments;  // scenes with instruments
  std::size_t clamps_csv_size = 0;
  std::size_t instruments_csv_size = 0;
};

int apply_threads(const RunOptions& options) {
  if (options.threads > 0) omp_set_num_threads(options.threads);
  return options.threads > 0 ? options.threads : omp_get_max_threads();
}

RunSummary execute(RunStart start, const RunOptions& options, int threads) {
  const Scene& scene = start.scene;
  Model& model = start.model;
  const Baseline& baseline = start.baseline;
  RunSummary r;
  r.material_particles = baseline.material_particles;
  r.ghost_particles = baseline.ghost_particles;
  r.stability = start.stability;
  r.resumed_from = start.resumed_from;
  const bool can_checkpoint = !start.scene_text.empty();
  check_checkpoint_interval(start.checkpoint_every, can_checkpoint);
  std::optional<CuttingSession> cutter;
  if (scene.cutting) {
    cutter.emplace(model, scene.cutting->settings);
    cutter->prepare(model);
  }
  bool cut_finished = false;
  // The step of the last edit of the model (a cut), for the blow-up cause, and how many
  // edits changed the model (a snapshot of its edits is taken again when this grows).
  std::optional<std::int64_t> last_model_edit_step;
  std::int64_t model_edits_made = 0;
  std::vector<CheckpointFrame> cut_frames;
  PvdIndex cut_pvd;
  Snapshot good;  // the state most recently checked good
  if (start.cutting) {
    // The model already has the stored edits (resume_run); the scalpel continues.
    CheckpointCutting& stored = *start.cutting;
    cutter->restore(stored.session);
    cut_finished = stored.path_finished;
    last_model_edit_step = stored.last_model_edit_step;
    cut_frames = std::move(stored.frames);
    for (const CheckpointFrame& f : cut_frames) cut_pvd.add(f.time, f.file);
    good.cutting.emplace();
    good.cutting->model = std::move(stored.model);  // the model's edits as they are now
    good.edits_taken = 0;
  }

  const std::filesystem::path& dir = options.output_directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw RunError("cannot create output directory '" + dir.string() + "': " + ec.message());

  State& state = start.state;
  ProbeRecorder probes(scene.probes, baseline.probe_particles, is_implicit(scene.integrator.kind));
  if (is_implicit(scene.integrator.kind)) r.solver.emplace();
  ClampRun clamps(scene, model);  // no clamps: plain steps, as before
  clamps.start(model, state);
  InstrumentRun instruments(scene, model);  // none: as before
  if (start.instruments) instruments.restore(*start.instruments, model);
  if (start.clamps_csv) clamps.restore_csv(std::move(*start.clamps_csv));
  if (start.probes_csv && !probes.restore(std::move(*start.probes_csv), state.step))
    throw CheckpointError("the checkpoint's probe CSV does not match its scene's probes and step " +
                          std::to_string(state.step));
  std::vector<CheckpointFrame>& frames = start.frames;
  PvdIndex pvd;
  for (const CheckpointFrame& f : frames) pvd.add(f.time, f.file);

  // The organ surface. Its incremental modes carry history (the grid, the last values),
  // which checkpoints do not store: the run restarts it at every checkpoint, as a
  // resumed run does, so that both give the same surfaces.
  std::optional<OrganSurface> organ;
  const std::int64_t surface_every = scene.surface ? scene.surface->update_every : 0;
  PvdIndex surface_pvd;
  auto restart_surface = [&] {
    if (!scene.surface) return;
    organ.emplace(*scene.surface, model.lattice.body.spacing);
    if (surface_every > 0) organ->update(model, state);
  };
  auto has_vtp = [&] {
    const auto& f = scene.surface->formats;
    return std::find(f.begin(), f.end(), MeshFormat::Vtp) != f.end();
  };
  if (scene.surface && has_vtp())
    for (const CheckpointFrame& f : frames)
      surface_pvd.add(f.time, surface_frame_name(frame_step(f.file), MeshFormat::Vtp));
  restart_surface();
  auto write_frame = [&] {
    const std::string name = frame_name(state.step);
    write_particles_vtu(dir / name, model, state);
    pvd.add(state.time, name);
    frames.push_back({state.time, name});
    pvd.write(dir / "particles.pvd");  // after every frame: a killed run keeps a valid index
    if (cutter) {
      const std::string cuts = cut_frame_name(state.step);
      write_cut_surfaces_vtp(dir / cuts, cutter->surfaces());
      cut_pvd.add(state.time, cuts);
      cut_frames.push_back({state.time, cuts});
      cut_pvd.write(dir / "cut_surfaces.pvd");
    }
    if (organ) {
      if (surface_every == 0) organ->update(model, state);
      for (MeshFormat format : scene.surface->formats)
        write_mesh_file(dir / surface_frame_name(state.step, format), organ->mesh(), format);
      if (has_vtp()) {
        surface_pvd.add(state.time, surface_frame_name(state.step, MeshFormat::Vtp));
        surface_pvd.write(dir / "surface.pvd");
      }
    }
  };
  auto checkpoint_of = [&](const Snapshot& shot) {
    Checkpoint c;
    c.scene_text = start.scene_text;
    c.scene_directory = scene.base_directory.string();
    c.total_steps = start.total;
    c.checkpoint_every = start.checkpoint_every;
    c.stability = start.stability;
    copy_dynamic(shot.state, c.state);
    c.probes_csv = probes.text().substr(0, shot.csv_size);
    c.frames.assign(frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(shot.frame_count));
    c.instruments = shot.instruments;
    if (c.instruments) c.instruments->csv = instruments.csv().substr(0, shot.instruments_csv_size);
    c.clamps_csv = clamps.csv().substr(0, shot.clamps_csv_size);
    if (shot.cutting) {
      c.cutting = shot.cutting;
      c.cutting->frames.assign(cut_frames.begin(), cut_frames.begin() + static_cast<std::ptrdiff_t>(
                                                                            shot.cut_frame_count));
    }
    return c;
  };

  const Real runaway_bound = baseline.runaway_bound;
  const std::int64_t energy_interval = std::max<std::int64_t>(options.energy_check_interval, 0);
  const Real energy_reference = energy_interval > 0 ? baseline.energy_reference : 0;
  r.energy_bound = energy_growth_factor * energy_reference;

  // Copied at energy checks, frames and checkpoints. The model's edits are copied (and its
  // operator hashed) only when a cut changed the model since the last copy.
  auto keep_good = [&] {
    copy_dynamic(state, good.state);
    good.csv_size = probes.text().size();
    good.frame_count = frames.size();
    good.cut_frame_count = cut_frames.size();
    if (instruments.active()) {
      good.instruments = instruments.progress();
      good.instruments_csv_size = instruments.csv().size();
    }
    if (clamps.active()) good.clamps_csv_size = clamps.csv().size();
    if (!cutter) return;
    if (!good.cutting) good.cutting.emplace();
    good.cutting->session = cutter->progress();
    good.cutting->path_finished = cut_finished;
    good.cutting->last_model_edit_step = last_model_edit_step;
    if (good.edits_taken != model_edits_made) {
      good.cutting->model = model_edits_of(model, baseline.built_rules);
      good.edits_taken = model_edits_made;
    }
  };

  const auto clock_start = std::chrono::steady_clock::now();
  if (!start.resumed_from) {
    probes.record(state);
    clamps.record(model, state);
    instruments.record(model, state);
    write_frame();
  }
  keep_good();
  std::int64_t surface_updates_before = 0;  // by surfaces restarted at checkpoints
  Real surface_seconds_before = 0;
  const std::int64_t total = start.total;
  const std::int64_t every = start.checkpoint_every;
  // A replay's events at the current step, in order, as the viewer applied them
  // (apply_replay_event, the viewer's code).
  LiveControls controls{scene.dt, baseline.built_rules};
  std::size_t next_event = 0;
  auto apply_events = [&] {
    const std::vector<ReplayEvent>& events = start.replay->events;
    bool edited = false;
    for (; next_event < events.size() && events[next_event].step == state.step; ++next_event)
      edited = apply_replay_event(events[next_event], model, state, *cutter, controls) || edited;
    if (edited) {
      last_model_edit_step = state.step;
      ++model_edits_made;
    }
  };
  if (start.replay) apply_events();
  while (state.step < total) {
    const Real step_start = state.time;
    if (instruments.active()) instruments.before_step(model, state, state.time + controls.dt);
    clamps.step(model, state, controls.dt, scene.integrator, instruments.held(),
                instruments.changed());
    // Contacts let go; a pressing scalpel (cutting.penetration) cuts or keeps pushing.
    const bool instrument_edit =
        instruments.active() &&
        instruments.after_step(model, state,
                               cutter && !cut_finished && !start.replay ? &*cutter : nullptr);
    if (r.solver) r.solver->add(state.solve, state.solver_work);
    const std::int64_t n = state.step;
    if (start.replay) {
      apply_events();
    } else if (cutter && !cut_finished) {
      // The blade where the path has it at the new time; the cut applies from the next
      // step on, which starts again with Euler-Cromer (mark_rows_changed after a split,
      // mark_topology_change after a conversion). After the
      // path's last keyframe the blade rests and is no longer tested (the contact test
      // scans every particle).
      const ScalpelPath& path = scene.cutting->path;
      // A pressing scalpel (cutting.penetration) pushes until it cuts: it moves the session.
      bool edited = instruments.penetrating() ? instrument_edit
                                              : move_along(*cutter, model, state, path, step_start);
      if (!cut_finished && state.time >= path.keyframes.back().time) {
        cut_finished = true;
        edited = cutter->finish(model, state) || edited;
      }
      if (edited) {
        last_model_edit_step = n;
        ++model_edits_made;
      }
    }
    const bool last = n == total;
    const bool frame = last || (scene.output_interval > 0 && n % scene.output_interval == 0);
    const bool checkpoint = every > 0 && (n % every == 0 || last);
    const bool check_energy =
        energy_interval > 0 && (n % energy_interval == 0 || frame || checkpoint);

    // Text only on a stop: an ostringstream per step would cost more than the checks.
    auto text = [](const auto&... parts) {
      std::ostringstream m;
      m.precision(6);
      (m << ... << parts);
      return m.str();
    };
    std::optional<Index> bad = first_non_finite(model, state);
    std::string what;
    if (bad) {
      what = text("non-finite displacement, velocity or acceleration at step ", n, ", ",
                  describe_particle(model, *bad));
    } else if (first_runaway(model, state, runaway_bound)) {
      bad = largest_norm(model, state.displacement);
      what = text("runaway displacement (over 10 body sizes beyond the imposed ones) at step ", n,
                  ", largest at ", describe_particle(model, *bad),
                  " (|d| = ", state.displacement[*bad].norm(), ")");
    } else if (check_energy) {
      const Real energy = kinetic_energy(model, state) + elastic_energy(model, state);
      if (!(energy <= r.energy_bound)) {
        bad = largest_norm(model, state.acceleration);
        what = text("energy growth at step ", n, ": total energy ", energy, " is over ",
                    energy_growth_factor, " times the reference energy ", energy_reference,
                    "; largest |acceleration| at ", describe_particle(model, *bad), " (",
                    state.acceleration[*bad].norm(), ")");
      }
    }
    if (bad) {
      r.status = RunStatus::Diverged;
      what += "; likely cause: " + likely_blow_up_cause(scene, r.stability, last_model_edit_step);
      if (can_checkpoint) {
        r.last_good_checkpoint = dir / "last_good_checkpoint.bin";
        write_checkpoint(r.last_good_checkpoint, checkpoint_of(good));
        what += "; the last good state (step " + std::to_string(good.state.step) + ") is kept in " +
                r.last_good_checkpoint.string();
      } else {
        what += "; no last good state kept (the run has no scene text to checkpoint)";
      }
      r.message = std::move(what);
      break;
    }
    probes.record(state);
    clamps.record(model, state);
    instruments.record(model, state);
    // After the checks: a surface of non-finite positions would be refused.
    if (organ && surface_every > 0 && n % surface_every == 0) organ->update(model, state);
    if (frame) write_frame();
    if (check_energy || frame || checkpoint) keep_good();
    if (checkpoint) {
      write_checkpoint(dir / "checkpoint.bin", checkpoint_of(good));  // kept good just now
      ++r.checkpoints;
      // A resumed run starts without a kept factorisation: so does this one from here.
      restart_preconditioner(state.solver_work);
      if (organ) {
        surface_updates_before += organ->update_count();
        surface_seconds_before += organ->total_seconds();
        restart_surface();
      }
    }
    if (options.progress) options.progress(state.step, total);
  }
  r.wall_time = std::chrono::duration<Real>(std::chrono::steady_clock::now() - clock_start).count();
  if (options.finished) options.finished(model, state);
  r.steps = state.step;
  r.simulated_time = state.time;
  r.frames = static_cast<int>(frames.size());
  r.hybrid_particles = model.count(ParticleKind::Hybrid);
  if (cutter) r.cutting = cutter->statistics();
  if (organ) {
    SurfaceSummary m;
    m.updates = surface_updates_before + organ->update_count();
    m.seconds = surface_seconds_before + organ->total_seconds();
    if (organ->has_mesh()) {
      const MeshAnalysis a = analyse_mesh(organ->mesh());
      m.vertices = static_cast<Index>(organ->mesh().vertices.size());
      m.triangles = a.triangles;
      m.components = static_cast<Index>(a.components.size());
      m.closed_manifold = a.closed_manifold && a.consistently_oriented;
      m.volume = a.volume;
    }
    const Index own = model.count(ParticleKind::Material) + model.count(ParticleKind::Hybrid);
    m.material_volume = own * model.particle_volume;
    m.face_offset = organ->face_offset();
    r.surface = m;
  }
  if (r.status == RunStatus::Completed) {
    r.max_displacement = max_displacement(model, state);
    r.kinetic_energy = kinetic_energy(model, state);
    r.elastic_energy = elastic_energy(model, state);
  } else {
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    r.max_displacement = r.kinetic_energy = r.elastic_energy = nan;
  }
  write_file_atomically(dir / "probes.csv", probes.text());
  if (clamps.active()) {
    // A resumed run's clamps.csv continues the one its checkpoint stored.
    write_file_atomically(dir / "clamps.csv", clamps.csv());
    for (const Clamp& c : clamps.clamps())
      r.clamps.push_back(
          {c.name, static_cast<Index>(c.particles.size()),
           state.acceleration_valid ? clamp_reaction(model, c, state) : Vec3::Zero()});
  }
  if (instruments.active()) {
    write_file_atomically(dir / "instruments.csv", instruments.csv());
    r.instruments = instruments.summary(model, state);
  }
  write_file_atomically(dir / "summary.json",
                        summary_json(scene, r, probes.particles(), threads).dump(2) + "\n");
  return r;
}

}  // namespace

Index nearest_material_particle(const Model& model, const Vec3& point) {
  Index best = -1;
  Real best_distance = std::numeric_limits<Real>::infinity();
  for (Index p : model.op.rows) {
    const Real d = (model.reference_position[p] - point).squaredNorm();
    if (d < best_distance) {  // strict: ties go to the lowest index, deterministically
      best_distance = d;
      best = p;
    }
  }
  return best;
}

State initial_state(const Model& model, const Scene& scene) {
  State s = make_state(model);
  for (Index p : model.op.rows)
    s.displacement[p] = scene.initial_displacement.at(model.reference_position[p]);
  return s;
}

SceneInfo describe(const Scene& scene) {
  const Model model = build_model(scene.model);
  SceneInfo info;
  info.material_particles = model.count(ParticleKind::Material);
  info.ghost_particles = model.count(ParticleKind::Ghost);
  info.pairs = model.pairs.neighbor.size();
  info.model_bytes = model.memory_bytes();
  // Seven Vec3 arrays and the fused step's planes of w (State).
  info.state_bytes = 8 * sizeof(Vec3) * static_cast<std::size_t>(model.particle_count());
  // The implicit solver's nine vectors (KrylovWorkspace) and its 3x3 block per row.
  if (is_implicit(scene.integrator.kind))
    info.state_bytes += 9 * sizeof(Vec3) * static_cast<std::size_t>(model.particle_count()) +
                        sizeof(Mat3) * static_cast<std::size_t>(model.op.row_count());
  info.stability = estimate_stability(model);
  return info;
}

std::string likely_blow_up_cause(const Scene& scene, const StabilityEstimate& stability,
                                 std::optional<std::int64_t> last_model_edit_step) {
  const Real limit = stability.dt_limit(scene.integrator.kind);
  std::ostringstream m;
  m.precision(6);
  if (is_implicit(scene.integrator.kind)) {
    // Unconditionally stable on a symmetric operator: what is left is the solve or the
    // operator itself.
    m << "solves that did not converge (raise time.solver.max_iterations = "
      << scene.integrator.solver.max_iterations
      << " or time.solver.tolerance = " << scene.integrator.solver.tolerance
      << "; summary.json counts unconverged_steps)";
    if (stability.growth_rate > 0)
      m << ", or a growing boundary mode of the operator (growth exponent / sqrt(kappa_max) = "
        << stability.growth_rate << "), which grows at any dt; use \"operator\": \"variational\"";
    return m.str();
  }
  if (last_model_edit_step) {
    // A cut frees particles and changes the operator; its limit was estimated before.
    m << "too little damping after a cut (the model was edited at step " << *last_model_edit_step
      << "; raise material.relaxation_time = " << scene.model.material.relaxation_time
      << " or lower time.dt = " << scene.dt << ", whose stable limit before the cut was " << limit
      << ")";
  } else if (scene.dt > limit) {
    m << "dt too large for the material (stable limit " << limit << " for "
      << integrator_name(scene.integrator.kind) << ", time.dt = " << scene.dt << ")";
  } else if (stability.growth_rate > 0) {
    m << "a growing boundary mode of the operator (growth exponent / sqrt(kappa_max) = "
      << stability.growth_rate << "), which grows at any dt; use \"operator\": \"variational\"";
  } else {
    m << "dt = " << scene.dt << " is inside the estimated stable limit " << limit
      << ", so the damping is too small or the estimate too optimistic: lower dt or raise "
         "material.relaxation_time";
  }
  return m.str();
}

RunSummary run_scene(const Scene& scene, const RunOptions& options) {
  return run_scene(scene, std::string_view(), options);
}

namespace {

RunSummary run_new(const Scene& scene, std::string_view scene_text, const RunOptions& options,
                   const Replay* replay) {
  check_checkpoint_interval(options.checkpoint_every.value_or(0), !scene_text.empty());
  const int threads = apply_threads(options);
  Model model = build_model(scene.model);
  const StabilityEstimate stability = estimate_stability(model);
  const Real limit = stability.dt_limit(scene.integrator.kind);
  if (scene.dt > limit && !options.force) {
    std::ostringstream m;
    m.precision(6);
    m << "time.dt = " << scene.dt << " is above the largest stable explicit step " << limit
      << " for this model (" << integrator_name(scene.integrator.kind)
      << ", kappa_max = " << stability.kappa_max << ", T = " << scene.model.material.relaxation_time
      << "); lower dt (or relaxation_time), or pass --force to run anyway";
    throw RunError(m.str());
  }

  if (stability.growth_rate > 0 && !options.force) {
    std::ostringstream m;
    m.precision(3);
    m << "the corrected operator with the traction_free stress-free rule has a growing "
         "boundary mode for this material and shape (poisson_ratio = "
      << scene.model.material.poisson_ratio
      << ", growth exponent / sqrt(kappa_max) = " << stability.growth_rate
      << "), which blows up at any dt; use \"operator\": \"variational\" (stable for every "
         "Poisson ratio) or \"stress_free_rule\": \"copy\", or pass --force to run anyway";
    throw RunError(m.str());
  }
  RunStart start(scene, scene_text, model, stability, baseline_of(scene, model));
  start.total = options.steps.value_or(scene.steps);
  start.checkpoint_every = options.checkpoint_every.value_or(0);
  start.state = initial_state(model, scene);
  start.replay = replay;
  return execute(std::move(start), options, threads);
}

}  // namespace

RunSummary run_scene(const Scene& scene, std::string_view scene_text, const RunOptions& options) {
  return run_new(scene, scene_text, options, nullptr);
}

RunSummary run_replay(const Replay& replay, const RunOptions& options) {
  if (options.checkpoint_every.value_or(0) > 0)
    throw RunError("a replay run writes no checkpoints (--checkpoint-every " +
                   std::to_string(*options.checkpoint_every) +
                   "): the replay file is what reproduces it");
  Scene scene = replay.scene;
  scene.steps = replay.steps;
  scene.cutting = SceneCutting{replay.scalpel, {}, std::nullopt};
  return run_new(scene, std::string_view(), options, &replay);
}

RunSummary resume_run(const std::filesystem::path& file, const RunOptions& options) {
  const int threads = apply_threads(options);
  Checkpoint c = read_checkpoint(file);
  const std::string name = file.string();
  Scene scene;
  try {
    // Mesh paths against the scene's own directory, not the current one.
    scene = parse_scene(c.scene_text, c.scene_directory);
  } catch (const SceneError& e) {
    throw CheckpointError("checkpoint " + name + ": its scene does not parse: " + e.what());
  }
  const bool has_instruments =
      !scene.instruments.empty() || (scene.cutting && scene.cutting->penetration);
  if (has_instruments != c.instruments.has_value())
    throw CheckpointError("checkpoint " + name +
                          (has_instruments ? ": its scene has instruments or cutting.penetration "
                                             "but it stores no instrument contacts"
                                           : ": it stores instrument contacts but its scene has "
                                             "no instruments"));
  if (scene.cutting.has_value() != c.cutting.has_value())
    throw CheckpointError("checkpoint " + name +
                          (scene.cutting ? ": its scene has \"cutting\" but it stores no cuts"
                                         : ": it stores cuts but its scene has no \"cutting\""));
  Model model = build_model(scene.model);
  check_against_model(c, model, name);
  Baseline baseline = baseline_of(scene, model);
  // The model as the cuts left it: edits applied, whole operator compiled and checked.
  if (c.cutting) apply_model_edits(model, c.cutting->model, name);

  RunStart start(scene, c.scene_text, model, c.stability, std::move(baseline));
  start.total = options.steps.value_or(c.total_steps);
  if (start.total < c.state.step)
    throw RunError("cannot resume " + name + " to step " + std::to_string(start.total) +
                   ": the checkpoint is already at step " + std::to_string(c.state.step));
  start.checkpoint_every = options.checkpoint_every.value_or(c.checkpoint_every);
  // make_state sizes the scratch arrays; the stored ones carry the run.
  start.state = make_state(model);
  start.state.displacement = std::move(c.state.displacement);
  start.state.velocity = std::move(c.state.velocity);
  start.state.acceleration = std::move(c.state.acceleration);
  start.state.previous_acceleration = std::move(c.state.previous_acceleration);
  start.state.time = c.state.time;
  start.state.step = c.state.step;
  start.state.acceleration_valid = c.state.acceleration_valid;
  start.state.history = c.state.history;
  start.probes_csv = std::move(c.probes_csv);
  start.frames = std::move(c.frames);
  start.cutting = std::move(c.cutting);
  start.instruments = std::move(c.instruments);
  if (!scene.clamps.empty() && !c.clamps_csv.empty()) start.clamps_csv = std::move(c.clamps_csv);
  start.resumed_from = c.state.step;
  try {
    return execute(std::move(start), options, threads);
  } catch (const CheckpointError& e) {
    throw CheckpointError("checkpoint " + name + ": " + e.what());
  }
}

}  // namespace sphcut
