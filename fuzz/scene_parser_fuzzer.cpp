// libFuzzer target for the scene parser (sphcut::parse_scene). An input passes when it
// parses into a consistent scene or is refused with SceneError; any other exception, a
// broken invariant (scene_parser_check.hpp), a sanitizer report or a crash is a finding.
// Build and run: scripts/fuzz.sh (docs/reliability.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scene_parser_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  sphcut::fuzz::check_scene_input(text);  // throws on a finding: libFuzzer reports the abort
  return 0;
}
