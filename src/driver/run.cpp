#include "sphcut/driver/run.hpp"

#include <omp.h>

#include <chrono>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/io/atomic_file.hpp"
#include "sphcut/io/vtk.hpp"

namespace sphcut {
namespace {

const char* integrator_name(IntegratorKind k) {
  return k == IntegratorKind::Beeman ? "beeman" : "euler_cromer";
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

// Probe recorder: snaps each probe once, appends one CSV line per step.
class ProbeRecorder {
 public:
  ProbeRecorder(const Model& model, const std::vector<Probe>& probes) {
    csv_ << "step,time";
    for (const Probe& p : probes) {
      particles_.push_back(nearest_material_particle(model, p.position));
      csv_ << ',' << p.name << "_dx," << p.name << "_dy," << p.name << "_dz";
    }
    csv_ << '\n';
    csv_.precision(17);
  }
  void record(const State& s) {
    csv_ << s.step << ',' << s.time;
    for (Index p : particles_)
      csv_ << ',' << s.displacement[p].x() << ',' << s.displacement[p].y() << ','
           << s.displacement[p].z();
    csv_ << '\n';
  }
  std::string text() const { return csv_.str(); }
  const std::vector<Index>& particles() const { return particles_; }

 private:
  std::vector<Index> particles_;
  std::ostringstream csv_;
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
  j["dt"] = scene.dt;
  j["integrator"] = integrator_name(scene.integrator.kind);
  j["simulated_time"] = r.simulated_time;
  j["wall_time_s"] = r.wall_time;
  const Real sps = r.wall_time > 0 ? static_cast<Real>(r.steps) / r.wall_time : 0;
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
  j["frames"] = r.frames;
  nlohmann::json probes = nlohmann::json::array();
  for (std::size_t i = 0; i < scene.probes.size(); ++i)
    probes.push_back({{"name", scene.probes[i].name}, {"particle", probe_particles[i]}});
  j["probes"] = probes;
  return j;
}

// A linear model displaced by many body sizes beyond what its initial and prescribed
// displacements account for has blown up, whatever the numbers say.
Real runaway_displacement(const Scene& scene, const Model& model, const State& state) {
  const BoxBody& body = scene.model.body;
  Real imposed = max_displacement(model, state);
  for (const FaceCondition& face : scene.model.boundaries.faces) {
    if (face.type != FaceType::Fixed) continue;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 x = body.origin + Vec3((corner & 1) ? body.extent().x() : 0,
                                        (corner & 2) ? body.extent().y() : 0,
                                        (corner & 4) ? body.extent().z() : 0);
      imposed = std::max(imposed, face.displacement.at(x).norm());
    }
  }
  return 10 * body.extent().maxCoeff() + 2 * imposed;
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
  info.state_bytes = 7 * sizeof(Vec3) * static_cast<std::size_t>(model.particle_count());
  info.stability = estimate_stability(model);
  return info;
}

RunSummary run_scene(const Scene& scene, const RunOptions& options) {
  if (options.threads > 0) omp_set_num_threads(options.threads);
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const Model model = build_model(scene.model);
  RunSummary r;
  r.material_particles = model.count(ParticleKind::Material);
  r.ghost_particles = model.count(ParticleKind::Ghost);
  r.stability = estimate_stability(model);
  const Real limit = r.stability.dt_limit(scene.integrator.kind);
  if (scene.dt > limit && !options.force) {
    std::ostringstream m;
    m.precision(6);
    m << "time.dt = " << scene.dt << " is above the largest stable explicit step " << limit
      << " for this model (" << integrator_name(scene.integrator.kind)
      << ", kappa_max = " << r.stability.kappa_max
      << ", T = " << scene.model.material.relaxation_time
      << "); lower dt (or relaxation_time), or pass --force to run anyway";
    throw RunError(m.str());
  }

  if (r.stability.growth_rate > 0 && !options.force) {
    std::ostringstream m;
    m.precision(3);
    m << "the corrected operator with the traction_free stress-free rule has a growing "
         "boundary mode for this material and shape (poisson_ratio = "
      << scene.model.material.poisson_ratio
      << ", max Re(eigenvalue) / kappa_max = " << r.stability.growth_rate
      << "), which blows up at any dt; use \"operator\": \"variational\" (stable for every "
         "Poisson ratio) or \"stress_free_rule\": \"copy\", or pass --force to run anyway";
    throw RunError(m.str());
  }
  const std::filesystem::path& dir = options.output_directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw RunError("cannot create output directory '" + dir.string() + "': " + ec.message());

  State state = initial_state(model, scene);
  ProbeRecorder probes(model, scene.probes);
  PvdIndex pvd;
  const std::int64_t total = options.steps.value_or(scene.steps);
  auto write_frame = [&] {
    const std::string name = frame_name(state.step);
    write_particles_vtu(dir / name, model, state);
    pvd.add(state.time, name);
    pvd.write(dir / "particles.pvd");  // after every frame: a killed run keeps a valid index
    ++r.frames;
  };

  const Real runaway_bound = runaway_displacement(scene, model, state);
  const auto start = std::chrono::steady_clock::now();
  probes.record(state);
  write_frame();
  for (std::int64_t i = 0; i < total; ++i) {
    step(model, state, scene.dt, scene.integrator);
    std::optional<Index> bad = first_non_finite(model, state);
    const char* what = "non-finite displacement, velocity or acceleration";
    if (!bad) {
      bad = first_runaway(model, state, runaway_bound);
      what = "runaway displacement (over 10 body sizes beyond the imposed ones)";
    }
    if (bad) {
      r.status = RunStatus::Diverged;
      std::ostringstream m;
      m << what << " at step " << state.step << ", " << describe_particle(model, *bad)
        << "; dt = " << scene.dt << " is likely too large for the material (stable limit "
        << limit << "), or the damping too small";
      r.message = m.str();
      break;
    }
    probes.record(state);
    const bool last = i + 1 == total;
    if (last || (scene.output_interval > 0 && state.step % scene.output_interval == 0))
      write_frame();
    if (options.progress) options.progress(state.step, total);
  }
  r.wall_time = std::chrono::duration<Real>(std::chrono::steady_clock::now() - start).count();
  r.steps = state.step;
  r.simulated_time = state.time;
  if (r.status == RunStatus::Completed) {
    r.max_displacement = max_displacement(model, state);
    r.kinetic_energy = kinetic_energy(model, state);
    r.elastic_energy = elastic_energy(model, state);
  } else {
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    r.max_displacement = r.kinetic_energy = r.elastic_energy = nan;
  }
  write_file_atomically(dir / "probes.csv", probes.text());
  write_file_atomically(dir / "summary.json",
                        summary_json(scene, r, probes.particles(), threads).dump(2) + "\n");
  return r;
}

}  // namespace sphcut
