// Replays the scene-parser fuzz inputs through the fuzz target's own check
// (fuzz/scene_parser_check.hpp): the seed corpus fuzz/corpus/scene_parser/ and every crash
// the fuzzer ever found, fuzz/regressions/scene_parser/. Each input must parse into a
// consistent scene or be refused with SceneError; nothing else may escape. A crash kills
// the test: its output names the file it was reading (docs/reliability.md, "Fuzzing").
//
// Findings whose fix is still open live in fuzz/regressions/scene_parser/open/ (listed in
// docs/reliability.md, "Found so far"). They are replayed like the others except under
// AddressSanitizer, where an open finding may crash the test process (the deep-nesting one
// does), so the sanitized suite could not pass until it is fixed: there the test is
// reported as skipped, naming every open input. Once a bug is fixed, move its file up into
// fuzz/regressions/scene_parser/ (and drop its exemption from the check, if it has one).
#include <gtest/gtest.h>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include "../../fuzz/scene_parser_check.hpp"

#if defined(__SANITIZE_ADDRESS__)  // g++
#define SPHCUT_UNDER_ASAN 1
#elif defined(__has_feature)  // clang
#if __has_feature(address_sanitizer)
#define SPHCUT_UNDER_ASAN 1
#endif
#endif

namespace sphcut {
namespace {

namespace fs = std::filesystem;

const fs::path fuzz_directory = fs::path(SPHCUT_SOURCE_DIR) / "fuzz";

// Regular files of `dir`, sorted; none when it does not exist.
std::vector<fs::path> inputs_in(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The input's outcome, or a failure naming the file and what escaped.
testing::AssertionResult replays(const fs::path& file, fuzz::SceneOutcome& outcome) {
  // Printed first, so that the output of a test killed by a crash still names the input.
  std::cout << "replaying " << file.lexically_relative(SPHCUT_SOURCE_DIR).string() << std::endl;
  const std::string text = read_bytes(file);
  try {
    outcome = fuzz::check_scene_input(text);
    return testing::AssertionSuccess();
  } catch (const fuzz::InvariantViolation& e) {
    return testing::AssertionFailure() << file << ": " << e.what();
  } catch (const std::exception& e) {
    return testing::AssertionFailure()
           << file << ": an exception other than SceneError escaped: " << e.what();
  } catch (...) {
    return testing::AssertionFailure() << file << ": a non-std exception escaped";
  }
}

TEST(FuzzRegression, SceneParserSeedCorpus) {
  const std::vector<fs::path> files = inputs_in(fuzz_directory / "corpus" / "scene_parser");
  ASSERT_FALSE(files.empty()) << "no seed inputs in " << fuzz_directory / "corpus/scene_parser";
  int parsed = 0, refused = 0;
  for (const fs::path& file : files) {
    fuzz::SceneOutcome outcome{};
    ASSERT_TRUE(replays(file, outcome));
    // The seeds are named for what they are: invalid_* must be refused, the rest (shipped
    // scenes, valid_*) accepted. A seed that changed sides no longer tests what it was
    // meant to: rename or replace it.
    const bool refused_here = outcome == fuzz::SceneOutcome::Refused;
    EXPECT_EQ(refused_here, file.filename().string().starts_with("invalid_"))
        << file << (refused_here ? " is refused" : " parses");
    (refused_here ? refused : parsed) += 1;
  }
  EXPECT_GT(parsed, 0);
  EXPECT_GT(refused, 0);
}

TEST(FuzzRegression, SceneParserFoundCrashes) {
  // One file per fixed finding (fuzz/regressions/README.md); scripts/fuzz.sh says how to add
  // one. The open ones, in open/, are replayed by SceneParserOpenFindings.
  for (const fs::path& file : inputs_in(fuzz_directory / "regressions" / "scene_parser")) {
    fuzz::SceneOutcome outcome{};
    EXPECT_TRUE(replays(file, outcome));
  }
}

TEST(FuzzRegression, SceneParserOpenFindings) {
  const std::vector<fs::path> files =
      inputs_in(fuzz_directory / "regressions" / "scene_parser" / "open");
#ifdef SPHCUT_UNDER_ASAN
  if (files.empty()) return;
  std::string names;
  for (const fs::path& file : files)
    names += "\n  " + file.lexically_relative(SPHCUT_SOURCE_DIR).string();
  GTEST_SKIP() << files.size()
               << " open finding(s) not replayed under AddressSanitizer, where they may crash "
                  "until fixed (docs/reliability.md, \"Found so far\"):"
               << names;
#else
  for (const fs::path& file : files) {
    fuzz::SceneOutcome outcome{};
    EXPECT_TRUE(replays(file, outcome));
  }
#endif
}

}  // namespace
}  // namespace sphcut
