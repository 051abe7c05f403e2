#pragma once
#include <string_view>

namespace sphcut {
// The JSON text of scenes/thesis_prestretch.json, embedded at build time.
std::string_view default_scene_json();
}  // namespace sphcut
