// Every scene shipped in scenes/ loads, is within its explicit stability limit, has no
// growing modes, and runs a few steps to a finite result: a shipped scene that `sphcut run`
// would refuse, or that blows up, is a bug in the scene (or in the code).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

const fs::path& scenes_directory() {
  static const fs::path dir = fs::path(SPHCUT_SOURCE_DIR) / "scenes";
  return dir;
}

std::vector<fs::path> shipped_scenes() {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(scenes_directory(), ec))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// A GoogleTest parameter name: the file's stem with anything but [A-Za-z0-9] as '_'.
std::string test_name(const testing::TestParamInfo<fs::path>& info) {
  std::string name = info.param.stem().string();
  for (char& c : name)
    if (std::isalnum(static_cast<unsigned char>(c)) == 0) c = '_';
  return name;
}

TEST(ShippedScenes, DirectoryHoldsTheDefaultScene) {
  const std::vector<fs::path> files = shipped_scenes();
  ASSERT_FALSE(files.empty()) << "no *.json in " << scenes_directory();
  EXPECT_NE(std::find(files.begin(), files.end(), scenes_directory() / "thesis_prestretch.json"),
            files.end());
}

class ShippedScene : public testing::TestWithParam<fs::path> {};

TEST_P(ShippedScene, LoadsIsStableAndRuns) {
  const fs::path& file = GetParam();
  Scene scene;
  ASSERT_NO_THROW(scene = load_scene(file)) << file;

  const SceneInfo info = describe(scene);
  EXPECT_GT(info.material_particles, 0);
  const Real limit = info.stability.dt_limit(scene.integrator.kind);
  EXPECT_GT(limit, 0);
  EXPECT_LE(scene.dt, limit) << "time.dt is above the explicit stability limit";
  EXPECT_EQ(info.stability.growth_rate, 0) << "growing modes: `sphcut run` would refuse it";

  RunOptions options;
  options.output_directory =
      fs::temp_directory_path() / ("sphcut_shipped_scene_" + file.stem().string());
  fs::remove_all(options.output_directory);
  options.steps = 20;
  RunSummary r;
  ASSERT_NO_THROW(r = run_scene(scene, options)) << file;
  EXPECT_EQ(r.status, RunStatus::Completed) << r.message;
  EXPECT_EQ(r.steps, 20);
  EXPECT_TRUE(std::isfinite(r.max_displacement));
  EXPECT_TRUE(fs::exists(options.output_directory / "summary.json"));
  fs::remove_all(options.output_directory);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, ShippedScene, testing::ValuesIn(shipped_scenes()),
                         test_name);

}  // namespace
}  // namespace sphcut
