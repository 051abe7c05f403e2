// sphcut command line: `sphcut run [SCENE]`, `sphcut run --resume FILE`,
// `sphcut run --replay FILE`, `sphcut info [SCENE]`, and with the viewer built
// `sphcut view [SCENE|REPLAY]` and `sphcut render SCENE|REPLAY --out DIR`. Thin: everything it does
// is a library call.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/io/replay.hpp"
#include "sphcut/io/scene.hpp"
#ifdef SPHCUT_HAVE_VIEWER
#include "viewer.hpp"
#endif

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

// `resume` and `replay` empty: a new run of the scene at `scene_path`; otherwise the
// checkpoint to continue or the replay to play.
int run(const std::string& scene_path, const std::string& resume, const std::string& replay,
        const sphcut::RunOptions& options) {
  sphcut::RunOptions opts = options;
  Progress progress;
  opts.progress = [&progress](std::int64_t s, std::int64_t t) { progress(s, t); };
  std::string name;
  sphcut::RunSummary r;
  if (!replay.empty()) {
    const sphcut::Replay loaded = sphcut::load_replay(replay);
    name = loaded.scene.name + " (replay " + replay + ")";
    r = sphcut::run_replay(loaded, opts);
  } else if (resume.empty()) {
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
  if (r.solver && r.solver->solves > 0)
    std::printf(
        "solver: %s, %.1f iterations/step (max %d), largest residual %.3g%s\n",
        r.solver->method == sphcut::KrylovMethod::ConjugateGradient ? "cg" : "bicgstab",
        static_cast<double>(r.solver->iterations_total) / static_cast<double>(r.solver->solves),
        r.solver->iterations_max, r.solver->residual_max,
        r.solver->unconverged > 0
            ? (", " + std::to_string(r.solver->unconverged) + " steps NOT converged").c_str()
            : "");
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
  if (sphcut::is_implicit(scene.integrator.kind))
    std::printf("scene dt:           %g (implicit: %.3gx the explicit limit)\n", scene.dt,
                scene.dt / std::min(i.stability.dt_beeman, i.stability.dt_euler_cromer));
  else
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

  std::string replay;
  CLI::Option* replay_opt =
      run_cmd
          ->add_option("--replay", replay,
                       "Play a replay file headless (its scene, scalpel and events; see "
                       "docs/viewer.md)")
          ->check(CLI::ExistingFile)
          ->excludes(resume_opt);

  std::string info_path;
  CLI::App* info_cmd = app.add_subcommand("info", "Particle counts, memory and stable dt");
  info_cmd->add_option("scene", info_path, "Scene file")->check(CLI::ExistingFile);

  // The viewer's commands: the GL code lives in apps/viewer/ (sphcut_render).
  std::string view_source;
  CLI::App* view_cmd = app.add_subcommand(
      "view", "Open the interactive viewer on a scene or a replay (default: the thesis scene)");
  view_cmd->add_option("source", view_source, "Scene or replay file (JSON)")
      ->check(CLI::ExistingFile);
  std::string render_source;
  CLI::App* render_cmd = app.add_subcommand(
      "render", "Play a scene or a replay headless and write PNG frames drawn offscreen");
  render_cmd->add_option("source", render_source, "Scene or replay file (JSON)")
      ->check(CLI::ExistingFile);
#ifdef SPHCUT_HAVE_VIEWER
  sphcut::viewer::ViewOptions view;
  sphcut::viewer::RenderOptions render;
  std::string view_body = "surface", render_body = "surface", view_colour = "speed",
              render_colour = "speed";
  const std::map<std::string, sphcut::viewer::BodyStyle> bodies = {
      {"surface", sphcut::viewer::BodyStyle::Surface},
      {"splats", sphcut::viewer::BodyStyle::Splats},
      {"none", sphcut::viewer::BodyStyle::None}};
  const std::map<std::string, sphcut::viewer::ParticleColour> colours = {
      {"speed", sphcut::viewer::ParticleColour::Speed},
      {"kind", sphcut::viewer::ParticleColour::Kind}};
  auto style_options = [&](CLI::App* cmd, std::string& body, std::string& colour,
                           sphcut::viewer::RenderStyle& style, sphcut::viewer::CameraAngles& cam,
                           int& width, int& height, int& threads, bool& force) {
    cmd->add_option("--body", body, "How the body is drawn: surface, splats or none")
        ->check(CLI::IsMember({"surface", "splats", "none"}))
        ->capture_default_str();
    cmd->add_flag("--particles", style.particles, "Draw the particles as spheres");
    cmd->add_flag("--ghosts", style.ghosts, "With --particles: the ghost particles too");
    cmd->add_option("--colour", colour, "Particle colour: speed (|u|) or kind")
        ->check(CLI::IsMember({"speed", "kind"}))
        ->capture_default_str();
    cmd->add_option("--azimuth", cam.azimuth, "Camera azimuth about +z (radians)")
        ->capture_default_str();
    cmd->add_option("--elevation", cam.elevation, "Camera elevation (radians)")
        ->capture_default_str();
    cmd->add_option("--zoom", cam.zoom, "Camera distance factor (< 1: closer)")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--width", width, "Image width in pixels")
        ->check(CLI::Range(16, 8192))
        ->capture_default_str();
    cmd->add_option("--height", height, "Image height in pixels")
        ->check(CLI::Range(16, 8192))
        ->capture_default_str();
    cmd->add_option("--threads", threads, "OpenMP threads (0: default)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--force", force, "Run even if dt is above the stability limit");
  };
  style_options(view_cmd, view_body, view_colour, view.style, view.camera, view.width, view.height,
                view.threads, view.force);
  view_cmd->add_option("--speed", view.speed, "Simulated time per second (0: as fast as possible)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  view_cmd->add_flag("--exit-at-end", view.exit_at_end,
                     "Quit when the replay (or the scene's steps) has played to its end");
  view_cmd->add_option("--screenshot", view.screenshot, "Write a PNG of the last frame at exit");
  view_cmd->add_option("--record", view.record,
                       "Write the session's replay here at exit (and on F2)");
  view_cmd->add_option("--movie-dir", view.movie_directory, "Where key M writes its PNG frames")
      ->capture_default_str();
  view_cmd->add_flag("--paused", view.paused, "Start paused");
  style_options(render_cmd, render_body, render_colour, render.style, render.camera, render.width,
                render.height, render.threads, render.force);
  render_cmd->add_option("--out", render.output_directory, "Output directory for the frames")
      ->capture_default_str();
  render_cmd
      ->add_option("--every", render.every, "Steps between frames (0: the first and the last only)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  std::int64_t render_steps = -1;
  render_cmd->add_option("--steps", render_steps, "Number of steps (overrides the replay's)")
      ->check(CLI::NonNegativeNumber);
  render_cmd->add_flag("--mp4", render.mp4, "Also make frames.mp4 with ffmpeg, if it is there");
#endif

  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) {
      if (*replay_opt && !scene_path.empty()) {
        std::fprintf(stderr,
                     "sphcut: --replay plays the scene stored in the replay; give no SCENE with "
                     "it (got '%s')\n",
                     scene_path.c_str());
        return static_cast<int>(CLI::ExitCodes::ExcludesError);
      }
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
      return run(scene_path, resume, replay, options);
    }
    if (*view_cmd || *render_cmd) {
#ifdef SPHCUT_HAVE_VIEWER
      if (*view_cmd) {
        view.style.body = bodies.at(view_body);
        view.style.colour = colours.at(view_colour);
        return sphcut::viewer::view(view_source, view);
      }
      render.style.body = bodies.at(render_body);
      render.style.colour = colours.at(render_colour);
      if (render_steps >= 0) render.steps = render_steps;
      return sphcut::viewer::render(render_source, render);
#else
      std::fprintf(stderr,
                   "sphcut: this sphcut was built without the viewer (its GL packages were "
                   "missing at configure time; scripts/setup.sh installs them)\n");
      return 5;
#endif
    }
    return info(info_path);
  } catch (const sphcut::SceneError& e) {
    std::fprintf(stderr, "sphcut: %s\n", e.what());
    return 2;
  } catch (const sphcut::ReplayError& e) {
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
