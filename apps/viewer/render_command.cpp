// `sphcut render SCENE|REPLAY --out DIR`: plays the replay (a scene's own run) headless and
// draws frames offscreen into DIR/frame_NNNNN.png, with DIR/frames.csv saying which step
// and time each shows.
#include <omp.h>

#include <cstdio>
#include <cstdlib>

#include "gl_context.hpp"
#include "png.hpp"
#include "sphcut/driver/live_simulation.hpp"
#include "sphcut/io/atomic_file.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "viewer.hpp"

namespace sphcut::viewer {

OrbitCamera camera_for(const Scene& scene, const CameraAngles& angles) {
  OrbitCamera c;
  const Vec3 lo = scene.model.body.origin, hi = lo + scene.model.body.extent();
  c.frame(lo.cast<float>(), hi.cast<float>());
  c.azimuth = angles.azimuth;
  c.elevation = angles.elevation;
  c.zoom(angles.zoom);
  return c;
}

int render(const std::string& source, const RenderOptions& options) {
  bool is_replay = false;
  Replay replay = load_source(source, is_replay);
  if (options.steps) replay.steps = *options.steps;
  if (options.threads > 0) omp_set_num_threads(options.threads);
  std::string error;
  const auto context = GlContext::offscreen(error);
  if (!context) {
    std::fprintf(stderr, "sphcut render: %s\n", error.c_str());
    return exit_no_display;
  }
  Renderer renderer;
  const OffscreenTarget target(options.width, options.height);
  target.bind();

  const std::filesystem::path& dir = options.output_directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    std::fprintf(stderr, "sphcut render: cannot create output directory '%s': %s\n",
                 dir.string().c_str(), ec.message().c_str());
    return 2;
  }

  LiveSimulation sim(replay, options.force);
  OrganSurface surface(replay.scene.surface.value_or(SurfaceSettings{}),
                       replay.scene.model.body.spacing);
  RenderStyle style = options.style;
  style.spacing = replay.scene.model.body.spacing;
  style.blade_length = replay.scalpel.blade.length;
  const OrbitCamera camera = camera_for(replay.scene, options.camera);

  std::string csv = "frame,step,time,file\n";
  int frames = 0;
  SimulationFrame last;
  auto draw = [&] {
    last = frame_of(sim, style.body == BodyStyle::Surface ? &surface : nullptr);
    renderer.draw(last, camera, style, options.width, options.height);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", frames);
    write_png(dir / name, options.width, options.height,
              read_pixels(options.width, options.height));
    char line[96];
    std::snprintf(line, sizeof line, "%d,%lld,%.17g,%s\n", frames,
                  static_cast<long long>(last.step), last.time, name);
    csv += line;
    ++frames;
  };
  std::size_t next = 0;
  auto apply_due = [&] {
    for (; next < replay.events.size() && replay.events[next].step <= sim.state().step; ++next)
      sim.apply(replay.events[next]);
  };
  apply_due();
  draw();
  while (sim.state().step < replay.steps) {
    if (!sim.step()) {
      std::fprintf(stderr, "sphcut render: the simulation blew up at step %lld\n",
                   static_cast<long long>(sim.state().step));
      write_file_atomically(dir / "frames.csv", csv);
      return 3;
    }
    apply_due();
    const std::int64_t n = sim.state().step;
    if (n == replay.steps || (options.every > 0 && n % options.every == 0)) draw();
  }
  write_file_atomically(dir / "frames.csv", csv);
  std::printf("render: %d frames of %dx%d in %s (%s)\n", frames, options.width, options.height,
              dir.string().c_str(), context->description().c_str());
  if (!last.surface.triangles.empty()) {
    const MeshAnalysis a = analyse_mesh(last.surface);
    std::printf("last frame: step %lld, t = %g, surface %zu components, %d triangles%s\n",
                static_cast<long long>(last.step), last.time, a.components.size(), a.triangles,
                a.closed_manifold ? ", closed" : "");
  }
  if (options.mp4) {
    if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
      std::printf("render: no ffmpeg on the PATH, so no frames.mp4 (the PNG frames are there)\n");
    } else {
      const std::string cmd =
          "ffmpeg -loglevel error -y -framerate 25 -i '" + (dir / "frame_%05d.png").string() +
          "' -c:v libx264 -pix_fmt yuv420p -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' '" +
          (dir / "frames.mp4").string() + "'";
      if (std::system(cmd.c_str()) == 0)
        std::printf("render: %s\n", (dir / "frames.mp4").string().c_str());
      else
        std::fprintf(stderr, "sphcut render: ffmpeg failed; the PNG frames are there\n");
    }
  }
  return 0;
}

}  // namespace sphcut::viewer
