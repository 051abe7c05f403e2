#include "sphcut/driver/run.hpp"

#include <gtest/gtest.h>
#include <omp.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

fs::path fresh_directory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sphcut_run_test_" + name);
  fs::remove_all(dir);
  return dir;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Run, DefaultSceneWritesEveryOutput) {
  Scene scene = default_scene();
  RunOptions options;
  options.output_directory = fresh_directory("default");
  options.steps = 100;
  const RunSummary r = run_scene(scene, options);
  EXPECT_EQ(r.status, RunStatus::Completed);
  EXPECT_EQ(r.steps, 100);
  EXPECT_EQ(r.material_particles, 729);
  EXPECT_EQ(r.ghost_particles, 1468);
  const fs::path& dir = options.output_directory;
  // Frames at steps 0, 50, 100 (interval 50 in the scene).
  for (const char* f : {"particles_000000.vtu", "particles_000050.vtu", "particles_000100.vtu",
                        "particles.pvd", "probes.csv", "summary.json"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_EQ(r.frames, 3);
  const nlohmann::json summary = nlohmann::json::parse(read(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "completed");
  EXPECT_EQ(summary["particles"]["material"], 729);
  EXPECT_EQ(summary["particles"]["ghost"], 1468);
  EXPECT_EQ(summary["steps"], 100);
  EXPECT_NEAR(summary["simulated_time"].get<double>(), 1.0, 1e-12);
  for (const char* key :
       {"wall_time_s", "steps_per_second", "max_displacement", "kinetic_energy", "elastic_energy"})
    EXPECT_TRUE(summary[key].is_number()) << key;
  // probes.csv: header plus one line per step, including step 0.
  const std::string csv = read(dir / "probes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 102);
  EXPECT_EQ(csv.rfind("step,time,center_dx,center_dy,center_dz,top_center_dx", 0), 0u);
}

TEST(Run, RefusesTimeStepAboveStabilityLimitUnlessForced) {
  Scene scene = default_scene();
  scene.dt = 1.0;
  scene.steps = 5;
  RunOptions options;
  options.output_directory = fresh_directory("refuse");
  try {
    run_scene(scene, options);
    FAIL() << "expected a RunError";
  } catch (const RunError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("time.dt = 1"), std::string::npos) << m;
    EXPECT_NE(m.find("largest stable explicit step"), std::string::npos) << m;
    EXPECT_NE(m.find("--force"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(options.output_directory / "summary.json"));
}

TEST(Run, DivergenceStopsAtOnceNamingStepAndParticleAndKeepsOutput) {
  Scene scene = default_scene();
  scene.dt = 1.0;  // ~20x the limit: the run blows up within a few hundred steps
  scene.steps = 100000;
  scene.output_interval = 1;
  RunOptions options;
  options.output_directory = fresh_directory("diverge");
  options.force = true;
  const RunSummary r = run_scene(scene, options);
  ASSERT_EQ(r.status, RunStatus::Diverged);
  EXPECT_LT(r.steps, 100000);
  EXPECT_NE(r.message.find("at step " + std::to_string(r.steps)), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("particle "), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("dt"), std::string::npos) << r.message;
  // The frames before the blow-up are all there and finite, the failing one is not written.
  const fs::path& dir = options.output_directory;
  EXPECT_EQ(r.frames, r.steps);  // frames 0 .. steps-1
  EXPECT_TRUE(fs::exists(dir / "particles.pvd"));
  const nlohmann::json summary = nlohmann::json::parse(read(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "diverged");
  EXPECT_EQ(summary["message"], r.message);
}

// A blow-up is caught while the numbers are still finite: the displacement runs away.
TEST(Run, RunawayDisplacementStopsTheRunBeforeOverflow) {
  Scene scene = default_scene();
  scene.dt = 1.0;
  scene.steps = 500;  // measured: |d| ~ 1e278 at step 500, still finite
  scene.output_interval = 0;
  RunOptions options;
  options.output_directory = fresh_directory("runaway");
  options.force = true;
  const RunSummary r = run_scene(scene, options);
  ASSERT_EQ(r.status, RunStatus::Diverged);
  EXPECT_NE(r.message.find("runaway displacement"), std::string::npos) << r.message;
  EXPECT_LT(r.steps, 100);
}

TEST(Run, IsDeterministicAcrossRepeatsAndThreadCounts) {
  Scene scene = default_scene();
  scene.model.body.counts = {24, 20, 20};  // above the parallel threshold
  scene.model.body.spacing = 0.1;
  scene.dt = 0.002;
  const Model model = build_model(scene.model);
  auto run_with = [&](int threads) {
    omp_set_num_threads(threads);
    State s = initial_state(model, scene);
    for (int i = 0; i < 20; ++i) step(model, s, scene.dt, scene.integrator);
    return s.displacement;
  };
  const std::vector<Vec3> one = run_with(1), two = run_with(2), again = run_with(2);
  omp_set_num_threads(omp_get_num_procs());
  for (std::size_t p = 0; p < one.size(); ++p) {
    ASSERT_EQ(one[p], two[p]) << p;  // bit-identical: every row is summed in the same order
    ASSERT_EQ(two[p], again[p]) << p;
  }
}

TEST(Run, NearestMaterialParticleSnapsProbes) {
  const Model model = build_model(default_scene().model);
  const Index p = nearest_material_particle(model, Vec3(1.125, 1.125, 1.125));
  EXPECT_EQ(model.lattice.coord_of(p), (Int3{4, 4, 4}));
}

// The CLI end to end: exit codes and messages for success, a bad scene and a refusal.
TEST(Cli, RunInfoAndErrors) {
  const fs::path dir = fresh_directory("cli");
  fs::create_directories(dir);
  const std::string cli = SPHCUT_CLI;
  auto status = [](const std::string& cmd) {
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  EXPECT_EQ(status(cli + " run --steps 20 --out " + (dir / "out").string() + " 2>/dev/null"), 0);
  EXPECT_TRUE(fs::exists(dir / "out" / "summary.json"));
  EXPECT_EQ(status(cli + " info > " + (dir / "info.txt").string()), 0);
  const std::string info = read(dir / "info.txt");
  EXPECT_NE(info.find("729 material, 1468 ghost, 2197 total"), std::string::npos) << info;
  EXPECT_NE(info.find("stable dt"), std::string::npos) << info;

  std::ofstream(dir / "bad.json") << R"({"material": {"poisson_ratio": 0.5}})";
  EXPECT_EQ(
      status(cli + " run " + (dir / "bad.json").string() + " 2> " + (dir / "err.txt").string()), 2);
  EXPECT_NE(read(dir / "err.txt").find("material.poisson_ratio = 0.5"), std::string::npos);

  std::ofstream(dir / "fast.json") << R"({"time": {"dt": 1.0, "steps": 3}})";
  EXPECT_EQ(status(cli + " run " + (dir / "fast.json").string() + " --out " +
                   (dir / "fast").string() + " 2> " + (dir / "err2.txt").string()),
            2);
  EXPECT_NE(read(dir / "err2.txt").find("largest stable explicit step"), std::string::npos);
}

}  // namespace
}  // namespace sphcut
