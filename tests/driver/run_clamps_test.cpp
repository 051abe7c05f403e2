// The run loop with clamps (scene key "clamps"): clamps.csv and the summary's reactions,
// thread-count independence, and a cut through a clamped region.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;
using test_support::read_file;

// A 6 x 4 x 4 block of spacing 0.25 with its -x end clamped by a half-space and the +x
// end lifted by a clamp moving between keyframes, under gravity.
nlohmann::json block_scene() {
  return nlohmann::json::parse(R"({
    "name": "clamped_block",
    "material": {"youngs_modulus": 1.0, "poisson_ratio": 0.3, "relaxation_time": 0.2, "density": 1.0},
    "body": {"particles": [6, 4, 4], "spacing": 0.25},
    "gravity": [0, 0, -0.1],
    "time": {"dt": 0.01, "steps": 60},
    "output": {"interval": 0},
    "clamps": [
      {"name": "root", "region": {"half_space": {"point": [0.3, 0, 0], "normal": [1, 0, 0]}}},
      {"name": "lift", "region": {"box": {"min": [1.2, 0, 0], "max": [1.5, 1, 1]}},
       "motion": {"affine": [{"time": 0, "displacement": [0, 0, 0]},
                             {"time": 0.5, "displacement": [0, 0, 0.05]}]}}
    ]
  })");
}

RunSummary run_text(const std::string& text, const fs::path& dir, int threads) {
  fs::remove_all(dir);
  RunOptions o;
  o.output_directory = dir;
  o.threads = threads;
  return run_scene(parse_scene(text), text, o);
}

TEST(RunClamps, WritesReactionsPerStepAndIsThreadCountIndependent) {
  const std::string text = block_scene().dump();
  const fs::path one = fs::temp_directory_path() / "sphcut_run_clamps_1";
  const fs::path two = fs::temp_directory_path() / "sphcut_run_clamps_2";
  const RunSummary a = run_text(text, one, 1);
  const RunSummary b = run_text(text, two, 2);
  ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
  ASSERT_EQ(a.clamps.size(), 2u);
  EXPECT_EQ(a.clamps[0].name, "root");
  EXPECT_EQ(a.clamps[0].particles, 4 * 4);  // the layer x = 0.125, behind the plane x = 0.3
  const std::string csv = read_file(one / "clamps.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "step,time,root_fx,root_fy,root_fz,lift_fx,lift_fy,lift_fz");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 62);  // header, step 0, 60 steps
  EXPECT_EQ(csv, read_file(two / "clamps.csv"));            // bit-identical for 1 and 2 threads
  EXPECT_EQ(read_file(one / "probes.csv"), read_file(two / "probes.csv"));
  const auto summary = nlohmann::json::parse(read_file(one / "summary.json"));
  EXPECT_EQ(summary["clamps"][1]["name"], "lift");
  // The lifted end pulls the block up: the tissue pulls the lift clamp down.
  EXPECT_LT(a.clamps[1].reaction.z(), 0);
  fs::remove_all(one);
  fs::remove_all(two);
}

// A scalpel through the clamped root and the free part next to it: the run stays finite and
// the clamped particles keep the clamp's motion (thesis Future Work: cuts at fixed boundaries).
TEST(RunClamps, CutThroughAClampedRegionRunsAndKeepsTheClamp) {
  nlohmann::json j = block_scene();
  j["cutting"] = nlohmann::json::parse(R"({
    "method": "split", "positions": "reference", "blade": {"length": 2.0},
    "path": [{"time": 0.0, "tip": [-0.3, 0.5, -0.5], "edge": [0, 0, 1]},
             {"time": 0.4, "tip": [1.8, 0.5, -0.5], "edge": [0, 0, 1]}]})");
  const fs::path dir = fs::temp_directory_path() / "sphcut_run_clamps_cut";
  const RunSummary r = run_text(j.dump(), dir, 0);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  ASSERT_TRUE(r.cutting.has_value());
  EXPECT_GT(r.cutting->pairs_severed, 0);
  EXPECT_TRUE(std::isfinite(r.max_displacement));
  EXPECT_TRUE(std::isfinite(r.clamps[0].reaction.z()));
  fs::remove_all(dir);
}

// Clamps with the implicit integrators (the clamped rows eliminated): the block scene with a
// cut through the clamped root at 10x the step above, bit-identical for 1 and 2 threads and
// with the reactions of the explicit run at the end. Both are at rest by then: T = 2 makes
// even the slowest mode overdamped, decaying as exp(-0.6 t) (its kappa ~ 2), 3e-3 after
// the 10 time units.
TEST(RunClamps, ImplicitIntegratorsHoldTheClampsThroughACut) {
  nlohmann::json j = block_scene();
  j["material"]["relaxation_time"] = 2.0;
  j["time"]["steps"] = 100;
  j["time"]["dt"] = 0.1;
  j["cutting"] = nlohmann::json::parse(R"({
    "method": "split", "positions": "reference", "blade": {"length": 2.0},
    "path": [{"time": 0.0, "tip": [-0.3, 0.5, -0.5], "edge": [0, 0, 1]},
             {"time": 0.4, "tip": [0.9, 0.5, -0.5], "edge": [0, 0, 1]}]})");
  nlohmann::json explicit_scene = j;
  explicit_scene["time"]["dt"] = 0.002;  // within the viscous limit of T = 2
  explicit_scene["time"]["steps"] = 5000;
  const fs::path reference_dir = fs::temp_directory_path() / "sphcut_run_clamps_beeman";
  const RunSummary reference = run_text(explicit_scene.dump(), reference_dir, 0);
  ASSERT_EQ(reference.status, RunStatus::Completed) << reference.message;
  for (const char* integrator : {"backward_euler", "newmark"})
    for (const char* preconditioner : {"block_jacobi", "cholesky", "multigrid"}) {
      SCOPED_TRACE(std::string(integrator) + " " + preconditioner);
      j["time"]["integrator"] = integrator;
      j["time"]["solver"] = {{"tolerance", 1e-10}, {"preconditioner", preconditioner}};
      const std::string text = j.dump();
      const fs::path one = fs::temp_directory_path() / "sphcut_run_clamps_implicit_1";
      const fs::path two = fs::temp_directory_path() / "sphcut_run_clamps_implicit_2";
      const RunSummary a = run_text(text, one, 1);
      const RunSummary b = run_text(text, two, 2);
      ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
      ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
      ASSERT_TRUE(a.solver && a.cutting);
      EXPECT_GT(a.cutting->pairs_severed, 0);
      EXPECT_EQ(a.solver->unconverged, 0);
      EXPECT_EQ(read_file(one / "clamps.csv"), read_file(two / "clamps.csv"));
      EXPECT_EQ(read_file(one / "probes.csv"), read_file(two / "probes.csv"));
      for (std::size_t c = 0; c < 2; ++c) {
        const Vec3 ra = a.clamps[c].reaction, re = reference.clamps[c].reaction;
        std::printf("%s %s clamp %zu: reaction %.6g %.6g %.6g, explicit %.6g %.6g %.6g\n",
                    integrator, preconditioner, c, ra.x(), ra.y(), ra.z(), re.x(), re.y(), re.z());
        // The same cut model at (nearly) the same rest state: within 2 % of the largest
        // component (the explicit run's residual motion after 3 time units).
        EXPECT_LT((ra - re).norm(), 0.02 * re.norm());
      }
      fs::remove_all(one);
      fs::remove_all(two);
    }
  fs::remove_all(reference_dir);
}

// The shipped liver scene (clamped bed, scalpel) runs with an implicit integrator at 40x
// its explicit step through the whole cut.
TEST(RunClamps, LiverSceneRunsImplicitThroughTheCut) {
  const fs::path scene_file = fs::path(SPHCUT_SOURCE_DIR) / "scenes" / "liver_clamped_si.json";
  nlohmann::json j = nlohmann::json::parse(read_file(scene_file));
  j["body"]["mesh"] = (fs::path(SPHCUT_SOURCE_DIR) / "scenes" / "meshes" / "liver.obj").string();
  j["time"]["integrator"] = "newmark";
  j["time"]["dt"] = 0.01;
  j["time"]["steps"] = 25;  // 0.25 s: past the blade's way out at 0.21 s
  j["time"]["solver"] = {{"tolerance", 1e-6}};
  j["output"]["interval"] = 0;
  const fs::path dir = fs::temp_directory_path() / "sphcut_run_clamps_liver_implicit";
  const RunSummary r = run_text(j.dump(), dir, 0);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  ASSERT_TRUE(r.solver && r.cutting);
  std::printf(
      "liver implicit: %lld solves, %.2f iterations per step, %lld factorisations, "
      "%lld pairs severed, bed reaction z %.4g N\n",
      static_cast<long long>(r.solver->solves),
      static_cast<double>(r.solver->iterations_total) / static_cast<double>(r.solver->solves),
      static_cast<long long>(r.solver->factorisations),
      static_cast<long long>(r.cutting->pairs_severed), r.clamps[0].reaction.z());
  EXPECT_GT(r.cutting->pairs_severed, 0);
  EXPECT_EQ(r.solver->unconverged, 0);
  // The bed carries the organ (4.6 N, the scene's description) give or take its motion.
  EXPECT_LT(r.clamps[0].reaction.z(), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sphcut
