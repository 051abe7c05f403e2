// sphcut command line: `sphcut run [SCENE]`, `sphcut run --resume FILE` and
// `sphcut info [SCENE]`. Thin: everything it does is a library call.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/io/scene.hpp"

namespace {

// A scene and the JSON text it was parsed from (a checkpoint stores the text).
struct SceneSource {
  std::string text;
  sphcut::Scene scene;
};

// Read once and parsed from that text, so that the stored text is the one that ran; errors
// name the file as load_scene's do.
SceneSource scene_from(const std::string& path) {
  if (path.empty()) {
    SceneSource s{std::string(sphcut::default_scene_json()), {}};
    s.scene = sphcut::parse_scene(s.text);
    return s;
  }
  const std::string prefix = "scene " + path + ": ";
  std::ifstream file(path, std::ios::binary);
  if (!file)
    throw sphcut::SceneError(prefix + "cannot open the file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad())
    throw sphcut::SceneError(prefix + "cannot read the file (" + std::strerror(errno) + ")");
  SceneSource s{text.str(), {}};
  try {
    // Mesh files named in the scene are read relative to its directory.
    const std::filesystem::path directory = std::filesystem::path(path).parent_path();
    s.scene = sphcut::parse_scene(s.text, directory.empty() ? "." : directory);
  } catch (const sphcut::SceneError& e) {
    const std::string_view what = e.what();
    throw sphcut::SceneError(prefix +
                             std::string(what.substr(what.rfind("scene: ", 0) == 0 ? 7 : 0)));
  }
  return s;
}

// A progress bar on a terminal, a plain line every 10 % otherwise (logs, CI).
class Progress {
 public:
  Progress() : terminal_(isatty(STDERR_FILENO) != 0) {}
  void operator()(std::int64_t step, std::int64_t total) {
    const int percent = total > 0 ? static_cast<int>(100 * step / total) : 100;
    if (terminal_) {
      if (percent == last_ && step != total) return;
      const int filled = percent / 4;
      std::fprintf(stderr, "\r[%-25s] %3d%%  step %lld/%lld", std::string(filled, '#').c_str(),
                   percent, static_cast<long long>(step), static_cast<long long>(total));
      if (step == total) std::fputc('\n', stderr);
    } else if (percent / 10 != last_ / 10 || step == total) {
      std::fprintf(stderr, "step %lld/%lld (%d%%)\n", static_cast<long long>(step),
                   static_cast<long long>(total), percent);
    }
    last_ = percent;
  }

 private:
  bool terminal_;
  int last_ = -1;
};

// `resume` empty: a new run of the scene at `scene_path`; otherwise the checkpoint to continue.
int run(const std::string& scene_path, const std::string& resume,
        const sphcut::RunOptions& options) {
  sphcut::RunOptions opts = options;
  Progress progress;
  opts.progress = [&progress](std::int64_t s, std::int64_t t) { progress(s, t); };
  std::string name;
  sphcut::RunSummary r;
  if (resume.empty()) {
    const SceneSource source = scene_from(scene_path);
    name = source.scene.name;
    r = sphcut::run_scene(source.scene, source.text, opts);
  } else {
    r = sphcut::resume_run(resume, opts);
    name = "resumed at step " + std::to_string(*r.resumed_from);
  }
  const double sps = r.wall_time > 0 ? static_cast<double>(r.steps_taken()) / r.wall_time : 0;
  std::printf("%s: %lld steps, t = %g, %.1f steps/s (%.3g particle-steps/s), max |d| = %.6g\n",
              name.c_str(), static_cast<long long>(r.steps), r.simulated_time, sps,
              sps * r.material_particles, r.max_displacement);
  std::printf("output: %s (%d frames, particles.pvd, %s%sprobes.csv, summary.json%s%s)\n",
              opts.output_directory.string().c_str(), r.frames,
              r.cutting ? "cut_surfaces.pvd, " : "", r.surface ? "surface meshes, " : "",
              r.checkpoints > 0 ? ", checkpoint.bin" : "",
              r.last_good_checkpoint.empty() ? "" : ", last_good_checkpoint.bin");
  if (r.status == sphcut::RunStatus::Diverged) {
    std::fprintf(stderr, "sphcut: run stopped: %s\n", r.message.c_str());
    return 3;
  }
  return 0;
}

int info(const std::string& scene_path) {
  const sphcut::Scene scene = scene_from(scene_path).scene;
  const sphcut::SceneInfo i = sphcut::describe(scene);
  const double mib = 1.0 / (1024.0 * 1024.0);
  std::printf("scene:              %s\n", scene.name.c_str());
  std::printf("particles:          %d material, %d ghost, %d total\n", i.material_particles,
              i.ghost_particles, i.material_particles + i.ghost_particles);
  std::printf("neighbour pairs:    %zu\n", i.pairs);
  std::printf("memory:             %.2f MiB model + %.2f MiB state\n",
              static_cast<double>(i.model_bytes) * mib, static_cast<double>(i.state_bytes) * mib);
  std::printf("kappa_max:          %.6g (power iteration, %d iterations)\n", i.stability.kappa_max,
              i.stability.iterations);
  std::printf("stable dt:          %.6g (beeman), %.6g (euler_cromer)\n", i.stability.dt_beeman,
              i.stability.dt_euler_cromer);
  if (i.stability.growth_rate > 0)
    std::printf(
        "growing modes:      YES (growth / sqrt(kappa_max) = %.3g): use operator variational\n",
        i.stability.growth_rate);
  else
    std::printf("growing modes:      none\n");
  std::printf("scene dt:           %g (%s)\n", scene.dt,
              scene.dt <= i.stability.dt_limit(scene.integrator.kind) ? "stable" : "UNSTABLE");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sphcut: SPH soft-tissue simulation with cutting"};
  app.set_version_flag("--version", "sphcut 0.1.0");
  app.require_subcommand(1);

  std::string scene_path;
  sphcut::RunOptions options;
  std::string out = "out";
  std::int64_t steps = -1;
  CLI::App* run_cmd = app.add_subcommand("run", "Run a scene (default: the embedded thesis scene)");
  run_cmd->add_option("scene", scene_path, "Scene file (JSON, see docs/scene-format.md)")
      ->check(CLI::ExistingFile);
  run_cmd->add_option("--steps", steps, "Number of steps (overrides the scene)")
      ->check(CLI::NonNegativeNumber);
  CLI::Option* out_opt =
      run_cmd
          ->add_option("--out", out, "Output directory (with --resume: the checkpoint's directory)")
          ->capture_default_str();
  run_cmd->add_option("--threads", options.threads, "OpenMP threads (0: default)")
      ->check(CLI::NonNegativeNumber);
  run_cmd->add_flag("--force", options.force, "Run even if dt is above the stability limit");
  std::int64_t checkpoint_every = -1;
  run_cmd
      ->add_option("--checkpoint-every", checkpoint_every,
                   "Write DIR/checkpoint.bin every N steps (0: none)")
      ->check(CLI::NonNegativeNumber);
  std::string resume;
  CLI::Option* resume_opt =
      run_cmd
          ->add_option("--resume", resume,
                       "Continue the run stored in a checkpoint (its scene, its outputs)")
          ->check(CLI::ExistingFile);
  run_cmd
      ->add_option("--energy-check-every", options.energy_check_interval,
                   "Steps between checks of the total energy against its bound (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);

  std::string info_path;
  CLI::App* info_cmd = app.add_subcommand("info", "Particle counts, memory and stable dt");
  info_cmd->add_option("scene", info_path, "Scene file")->check(CLI::ExistingFile);

  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) {
      if (*resume_opt && !scene_path.empty()) {
        std::fprintf(stderr,
                     "sphcut: --resume continues the scene stored in the checkpoint; give no "
                     "SCENE with it (got '%s')\n",
                     scene_path.c_str());
        return static_cast<int>(CLI::ExitCodes::ExcludesError);
      }
      // A resumed run appends to the outputs beside its checkpoint unless told otherwise.
      options.output_directory = out;
      if (*resume_opt && out_opt->count() == 0) {
        const std::filesystem::path parent = std::filesystem::path(resume).parent_path();
        options.output_directory = parent.empty() ? "." : parent;
      }
      if (steps >= 0) options.steps = steps;
      if (checkpoint_every >= 0) options.checkpoint_every = checkpoint_every;
      return run(scene_path, resume, options);
    }
    return info(info_path);
  } catch (const sphcut::SceneError& e) {
    std::fprintf(stderr, "sphcut: %s\n", e.what());
    return 2;
  } catch (const sphcut::RunError& e) {
    std::fprintf(stderr, "sphcut: %s\n", e.what());
    return 2;
  } catch (const sphcut::CheckpointError& e) {
    std::fprintf(stderr, "sphcut: %s\n", e.what());
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sphcut: error: %s\n", e.what());
    return 1;
  }
}
