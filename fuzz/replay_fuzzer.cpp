// libFuzzer target for the replay reader (sphcut::parse_replay) and the start of playing
// what it accepts. An input passes when it parses into a consistent replay that plays, or
// is refused with ReplayError; any other exception, a broken invariant (replay_check.hpp),
// a sanitizer report or a crash is a finding. Build and run: scripts/fuzz.sh
// (docs/reliability.md, "Fuzzing").
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "replay_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  sphcut::fuzz::check_replay_input(text);  // throws on a finding: libFuzzer reports the abort
  return 0;
}
