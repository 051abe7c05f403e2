// A simulation driven by replay events: a scene's replay gives the particles of its run,
// and a session's recording played back headless gives the session's particles, bit for
// bit (what `sphcut run --replay` promises); parameter changes rebuild the model.
#include "sphcut/driver/live_simulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/default_scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;
using test_support::read_file;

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
  EXPECT_EQ(read_file(base / "run" / "probes.csv"), read_file(base / "replay" / "probes.csv"));
  EXPECT_EQ(read_file(base / "run" / "cut_surfaces_000200.vtp"),
            read_file(base / "replay" / "cut_surfaces_000200.vtp"));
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

// Every source rule of a model, term by term, bit for bit.
bool same_rules(const Model& a, const Model& b) {
  if (a.rules.size() != b.rules.size()) return false;
  for (Index r = 0; r < a.rules.size(); ++r) {
    if (a.rules.end(r) - a.rules.begin(r) != b.rules.end(r) - b.rules.begin(r)) return false;
    if (std::memcmp(&a.rules.constant(r), &b.rules.constant(r), sizeof(Vec3)) != 0) return false;
    for (Index t = a.rules.begin(r), u = b.rules.begin(r); t < a.rules.end(r); ++t, ++u) {
      const SourceTerm& x = a.rules.term(t);
      const SourceTerm& y = b.rules.term(u);
      if (x.particle != y.particle ||
          std::memcmp(x.coefficient.data(), y.coefficient.data(), sizeof(Mat3)) != 0)
        return false;
    }
  }
  return true;
}

struct RebuildCase {
  OperatorKind operator_kind;
  CutMethod method;
  // The strong-form operators' stress-free ghosts: copy (split refuses traction-free
  // ghosts) or traction-free, whose built rules depend on the Lame ratio.
  StressFreeRule stress_free = StressFreeRule::Copy;
};

std::string case_name(const testing::TestParamInfo<RebuildCase>& info) {
  const char* op = info.param.operator_kind == OperatorKind::Corrected ? "Corrected"
                   : info.param.operator_kind == OperatorKind::Thesis  ? "Thesis"
                                                                       : "Variational";
  return std::string(op) + (info.param.method == CutMethod::Split ? "Split" : "Convert") +
         (info.param.operator_kind != OperatorKind::Variational &&
                  info.param.stress_free == StressFreeRule::TractionFree
              ? "TractionFree"
              : "");
}

class RebuildAfterCut : public testing::TestWithParam<RebuildCase> {
 protected:
  // The default scene without its scripted blade, with the case's operator and
  // stress-free rule. As text, since a replay carries its scene's text.
  std::string scene_text() const {
    nlohmann::json j = nlohmann::json::parse(default_scene_json());
    j.erase("cutting");
    j.erase("surface");  // the particles are compared, not the organ surface
    j["time"]["steps"] = 20;
    j["output"]["interval"] = 0;  // the first and last frames only
    const OperatorKind k = GetParam().operator_kind;
    j["operator"] = k == OperatorKind::Corrected ? "corrected"
                    : k == OperatorKind::Thesis  ? "thesis"
                                                 : "variational";
    if (k != OperatorKind::Variational)
      j["stress_free_rule"] =
          GetParam().stress_free == StressFreeRule::Copy ? "copy" : "traction_free";
    return j.dump();
  }
  Scene scene() const { return parse_scene(scene_text()); }
  CuttingSettings scalpel() const {
    CuttingSettings c = scalpel_settings_of(default_scene());
    c.method = GetParam().method;
    return c;
  }
  // The blade swept through the cube along +y at x = 1.125, in `poses` poses.
  static std::vector<ReplayEvent> stroke(int poses) {
    std::vector<ReplayEvent> events;
    for (int k = 0; k <= poses; ++k)
      events.push_back(pose(Vec3(1.125, -0.5 + 3.25 * k / poses, -0.75), Vec3(0, 0, 1)));
    return events;
  }
  static std::vector<ReplayEvent> new_material() {
    return {set(ReplayParameter::YoungsModulus, Vec3(1.3, 0, 0)),
            set(ReplayParameter::PoissonRatio, Vec3(0.2, 0, 0)),
            set(ReplayParameter::Density, Vec3(1.5, 0, 0))};
  }
  static void with_new_material(ModelSpec& spec) {
    spec.material.youngs_modulus = 1.3;
    spec.material.poisson_ratio = 0.2;
    spec.material.density = 1.5;
  }
};

// After a cut into a deformed body, a material change gives the model that the new
// material cut by the same blade poses on the same state gives: the same operator, the
// same rules and the same particle kinds, bit for bit.
TEST_P(RebuildAfterCut, EqualsTheModelBuiltAndCutWithTheNewMaterial) {
  LiveSimulation sim(scene(), scene_text(), scalpel(), true);
  for (int n = 0; n < 10; ++n) ASSERT_TRUE(sim.step());
  const State before_cut = sim.state();
  const std::vector<ReplayEvent> poses = stroke(30);
  for (const ReplayEvent& e : poses) sim.apply(e);
  ASSERT_GT(sim.model().rules.size(), build_model(scene().model).rules.size()) << "no cut";
  for (const ReplayEvent& e : new_material()) sim.apply(e);

  ModelSpec spec = scene().model;
  with_new_material(spec);
  Model fresh = build_model(spec);
  State state = before_cut;
  CuttingSession session(fresh, scalpel());
  for (const ReplayEvent& e : poses) session.move_to(fresh, state, e.pose);

  EXPECT_EQ(sim.model().kind, fresh.kind);
  EXPECT_EQ(sim.model().pairs.rule, fresh.pairs.rule);
  EXPECT_EQ(sim.model().pairs.severed, fresh.pairs.severed);
  EXPECT_EQ(sim.model().display_rule, fresh.display_rule);
  EXPECT_TRUE(same_rules(sim.model(), fresh));
  EXPECT_EQ(operator_checksum(sim.model().op), operator_checksum(fresh.op));
}

// Through the replay path: a session that cuts the body at rest and then changes the
// material, played by `sphcut run --replay`, gives the particles of one that changes the
// material first and then cuts, bit for bit.
TEST_P(RebuildAfterCut, CutThenChangedReplaysAsChangedThenCut) {
  const auto play = [&](bool cut_first, const fs::path& dir) {
    LiveSimulation sim(scene(), scene_text(), scalpel(), true);
    const std::vector<ReplayEvent> cut = stroke(30), material = new_material();
    for (const ReplayEvent& e : cut_first ? cut : material) sim.apply(e);
    for (const ReplayEvent& e : cut_first ? material : cut) sim.apply(e);
    Replay recording = sim.recording();
    recording.steps = 20;  // the replay steps; the session itself need not
    const Replay replay = parse_replay(replay_json(recording));
    return run_and_keep(
        [&](RunOptions o) {
          o.force = true;
          return run_replay(replay, o);
        },
        dir);
  };
  const fs::path base =
      fs::temp_directory_path() / ("sphcut_live_rebuild_" + case_name({GetParam(), 0}));
  const Final cut_first = play(true, base / "cut_first");
  const Final material_first = play(false, base / "material_first");
  EXPECT_GT(std::count(cut_first.kind.begin(), cut_first.kind.end(), ParticleKind::Ghost), 0);
  EXPECT_EQ(cut_first.kind, material_first.kind);
  EXPECT_TRUE(same_bits(cut_first.displacement, material_first.displacement));
  EXPECT_TRUE(same_bits(cut_first.velocity, material_first.velocity));
}

INSTANTIATE_TEST_SUITE_P(LiveSimulation, RebuildAfterCut,
                         testing::Values(RebuildCase{OperatorKind::Corrected, CutMethod::Split},
                                         RebuildCase{OperatorKind::Thesis, CutMethod::Split},
                                         RebuildCase{OperatorKind::Variational, CutMethod::Split},
                                         RebuildCase{OperatorKind::Corrected, CutMethod::Convert},
                                         RebuildCase{OperatorKind::Thesis, CutMethod::Convert},
                                         RebuildCase{OperatorKind::Corrected, CutMethod::Convert,
                                                     StressFreeRule::TractionFree}),
                         case_name);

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
