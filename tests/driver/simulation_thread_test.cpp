// The viewer's simulation thread: scalpel input pushed from another thread while it runs
// is applied between steps and recorded, and the recording reproduces the session
// headless bit for bit; pause, single step and the published frames.
#include "sphcut/driver/simulation_thread.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/surface/mesh_analysis.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<LiveSimulation> default_simulation() {
  Scene scene = default_scene();
  scene.cutting.reset();
  return std::make_unique<LiveSimulation>(scene, std::string(default_scene_json()),
                                          scalpel_settings_of(default_scene()));
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

TEST(SimulationThread, QueuedScalpelInputReplaysHeadlessBitForBit) {
  SimulationThreadOptions options;
  options.speed = 0;  // as fast as it goes: the input lands at whatever steps it does
  options.end_step = 300;
  options.publish_every = 25;
  SimulationThread thread(default_simulation(), options);
  // A vertical blade dragged through the mid-plane as a mouse would: many small moves.
  for (int i = 0; i <= 60; ++i) {
    ReplayEvent e;
    e.pose = {Vec3(1.125, -0.5 + 3.25 * i / 60.0, -0.75), Vec3::UnitZ()};
    thread.push(e);
    if (i % 10 == 0) thread.wait_for_step(thread.latest()->step + 5);
  }
  ReplayEvent finish;
  finish.kind = ReplayEventKind::Finish;
  thread.push(finish);
  const auto end = thread.wait_for_step(300);
  EXPECT_EQ(end->step, 300);
  EXPECT_TRUE(end->at_end);
  std::unique_ptr<LiveSimulation> sim = thread.stop();
  EXPECT_GT(sim->model().count(ParticleKind::Hybrid), 0);

  const Replay recording = parse_replay(replay_json(sim->recording()));
  EXPECT_EQ(recording.events.size(), 62u);
  std::vector<Vec3> displacement, velocity;
  RunOptions run;
  run.output_directory = fs::temp_directory_path() / "sphcut_thread_replay";
  run.finished = [&](const Model&, const State& s) {
    displacement = s.displacement;
    velocity = s.velocity;
  };
  fs::remove_all(run.output_directory);
  ASSERT_EQ(run_replay(recording, run).status, RunStatus::Completed);
  EXPECT_TRUE(same_bits(sim->state().displacement, displacement));
  EXPECT_TRUE(same_bits(sim->state().velocity, velocity));
}

TEST(SimulationThread, PausedItStepsOnlyWhenToldAndAppliesInputAtOnce) {
  SimulationThreadOptions options;
  options.speed = 0;
  options.start_paused = true;
  SimulationThread thread(default_simulation(), options);
  EXPECT_EQ(thread.wait_for_step(1)->step, 0);  // paused, nothing to do
  thread.single_step();
  thread.single_step();
  thread.single_step();
  EXPECT_EQ(thread.wait_for_step(3)->step, 3);
  ReplayEvent e;
  e.pose = {Vec3(1.125, 1.0, -0.75), Vec3::UnitZ()};
  thread.push(e);
  // The pose arrives while paused: the frame shows the blade, still at step 3.
  for (int i = 0; i < 200 && !thread.latest()->blade; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto f = thread.latest();
  ASSERT_TRUE(f->blade);
  EXPECT_EQ(f->step, 3);
  EXPECT_TRUE(f->blade_in_body);
  EXPECT_TRUE(f->paused);
  const auto sim = thread.stop();
  EXPECT_EQ(sim->recording().events.at(0).step, 3);
}

TEST(SimulationThread, FramesCarryTheSurfaceAndCountsAndStayAsPublished) {
  SimulationThreadOptions options;
  options.speed = 0;
  options.end_step = 20;
  options.surface = SurfaceSettings{};
  SimulationThread thread(default_simulation(), options);
  // Step 0, or 1 or 2 when the running thread published before this one got here.
  const auto first = thread.latest();
  const std::int64_t first_step = first->step;
  const auto end = thread.wait_for_step(20);
  EXPECT_LT(first_step, 20);
  EXPECT_EQ(first->step, first_step);  // an older frame is not changed by later ones
  EXPECT_EQ(end->step, 20);
  EXPECT_EQ(end->material, 729);
  EXPECT_EQ(end->positions.size(), end->kind.size());
  const MeshAnalysis a = analyse_mesh(end->surface);
  EXPECT_EQ(a.components.size(), 1u);  // the uncut cube
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_GT(end->steps_per_second, 0);
}

TEST(SimulationThread, ARefusedEventIsReportedNotFatal) {
  SimulationThreadOptions options;
  options.speed = 0;
  options.start_paused = true;
  SimulationThread thread(default_simulation(), options);
  ReplayEvent e;
  e.kind = ReplayEventKind::Set;
  e.parameter = ReplayParameter::Dt;
  e.value = Vec3(-1, 0, 0);
  thread.push(e);
  for (int i = 0; i < 200 && thread.latest()->message.empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(thread.latest()->message, "refused: time.dt = -1: must be > 0");
  EXPECT_TRUE(thread.stop()->recording().events.empty());
}

}  // namespace
}  // namespace sphcut
