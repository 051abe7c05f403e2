// A scene with a scripted scalpel, run headless: the cut happens in the run loop, and the
// outputs show it (cut surfaces, hybrid particles, summary figures).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sphcut/driver/run.hpp"
#include "test_support.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;
using test_support::read_file;

// The thesis cube (prestretched by d = 0.1 x between its clamped x faces, no gravity) and
// a vertical blade, longer than the cube is high, swept along y through the plane x = 1.0
// from outside to outside between t = 0 and t = 1.
Scene vertical_cut_scene(CutMethod method = CutMethod::Split) {
  Scene s;
  s.model.material = {0.7, 0.3, 0.2, 1.0};
  s.model.body.counts = {9, 9, 9};
  s.model.body.spacing = 0.25;
  for (Face f : {Face::MinusX, Face::PlusX}) {
    FaceCondition& c = s.model.boundaries.faces[static_cast<int>(f)];
    c.type = FaceType::Fixed;
    c.displacement.gradient = Mat3::Zero();
    c.displacement.gradient(0, 0) = 0.1;
  }
  s.initial_displacement.gradient = s.model.boundaries.faces[0].displacement.gradient;
  s.dt = 0.01;
  s.steps = 400;
  s.output_interval = 100;
  SceneCutting cutting;
  cutting.settings.method = method;
  cutting.settings.blade.length = 3.0;
  // Tip below the body, edge pointing up through it.
  cutting.path.keyframes = {{0.0, Vec3(1.0, -0.5, -0.4), Vec3::UnitZ()},
                            {1.0, Vec3(1.0, 2.75, -0.4), Vec3::UnitZ()}};
  s.cutting = cutting;
  return s;
}

TEST(RunCutting, ScriptedVerticalCutSplitsTheBodyAndReportsIt) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_run_cutting_split";
  fs::remove_all(dir);
  RunOptions options;
  options.output_directory = dir;
  const RunSummary r = run_scene(vertical_cut_scene(), options);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  ASSERT_TRUE(r.cutting);
  // The blade is in contact (within dx sqrt 3 / 2 of a particle) over about 2.4 of its
  // path: one surface per dx sqrt 3 = 0.433 of motion, plus the one at the exit.
  EXPECT_GE(r.cutting->surfaces, 5);
  // The plane x = 1.0 runs between lattice columns 3 and 4: 81 hybrids on each side, and
  // each of them loses its 9 (fewer at the faces) neighbours across: 1350 pairs.
  EXPECT_EQ(r.hybrid_particles, 162);
  EXPECT_EQ(r.cutting->pairs_severed, 1350);
  EXPECT_GT(r.cutting->pairs_severed, 0);
  EXPECT_GT(r.hybrid_particles, 0);
  EXPECT_GE(r.cutting->seconds, 0);

  const nlohmann::json summary = nlohmann::json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(summary["cutting"]["cut_surfaces"], r.cutting->surfaces);
  EXPECT_EQ(summary["cutting"]["hybrid_particles"], r.hybrid_particles);
  EXPECT_EQ(summary["cutting"]["method"], "split");
  // One cut-surface file per frame, indexed; the last one holds every surface.
  const std::string last = read_file(dir / "cut_surfaces_000400.vtp");
  EXPECT_NE(last.find("NumberOfPolys=\"" + std::to_string(r.cutting->surfaces) + "\""),
            std::string::npos);
  EXPECT_NE(read_file(dir / "cut_surfaces.pvd").find("cut_surfaces_000000.vtp"), std::string::npos);
  // Hybrids are a kind of their own in the particle output.
  const std::string vtu = read_file(dir / "particles_000400.vtu");
  const std::size_t kinds = vtu.find("Name=\"kind\"");
  ASSERT_NE(kinds, std::string::npos);
  const std::string values = vtu.substr(kinds, vtu.find("</DataArray>", kinds) - kinds);
  EXPECT_NE(values.find(" 2"), std::string::npos);
}

TEST(RunCutting, AReversingCutSeversTheSamePairsWhateverTheStep) {
  // The blade starts inside the cube at y = 0.3 (particles at y = 0, 0.25, ... 2.0), goes in
  // to y = 1.3 at t = 0.37 and back out: the turning point falls between steps for these
  // dt. The run loop reports it as a corner, so the cut reaches y = 1.3 at every dt and the
  // plane x = 1.0 severs the same pairs at every step (positions "reference": the geometry
  // alone decides). Without corners the depth depended on where the steps fell: 540 pairs
  // at dt = 0.004, 108 at dt = 0.03.
  std::int64_t first = -1;
  for (const Real dt : {0.004, 0.01, 0.03}) {
    SCOPED_TRACE("dt = " + std::to_string(dt));
    Scene s = vertical_cut_scene();
    s.dt = dt;
    s.steps = static_cast<std::int64_t>(std::lround(0.8 / dt));
    s.output_interval = 0;
    s.cutting->path.keyframes = {{0.0, Vec3(1.0, 0.3, -0.4), Vec3::UnitZ()},
                                 {0.37, Vec3(1.0, 1.3, -0.4), Vec3::UnitZ()},
                                 {0.74, Vec3(1.0, 0.3, -0.4), Vec3::UnitZ()}};
    const fs::path dir = test_support::fresh_directory("RunCutting", "reversing");
    RunOptions options;
    options.output_directory = dir;
    const RunSummary r = run_scene(s, options);
    ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
    ASSERT_TRUE(r.cutting);
    EXPECT_GT(r.cutting->pairs_severed, 0);
    if (first < 0) first = r.cutting->pairs_severed;
    EXPECT_EQ(r.cutting->pairs_severed, first);
  }
}

TEST(RunCutting, ConvertingReportsTheLostVolume) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_run_cutting_convert";
  fs::remove_all(dir);
  RunOptions options;
  options.output_directory = dir;
  const RunSummary r = run_scene(vertical_cut_scene(CutMethod::Convert), options);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  ASSERT_TRUE(r.cutting);
  EXPECT_GT(r.cutting->converted, 0);
  EXPECT_DOUBLE_EQ(r.cutting->volume_lost, r.cutting->converted * 0.25 * 0.25 * 0.25);
  EXPECT_EQ(r.cutting->surfaces, 0);
}

}  // namespace
}  // namespace sphcut
