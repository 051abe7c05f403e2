// The viewer's panel and key actions, driven through the functions the panel's buttons and
// the key handlers call (apps/viewer/viewer_session.hpp), on a running simulation thread,
// without a window: pause, step, run, reset, load, save replay, the material, gravity, dt
// and cut-method fields, End cut, the surface modes, the blade's moves and turns.
#include "viewer_session.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

#include "viewer.hpp"

namespace sphcut::viewer {
namespace {

namespace fs = std::filesystem;

const std::string prestretch = std::string(SPHCUT_SOURCE_DIR) + "/scenes/thesis_prestretch.json";

// The uncut thesis cube, paused, stepping as fast as it can when running.
ViewerSession session(const fs::path& record = {}) {
  bool is_replay = false;
  Replay r = load_source(prestretch, is_replay);
  SessionOptions o;
  o.speed = 0;
  o.paused = true;
  o.record = record;
  return ViewerSession(std::move(r), is_replay, o);
}

// Waits (refreshing the frame) until `done` holds of it; false after a minute. Events and
// steps are applied by the simulation's own thread, so the frame shows them a little later.
bool eventually(ViewerSession& s, const std::function<bool(const SimulationFrame&)>& done) {
  const auto limit = std::chrono::steady_clock::now() + std::chrono::minutes(1);
  while (std::chrono::steady_clock::now() < limit) {
    if (done(*s.refresh())) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(ViewerSession, PauseStepAndRun) {
  ViewerSession s = session();
  EXPECT_TRUE(s.paused());
  EXPECT_EQ(s.frame().step, 0);
  for (int k = 0; k < 3; ++k) s.single_step();  // Step, three times (key N)
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step == 3; }));
  s.toggle_pause();  // Run (space)
  EXPECT_FALSE(s.paused());
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step > 20 && !f.paused; }));
  s.toggle_pause();  // Pause
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.paused; }));
  const std::int64_t held = s.frame().step;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(s.refresh()->step, held);  // paused: no step taken
}

TEST(ViewerSession, StepsAskedForJustBeforeASaveAreStillTaken) {
  const fs::path record = fs::temp_directory_path() / "sphcut_viewer_session_f2.replay.json";
  ViewerSession s = session(record);
  // N N N and F2 in one frame: the save stops the thread before it may have stepped.
  for (int k = 0; k < 3; ++k) s.single_step();
  s.save_replay();
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step == 3; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(s.refresh()->step, 3);  // not more: each step asked for is taken once
}

TEST(ViewerSession, PanelValuesReachTheSimulationAndItsRecording) {
  const fs::path record = fs::temp_directory_path() / "sphcut_viewer_session_panel.replay.json";
  fs::remove(record);
  ViewerSession s = session(record);
  s.set_parameter(ReplayParameter::YoungsModulus, 1.25);
  s.set_parameter(ReplayParameter::PoissonRatio, 0.25);
  s.set_parameter(ReplayParameter::RelaxationTime, 0.3);
  s.set_parameter(ReplayParameter::Density, 1.5);
  s.set_gravity(Vec3(0, 0, -0.25));
  s.set_parameter(ReplayParameter::Dt, 0.005);
  s.set_method(CutMethod::Convert);
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& frame) {
    return frame.method == CutMethod::Convert;  // the last event pushed
  }));
  const SimulationFrame& f = s.frame();
  EXPECT_EQ(f.material_parameters.youngs_modulus, 1.25);
  EXPECT_EQ(f.material_parameters.poisson_ratio, 0.25);
  EXPECT_EQ(f.material_parameters.relaxation_time, 0.3);
  EXPECT_EQ(f.material_parameters.density, 1.5);
  EXPECT_EQ(f.gravity, Vec3(0, 0, -0.25));
  EXPECT_EQ(f.dt, 0.005);
  s.save_replay();  // Save replay (F2)
  EXPECT_NE(s.status().find("saved " + record.string() + " (7 events"), std::string::npos)
      << s.status();
  const Replay r = load_replay(record);
  ASSERT_EQ(r.events.size(), 7u);
  EXPECT_EQ(r.events[0].parameter, ReplayParameter::YoungsModulus);
  EXPECT_EQ(r.events[0].value.x(), 1.25);
  EXPECT_EQ(r.events[4].value, Vec3(0, 0, -0.25));
  EXPECT_EQ(r.events[6].method, CutMethod::Convert);
  // The simulation goes on where it was after saving.
  s.single_step();
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& frame) { return frame.step == 1; }));
  EXPECT_EQ(s.frame().dt, 0.005);
}

TEST(ViewerSession, ARefusedValueIsReportedAndChangesNothing) {
  ViewerSession s = session();
  s.set_parameter(ReplayParameter::PoissonRatio, 0.5);
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return !f.message.empty(); }));
  EXPECT_NE(s.frame().message.find("poisson_ratio = 0.5"), std::string::npos) << s.frame().message;
  EXPECT_EQ(s.frame().material_parameters.poisson_ratio, 0.3);
}

TEST(ViewerSession, TheBladeMovedByTheKeysCutsAndEndCutCompletesIt) {
  ViewerSession s = session();
  EXPECT_FALSE(s.user_moved_blade());
  // Turned (Q / E about the view direction, Z / X about the screen's horizontal axis) and
  // turned back: about x by a quarter turn takes the edge from +z to -y.
  const Real quarter = std::acos(-1.0) / 2;
  s.turn_blade(quarter, Vec3::UnitX());
  EXPECT_LT((s.blade().edge - Vec3(0, -1, 0)).norm(), 1e-12);  // rounding of cos(pi / 2)
  s.turn_blade(-quarter, Vec3::UnitX());
  EXPECT_LT((s.blade().edge - Vec3::UnitZ()).norm(), 1e-12);
  // Pushed in depth (W) along +y from beside the body into it, one pose per frame.
  for (int k = 0; k < 12; ++k) {
    s.push_blade(0.1, Vec3::UnitY());
    s.send_blade();
  }
  EXPECT_TRUE(s.user_moved_blade());
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.blade_in_body; }));
  EXPECT_GT(s.frame().hybrid, 0);
  // End cut: the cut the blade has not left is completed.
  s.end_cut();
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return !f.blade_in_body; }));
  EXPECT_GT(s.frame().cuts.size(), 0u);
  // Moves without send_blade push nothing.
  const Index hybrids = s.frame().hybrid;
  s.push_blade(0.5, Vec3::UnitY());
  s.single_step();
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step == 1; }));
  EXPECT_EQ(s.frame().hybrid, hybrids);
}

TEST(ViewerSession, ResetAndLoad) {
  ViewerSession s = session();
  for (int k = 0; k < 12; ++k) {
    s.push_blade(0.1, Vec3::UnitY());
    s.send_blade();
  }
  s.single_step();
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step == 1 && f.hybrid > 0; }));
  s.reset();  // Reset: the initial state, no cut, the blade back beside the body
  ASSERT_TRUE(eventually(s, [](const SimulationFrame& f) { return f.step == 0; }));
  EXPECT_EQ(s.frame().hybrid, 0);
  EXPECT_TRUE(s.frame().cuts.empty());
  EXPECT_FALSE(s.user_moved_blade());
  // Load: a file that is not there is reported, naming it, and the session goes on.
  EXPECT_FALSE(s.load("/nonexistent/scene.json"));
  EXPECT_NE(s.status().find("/nonexistent/scene.json"), std::string::npos) << s.status();
  EXPECT_EQ(s.replay().scene.name, "thesis_prestretch");
  // A scene loads and starts (with its scripted scalpel as the replay's events).
  ASSERT_TRUE(s.load(std::string(SPHCUT_SOURCE_DIR) + "/scenes/thesis_vertical_cut.json"))
      << s.status();
  EXPECT_EQ(s.replay().scene.name, "thesis_vertical_cut");
  EXPECT_FALSE(s.replay().events.empty());
  EXPECT_EQ(s.frame().step, 0);
}

TEST(ViewerSession, SurfaceModesKeepAnOrganSurface) {
  ViewerSession s = session();
  for (const SurfaceMode mode :
       {SurfaceMode::ChangedOnly, SurfaceMode::IsoBand, SurfaceMode::EveryK, SurfaceMode::Full}) {
    s.set_surface_mode(mode, 3);
    const std::int64_t next = s.frame().step + 1;
    s.single_step();
    ASSERT_TRUE(eventually(s, [&](const SimulationFrame& f) { return f.step == next; }));
    EXPECT_FALSE(s.frame().surface.triangles.empty()) << static_cast<int>(mode);
  }
}

}  // namespace
}  // namespace sphcut::viewer
