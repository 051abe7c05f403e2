#pragma once
#include <string_view>

namespace sphcut {
// The JSON text of the default scene (SPHCUT_DEFAULT_SCENE in CMakeLists.txt:
// scenes/thesis_vertical_cut.json), embedded at build time.
std::string_view default_scene_json();
}  // namespace sphcut
