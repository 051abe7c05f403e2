#pragma once
// What the viewer's tests share: running the CLI, reading its PNGs, a short replay.
#include <array>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sphcut/io/default_scene.hpp"
#include "sphcut/io/replay.hpp"

namespace sphcut::test {

namespace fs = std::filesystem;

struct Command {
  int status = -1;     // exit code
  std::string output;  // stdout and stderr
};

inline Command run_command(const std::string& command) {
  Command c;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return c;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    c.output.append(buffer.data(), n);
  const int s = pclose(pipe);
  c.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  return c;
}

inline std::string cli() { return SPHCUT_CLI; }

inline std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The default scene's run (the thesis vertical cut) as a replay, cut short at `steps`
// (the cut is through at step 131, the pieces apart by step 200).
inline fs::path short_replay(const fs::path& dir, std::int64_t steps = 200) {
  fs::create_directories(dir);
  Replay r = replay_of_scene(default_scene(), default_scene_json());
  r.steps = steps;
  while (!r.events.empty() && r.events.back().step > steps) r.events.pop_back();
  const fs::path file = dir / "short.replay.json";
  write_replay(file, r);
  return file;
}

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};

Image read_png(const fs::path& file);

// The fraction of pixels that show the organ: its red-dominated colour (the renderer's
// organ colour under any of its lighting), not the grey background, the blue cut surfaces
// or the steel blade.
inline double organ_fraction(const Image& image) {
  std::size_t organ = 0;
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  for (std::size_t i = 0; i < n; ++i) {
    const int r = image.rgb[3 * i], g = image.rgb[3 * i + 1], b = image.rgb[3 * i + 2];
    if (r > g + 40 && r > b + 40) ++organ;
  }
  return n ? static_cast<double>(organ) / static_cast<double>(n) : 0;
}

}  // namespace sphcut::test
