#pragma once
// The GL side of the CLI: `sphcut render` (offscreen PNG frames) and `sphcut view` (the
// interactive viewer). Each returns the process's exit code and prints its own messages.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "renderer.hpp"
#include "sphcut/io/replay.hpp"

namespace sphcut::viewer {

// Exit code when no display or no OpenGL 3.3 context can be had.
constexpr int exit_no_display = 5;

// A scene file, a replay file (told apart by their "format" key) or, for an empty path,
// the default scene, as a replay (a scene's scripted scalpel becomes its events). Throws
// SceneError or ReplayError naming the file.
Replay load_source(const std::string& path, bool& is_replay);

struct CameraAngles {
  float azimuth = -1.1f;    // radians
  float elevation = 0.45f;  // radians
  float zoom = 1;           // distance factor on the framing one
};

struct RenderOptions {
  std::filesystem::path output_directory = "frames";
  int width = 960;
  int height = 720;
  std::int64_t every = 0;             // steps between frames; 0: the first and the last only
  std::optional<std::int64_t> steps;  // overrides the replay's
  RenderStyle style;
  CameraAngles camera;
  bool mp4 = false;  // also frames.mp4 via ffmpeg, when it is on the PATH
  bool force = false;
  int threads = 0;
};

int render(const std::string& source, const RenderOptions& options);

struct ViewOptions {
  int width = 1280;
  int height = 800;
  Real speed = 1;                    // simulated time per second; 0: as fast as possible
  bool exit_at_end = false;          // a replay: quit when it has played to its end
  std::filesystem::path screenshot;  // written at exit (and on key P, numbered)
  std::filesystem::path record;      // the session's replay, written at exit and on F2
  std::filesystem::path movie_directory = "movie";  // PNG sequence of key M
  RenderStyle style;
  CameraAngles camera;
  bool paused = false;
  bool force = false;
  int threads = 0;
};

int view(const std::string& source, const ViewOptions& options);

}  // namespace sphcut::viewer
