// Replays the replay-reader fuzz target's seed corpus (fuzz/corpus/replay/) through the
// target's own check (fuzz/replay_check.hpp): files named valid_* must parse into a
// consistent replay that plays, invalid_* must be refused with ReplayError, and nothing
// else may escape. Crashes the fuzzer finds go to fuzz/regressions/replay/, replayed here
// too (docs/reliability.md, "Fuzzing").
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include "../../fuzz/replay_check.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> inputs_in(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(ReplayFuzzCorpus, SeedsParseOrAreRefusedAsNamed) {
  const fs::path fuzz = fs::path(SPHCUT_SOURCE_DIR) / "fuzz";
  std::vector<fs::path> files = inputs_in(fuzz / "corpus" / "replay");
  ASSERT_GE(files.size(), 10u);
  for (const fs::path& f : inputs_in(fuzz / "regressions" / "replay")) files.push_back(f);
  for (const fs::path& file : files) {
    std::cout << "replaying " << file.filename().string() << std::endl;
    std::ifstream in(file, std::ios::binary);
    const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    fuzz::ReplayOutcome outcome{};
    try {
      outcome = fuzz::check_replay_input(text);
    } catch (const std::exception& e) {
      ADD_FAILURE() << file << ": " << e.what();
      continue;
    }
    const std::string name = file.filename().string();
    if (name.rfind("valid_", 0) == 0) {
      EXPECT_EQ(outcome, fuzz::ReplayOutcome::Parsed) << name;
    } else if (name.rfind("invalid_", 0) == 0) {
      EXPECT_EQ(outcome, fuzz::ReplayOutcome::Refused) << name;
    }
  }
}

}  // namespace
}  // namespace sphcut
