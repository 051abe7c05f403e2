// Replay files: what the reader accepts, what it refuses (naming the field and the value),
// and that writing and reading one gives back the same events bit for bit.
#include "sphcut/io/replay.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sphcut/io/default_scene.hpp"

namespace sphcut {
namespace {

std::string default_replay_text() {
  const Scene scene = default_scene();
  return replay_json(replay_of_scene(scene, default_scene_json()));
}

bool same_bits(const Vec3& a, const Vec3& b) {
  return std::memcmp(a.data(), b.data(), sizeof(Vec3)) == 0;
}

// The replay's text with one change made to its JSON.
template <class F>
std::string edited(F change) {
  nlohmann::json j = nlohmann::json::parse(default_replay_text());
  change(j);
  return j.dump();
}

std::string error_of(const std::string& text) {
  try {
    parse_replay(text);
  } catch (const ReplayError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(Replay, OfTheDefaultSceneFollowsItsScalpelPathAndFinishesAtItsEnd) {
  const Scene scene = default_scene();
  const Replay r = replay_of_scene(scene, default_scene_json());
  EXPECT_EQ(r.steps, scene.steps);
  EXPECT_EQ(r.scalpel.blade.length, 3.75);
  ASSERT_FALSE(r.events.empty());
  // The path runs from t = 0 to 1.3 at dt = 0.01: a pose after each of steps 1 .. 130
  // (the accumulated time of step 130 may fall a rounding short of 1.3: then 131).
  const std::int64_t last = r.events.back().step;
  EXPECT_TRUE(last == 130 || last == 131) << last;
  EXPECT_EQ(r.events.back().kind, ReplayEventKind::Finish);
  EXPECT_EQ(r.events.size(), static_cast<std::size_t>(last) + 1);
  EXPECT_EQ(r.events.front().step, 1);
  EXPECT_EQ(r.events.front().pose.edge, Vec3::UnitZ());
  EXPECT_NEAR(r.events.front().pose.tip.y(), -0.5 + 2.5 * 0.01, 1e-12);  // 2.5 per unit time
}

TEST(Replay, WrittenAndReadBackIsTheSameBitForBit) {
  Replay r = replay_of_scene(default_scene(), default_scene_json());
  ReplayEvent set;
  set.step = 200;
  set.kind = ReplayEventKind::Set;
  set.parameter = ReplayParameter::Gravity;
  set.value = Vec3(0.1, -1.0 / 3.0, 1e-300);
  r.events.push_back(set);
  set.parameter = ReplayParameter::YoungsModulus;
  set.value = Vec3(0.7000000000000001, 0, 0);
  r.events.push_back(set);
  set.parameter = ReplayParameter::CutMethod;
  set.method = CutMethod::Convert;
  r.events.push_back(set);
  const Replay back = parse_replay(replay_json(r));
  EXPECT_EQ(back.steps, r.steps);
  EXPECT_EQ(back.scalpel.blade.length, r.scalpel.blade.length);
  EXPECT_EQ(back.scene.name, "thesis_vertical_cut");
  ASSERT_EQ(back.events.size(), r.events.size());
  for (std::size_t i = 0; i < r.events.size(); ++i) {
    const ReplayEvent &a = r.events[i], &b = back.events[i];
    EXPECT_EQ(a.step, b.step);
    EXPECT_EQ(a.kind, b.kind);
    if (a.kind == ReplayEventKind::Pose) {
      EXPECT_TRUE(same_bits(a.pose.tip, b.pose.tip)) << i;
      EXPECT_TRUE(same_bits(a.pose.edge, b.pose.edge)) << i;
    }
    if (a.kind == ReplayEventKind::Set) {
      EXPECT_EQ(a.parameter, b.parameter);
      if (a.parameter != ReplayParameter::CutMethod) {
        EXPECT_TRUE(same_bits(a.value, b.value)) << i;
      } else {
        EXPECT_EQ(a.method, b.method);
      }
    }
  }
  // Written again: the same text.
  EXPECT_EQ(replay_json(back), replay_json(r));
}

TEST(Replay, AHandWrittenEdgeIsNormalised) {
  const std::string text = edited([](nlohmann::json& j) {
    j["events"] = {{{"step", 0}, {"pose", {{"tip", {0, 0, 0}}, {"edge", {0, 0, 2}}}}}};
  });
  const Replay r = parse_replay(text);
  EXPECT_EQ(r.events[0].pose.edge, Vec3::UnitZ());
}

TEST(Replay, TellsAReplayFromAScene) {
  EXPECT_TRUE(is_replay_text(default_replay_text()));
  EXPECT_FALSE(is_replay_text(default_scene_json()));
  EXPECT_FALSE(is_replay_text("not json"));
  EXPECT_FALSE(is_replay_text("[1, 2]"));
}

TEST(Replay, ErrorsNameTheFieldAndTheValue) {
  using nlohmann::json;
  struct Case {
    std::string text;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"{", "replay: malformed JSON"},
      {edited([](json& j) { j["format"] = "sphcut-scene"; }),
       "replay: format = \"sphcut-scene\": expected \"sphcut-replay\""},
      {edited([](json& j) { j["version"] = 7; }),
       "replay: version = 7: this sphcut reads replay version 1"},
      {edited([](json& j) { j.erase("steps"); }),
       "replay: top level: missing required key \"steps\""},
      {edited([](json& j) { j["steps"] = -1; }), "replay: steps = -1: must be >= 0"},
      {edited([](json& j) { j["extra"] = 1; }), "replay: unknown key \"extra\" at top level"},
      {edited([](json& j) { j["scene"]["material"]["poisson_ratio"] = 0.5; }),
       "replay: in \"scene\": material.poisson_ratio = 0.5"},
      {edited([](json& j) { j["scalpel"]["blade"]["length"] = 0; }),
       "replay: scalpel.blade.length = 0: must be > 0"},
      {edited([](json& j) { j["scalpel"]["method"] = "tear"; }),
       "replay: scalpel.method = \"tear\": expected \"split\" or \"convert\""},
      {edited([](json& j) { j["events"][3]["step"] = 1; }),
       "replay: events[3].step = 1: steps must not decrease (the event before is at step 3)"},
      {edited([](json& j) { j["events"][0]["step"] = 99999; }),
       "replay: events[0].step = 99999: must lie in [0, steps = 3000]"},
      {edited([](json& j) {
         j["events"][0]["pose"]["edge"] = {0, 0, 0};
       }),
       "replay: events[0].pose.edge = [0,0,0]: must be a non-zero direction"},
      {edited([](json& j) {
         j["events"][0]["pose"]["tip"] = {0, 0};
       }),
       "replay: events[0].pose.tip = [0,0]: expected an array of 3 numbers"},
      {edited([](json& j) { j["events"][0]["finish"] = true; }),
       "replay: events[0] = {\"finish\":true,\"pose\":"},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "material.E"}, {"value", 1}};
       }),
       "replay: events[0].set = \"material.E\": expected one of \"material.youngs_modulus\""},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "material.youngs_modulus"}, {"value", -2}};
       }),
       "replay: events[0].value = -2: material.youngs_modulus must be > 0"},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "material.poisson_ratio"}, {"value", 0.5}};
       }),
       "replay: events[0].value = 0.5: material.poisson_ratio must lie in (-1, 0.5)"},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "time.dt"}, {"value", 0}};
       }),
       "replay: events[0].value = 0: time.dt must be > 0"},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "gravity"}, {"value", 1}};
       }),
       "replay: events[0].value = 1: expected an array of 3 numbers"},
      {edited([](json& j) {
         j["events"][0] = {{"step", 1}, {"set", "gravity"}};
       }),
       "replay: events[0]: missing required key \"value\""},
  };
  for (const Case& c : cases) {
    const std::string what = error_of(c.text);
    EXPECT_EQ(what.rfind(c.message, 0), 0u) << "got:      " << what << "\nexpected: " << c.message;
  }
}

TEST(Replay, LoadNamesTheFile) {
  const auto file = std::filesystem::temp_directory_path() / "sphcut_replay_test_bad.json";
  {
    std::ofstream out(file);
    out << edited([](nlohmann::json& j) { j["steps"] = "many"; });
  }
  try {
    load_replay(file);
    FAIL() << "accepted";
  } catch (const ReplayError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("replay " + file.string() + ": steps = \"many\"", 0), 0u)
        << e.what();
  }
  EXPECT_THROW(load_replay(file.string() + ".missing"), ReplayError);
}

}  // namespace
}  // namespace sphcut
