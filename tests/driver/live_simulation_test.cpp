// A simulation driven by replay events: a scene's replay gives the particles of its run,
// and a session's recording played back headless gives the session's particles, bit for
// bit (what `sphcut run --replay` promises); parameter changes rebuild the model.
#include "sphcut/driver/live_simulation.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/default_scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

struct Final {
  std::vector<Vec3> displacement, velocity;
  std::vector<ParticleKind> kind;
};

Final run_and_keep(const std::function<RunSummary(const RunOptions&)>& runner, const fs::path& dir,
                   int threads = 0) {
  fs::remove_all(dir);
  RunOptions options;
  options.output_directory = dir;
  options.threads = threads;
  Final f;
  options.finished = [&](const Model& model, const State& state) {
    f.displacement = state.displacement;
    f.velocity = state.velocity;
    f.kind = model.kind;
  };
  const RunSummary r = runner(options);
  EXPECT_EQ(r.status, RunStatus::Completed) << r.message;
  return f;
}

// The default scene (the thesis vertical cut), shortened to just past the cut.
Scene short_default_scene(std::int64_t steps = 200) {
  Scene s = default_scene();
  s.steps = steps;
  s.output_interval = 100;
  return s;
}

TEST(LiveSimulation, ReplayOfASceneGivesItsRunBitForBit) {
  const Scene scene = short_default_scene();
  const fs::path base = fs::temp_directory_path() / "sphcut_live_replay_of_scene";
  const Final run =
      run_and_keep([&](const RunOptions& o) { return run_scene(scene, o); }, base / "run");
  const Replay replay = replay_of_scene(scene, default_scene_json());
  const Final played =
      run_and_keep([&](const RunOptions& o) { return run_replay(replay, o); }, base / "replay");
  EXPECT_TRUE(same_bits(run.displacement, played.displacement));
  EXPECT_TRUE(same_bits(run.velocity, played.velocity));
  EXPECT_EQ(run.kind, played.kind);
  EXPECT_EQ(read(base / "run" / "probes.csv"), read(base / "replay" / "probes.csv"));
  EXPECT_EQ(read(base / "run" / "cut_surfaces_000200.vtp"),
            read(base / "replay" / "cut_surfaces_000200.vtp"));
}

ReplayEvent pose(const Vec3& tip, const Vec3& edge) {
  ReplayEvent e;
  e.kind = ReplayEventKind::Pose;
  e.pose = {tip, edge.normalized()};
  return e;
}

ReplayEvent set(ReplayParameter p, const Vec3& value, CutMethod method = CutMethod::Split) {
  ReplayEvent e;
  e.kind = ReplayEventKind::Set;
  e.parameter = p;
  e.value = value;
  e.method = method;
  return e;
}

// A session as a user might have it: the blade, tilted, enters from -y and leaves at +y
// with a twist on the way, several poses in some steps and none in others, material,
// gravity and dt changed on the way, a second stroke that ends inside the body.
LiveSimulation scripted_session(const Scene& scene) {
  LiveSimulation sim(scene, std::string(default_scene_json()), scalpel_settings_of(scene));
  for (std::int64_t n = 0; n < 260; ++n) {
    if (n < 140 && n % 3 != 2) {
      const Real u = static_cast<Real>(n) / 140;
      sim.apply(pose(Vec3(1.1 + 0.05 * u, -0.5 + 3.3 * u, -0.75), Vec3(0.1 * u, 0.05, 1)));
      if (n % 7 == 0)
        sim.apply(pose(Vec3(1.1 + 0.05 * u, -0.48 + 3.3 * u, -0.75), Vec3(0.1 * u, 0.06, 1)));
    }
    if (n == 60) sim.apply(set(ReplayParameter::YoungsModulus, Vec3(1.0, 0, 0)));
    if (n == 90) sim.apply(set(ReplayParameter::Gravity, Vec3(0, 0, -0.2)));
    if (n == 120) sim.apply(set(ReplayParameter::Dt, Vec3(0.008, 0, 0)));
    if (n == 150) sim.apply(set(ReplayParameter::RelaxationTime, Vec3(0.3, 0, 0)));
    if (n >= 170 && n < 200)
      sim.apply(pose(Vec3(0.2 + 0.03 * static_cast<Real>(n - 170), 1.0, 3.0),
                     Vec3(0, 0, -1)));  // down into the top, from above
    if (n == 200) sim.apply(ReplayEvent{0, ReplayEventKind::Finish, {}, {}, Vec3::Zero(), {}});
    EXPECT_TRUE(sim.step()) << n;
  }
  return sim;
}

TEST(LiveSimulation, ScriptedSessionReplayedHeadlessIsBitIdentical) {
  Scene scene = short_default_scene(260);
  scene.cutting.reset();  // the user holds the scalpel
  LiveSimulation sim = scripted_session(scene);
  EXPECT_GT(sim.scalpel().statistics().pairs_severed, 0);
  EXPECT_GT(sim.model().count(ParticleKind::Hybrid), 0);
  EXPECT_EQ(sim.model().spec.material.youngs_modulus, 1.0);
  EXPECT_EQ(sim.dt(), 0.008);

  // Through the file, as `sphcut run --replay` reads it.
  const Replay replay = parse_replay(replay_json(sim.recording()));
  EXPECT_EQ(replay.steps, 260);
  const fs::path base = fs::temp_directory_path() / "sphcut_live_scripted";
  const Final played =
      run_and_keep([&](const RunOptions& o) { return run_replay(replay, o); }, base / "t2", 2);
  EXPECT_TRUE(same_bits(sim.state().displacement, played.displacement));
  EXPECT_TRUE(same_bits(sim.state().velocity, played.velocity));
  EXPECT_EQ(sim.model().kind, played.kind);
  // One thread: the same bits (the project's determinism rule).
  const Final one =
      run_and_keep([&](const RunOptions& o) { return run_replay(replay, o); }, base / "t1", 1);
  EXPECT_TRUE(same_bits(one.displacement, played.displacement));
}

TEST(LiveSimulation, ParameterChangeOfAnUncutModelGivesTheModelBuiltWithIt) {
  const Scene scene = short_default_scene();
  LiveSimulation sim(scene, std::string(default_scene_json()), scalpel_settings_of(scene));
  sim.apply(set(ReplayParameter::YoungsModulus, Vec3(1.4, 0, 0)));
  sim.apply(set(ReplayParameter::PoissonRatio, Vec3(0.25, 0, 0)));
  sim.apply(set(ReplayParameter::Density, Vec3(2.0, 0, 0)));
  ModelSpec spec = scene.model;
  spec.material = {1.4, 0.25, scene.model.material.relaxation_time, 2.0};
  EXPECT_EQ(operator_checksum(sim.model().op), operator_checksum(build_model(spec).op));
  // The state restarts its integrator on the new operator.
  EXPECT_FALSE(sim.state().acceleration_valid);
}

TEST(LiveSimulation, ARefusedParameterNamesItAndChangesNothing) {
  const Scene scene = short_default_scene();
  LiveSimulation sim(scene, std::string(default_scene_json()), scalpel_settings_of(scene));
  try {
    sim.apply(set(ReplayParameter::PoissonRatio, Vec3(0.5, 0, 0)));
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("poisson_ratio = 0.5"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sim.model().spec.material.poisson_ratio, 0.3);
  EXPECT_TRUE(sim.recording().events.empty());
}

TEST(LiveSimulation, RefusesAnUnstableDtUnlessForced) {
  Scene scene = short_default_scene();
  scene.dt = 1.0;
  EXPECT_THROW(LiveSimulation(scene, "", scalpel_settings_of(scene)), RunError);
  EXPECT_NO_THROW(LiveSimulation(scene, "", scalpel_settings_of(scene), true));
}

TEST(LiveSimulation, ReplayRunRefusesCheckpoints) {
  const Replay replay = replay_of_scene(short_default_scene(), default_scene_json());
  RunOptions options;
  options.output_directory = fs::temp_directory_path() / "sphcut_live_no_checkpoints";
  options.checkpoint_every = 10;
  EXPECT_THROW(run_replay(replay, options), RunError);
}

}  // namespace
}  // namespace sphcut
