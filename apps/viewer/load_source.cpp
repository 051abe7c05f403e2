#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "sphcut/io/default_scene.hpp"
#include "viewer.hpp"

namespace sphcut::viewer {

Replay load_source(const std::string& path, bool& is_replay) {
  is_replay = false;
  if (path.empty()) {
    const Scene scene = parse_scene(default_scene_json());
    return replay_of_scene(scene, default_scene_json());
  }
  std::ifstream file(path, std::ios::binary);
  if (!file)
    throw SceneError("scene " + path + ": cannot open the file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << file.rdbuf();
  if (is_replay_text(text.str())) {
    is_replay = true;
    return load_replay(path);
  }
  try {
    const Scene scene = parse_scene(text.str());
    return replay_of_scene(scene, text.str());
  } catch (const SceneError& e) {
    const std::string_view what = e.what();
    throw SceneError("scene " + path + ": " +
                     std::string(what.substr(what.rfind("scene: ", 0) == 0 ? 7 : 0)));
  }
}

}  // namespace sphcut::viewer
