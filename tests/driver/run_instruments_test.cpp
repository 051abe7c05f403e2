// The run loop with instruments (scene keys "instruments" and "cutting.penetration"):
// instruments.csv and the summary's forces, thread-count independence, and the refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A 6 x 6 x 4 block of spacing 0.1 (top layer at z = 0.35) on a clamped bed, a probe
// pushed 0.06 into its top, a grasper that closes on a corner and lifts it, and a scalpel
// pressed flat-on into its -x face (moving along +x, its sharp edge facing -z) with a
// threshold it does not reach.
nlohmann::json instrument_scene() {
  return nlohmann::json::parse(R"({
    "name": "instrumented_block",
    "material": {"youngs_modulus": 1.0, "poisson_ratio": 0.3, "relaxation_time": 0.05, "density": 1.0},
    "body": {"particles": [6, 6, 4], "spacing": 0.1},
    "time": {"dt": 0.01, "steps": 300},
    "output": {"interval": 0},
    "clamps": [{"name": "bed", "region": {"half_space": {"point": [0, 0, 0.1], "normal": [0, 0, 1]}}}],
    "instruments": [
      {"name": "ball", "type": "probe", "sphere": {"centre": [0.25, 0.25, 0.45], "radius": 0.09},
       "path": [{"time": 0, "translate": [0, 0, 0]}, {"time": 3, "translate": [0, 0, -0.06]}]},
      {"name": "jaws", "type": "grasper", "sphere": {"centre": [0.55, 0.55, 0.35], "radius": 0.06},
       "close_time": 0.5, "path": [{"time": 1, "translate": [0, 0, 0]}, {"time": 3, "translate": [0, 0, 0.02]}]}
    ],
    "cutting": {"blade": {"length": 1},
                "path": [{"time": 0, "tip": [-0.1, -0.2, 0.22], "edge": [0, 1, 0]},
                         {"time": 3, "tip": [0.04, -0.2, 0.22], "edge": [0, 1, 0]}],
                "penetration": {"cutting_direction": [0, 0, -1], "force_threshold": 1000}}
  })");
}

RunSummary run_text(const std::string& text, const fs::path& dir, int threads) {
  fs::remove_all(dir);
  RunOptions o;
  o.output_directory = dir;
  o.threads = threads;
  return run_scene(parse_scene(text), text, o);
}

TEST(RunInstruments, WritesForcesPerStepAndIsThreadCountIndependent) {
  const std::string text = instrument_scene().dump();
  const fs::path one = fs::temp_directory_path() / "sphcut_run_instruments_1";
  const fs::path two = fs::temp_directory_path() / "sphcut_run_instruments_2";
  const RunSummary a = run_text(text, one, 1);
  const RunSummary b = run_text(text, two, 2);
  ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
  const std::string csv = read(one / "instruments.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "step,time,instrument,fx,fy,fz");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 301 * 3);  // header, steps 0..300
  EXPECT_EQ(csv, read(two / "instruments.csv"));  // bit-identical for 1 and 2 threads
  EXPECT_NE(csv.find("\n300,2.99999999999998,ball,"), std::string::npos)  // the last step
      << csv.substr(csv.size() - 300);
  ASSERT_EQ(a.instruments.size(), 3u);
  EXPECT_EQ(a.instruments[0].name, "ball");
  EXPECT_EQ(a.instruments[1].name, "jaws");
  EXPECT_EQ(a.instruments[2].name, "scalpel");
  EXPECT_EQ(a.instruments[2].type, "scalpel");
  // The probe is pressed in: the tissue pushes it up. The grasper holds what it closed on.
  EXPECT_GT(a.instruments[0].held_particles, 0);
  EXPECT_GT(a.instruments[0].force.z(), 0);
  EXPECT_GT(a.instruments[1].held_particles, 0);
  // The scalpel pushed the -x face (the tissue pushes it back along -x) and did not cut.
  EXPECT_GT(a.instruments[2].held_particles, 0);
  EXPECT_LT(a.instruments[2].force.x(), 0);
  ASSERT_TRUE(a.cutting);
  EXPECT_EQ(a.cutting->pairs_severed, 0);
  const auto summary = nlohmann::json::parse(read(one / "summary.json"));
  EXPECT_EQ(summary["instruments"][0]["name"], "ball");
  EXPECT_EQ(summary["instruments"][0]["force"][2].get<double>(), a.instruments[0].force.z());
  EXPECT_GT(summary["instruments"][0]["peak_force"].get<double>(), 0);
  fs::remove_all(one);
  fs::remove_all(two);
}

// The scene above, its scalpel first pressed flat-on into the -x face (pushing, t < 1.5) and
// then moved down, edge-first, so that it cuts (t = 1.5 ... 3); checkpoints every 50 steps.
nlohmann::json cutting_instrument_scene() {
  nlohmann::json j = instrument_scene();
  j["cutting"]["path"] = nlohmann::json::parse(R"([
    {"time": 0, "tip": [-0.1, -0.2, 0.22], "edge": [0, 1, 0]},
    {"time": 1.5, "tip": [0.04, -0.2, 0.22], "edge": [0, 1, 0]},
    {"time": 3, "tip": [0.04, -0.2, -0.1], "edge": [0, 1, 0]}])");
  return j;
}

// A run stopped (at a checkpoint) and resumed is the uninterrupted run bit for bit: the
// probe's and the scalpel's held particles, the grasper's jaws, the scalpel's pushing or
// cutting and the CSVs written so far are in the checkpoint. Stops: while every instrument
// holds particles and the scalpel pushes (step 120; it meets the face at step 107), while it
// cuts (step 200), and after the grasper opened (step 250, of a grasper that opens at
// t = 2.4).
TEST(RunInstruments, ResumedRunIsBitIdenticalToAnUninterruptedOne) {
  nlohmann::json j = cutting_instrument_scene();
  j["instruments"][1]["open_time"] = 2.4;
  j["output"]["interval"] = 10;  // a stopped run writes a frame at its last step
  const std::string text = j.dump();
  const Scene scene = parse_scene(text);
  RunOptions whole;
  whole.output_directory = fs::temp_directory_path() / "sphcut_run_instruments_whole";
  fs::remove_all(whole.output_directory);
  whole.checkpoint_every = 10;
  const RunSummary a = run_scene(scene, text, whole);
  ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
  ASSERT_TRUE(a.cutting);
  EXPECT_GT(a.cutting->pairs_severed, 0);  // the scalpel did cut
  for (const std::int64_t stop : {120, 200, 250}) {
    SCOPED_TRACE(stop);
    RunOptions part = whole;
    part.output_directory = fs::temp_directory_path() / "sphcut_run_instruments_part";
    fs::remove_all(part.output_directory);
    part.steps = stop;
    ASSERT_EQ(run_scene(scene, text, part).steps, stop);
    const Checkpoint c = read_checkpoint(part.output_directory / "checkpoint.bin");
    ASSERT_TRUE(c.instruments);
    ASSERT_TRUE(c.instruments->scalpel);
    EXPECT_FALSE(c.instruments->probes.at(0).particles.empty());  // the probe holds tissue
    if (stop == 120) {
      EXPECT_FALSE(c.instruments->scalpel->contact.particles.empty());  // pushing
      EXPECT_TRUE(c.instruments->graspers.at(0).closed);
    }
    if (stop == 250) {
      EXPECT_TRUE(c.instruments->graspers.at(0).opened);
    }
    RunOptions rest;
    rest.output_directory = part.output_directory;
    rest.steps = 300;
    const RunSummary b = resume_run(part.output_directory / "checkpoint.bin", rest);
    ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
    EXPECT_EQ(b.resumed_from, stop);
    for (const char* f : {"instruments.csv", "clamps.csv", "probes.csv", "checkpoint.bin",
                          "particles.pvd", "particles_000300.vtu"}) {
      ASSERT_TRUE(fs::exists(whole.output_directory / f)) << f;
      EXPECT_TRUE(read(whole.output_directory / f) == read(part.output_directory / f))
          << f << " differs";
    }
    const auto sa = nlohmann::json::parse(read(whole.output_directory / "summary.json"));
    const auto sb = nlohmann::json::parse(read(part.output_directory / "summary.json"));
    for (const char* key : {"instruments", "clamps", "max_displacement", "kinetic_energy"})
      EXPECT_EQ(sa[key], sb[key]) << key;  // doubles round-trip in JSON: equal is identical
    ASSERT_TRUE(b.cutting);
    EXPECT_EQ(b.cutting->pairs_severed, a.cutting->pairs_severed);
  }
  fs::remove_all(whole.output_directory);
}

// A checkpoint whose instruments do not fit its scene is refused, naming what differs.
TEST(RunInstruments, CheckpointOfOtherInstrumentsIsRefused) {
  const std::string text = instrument_scene().dump();
  RunOptions o;
  o.output_directory = fs::temp_directory_path() / "sphcut_run_instruments_checkpoint";
  fs::remove_all(o.output_directory);
  o.checkpoint_every = 10;
  o.steps = 10;
  ASSERT_EQ(run_scene(parse_scene(text), text, o).status, RunStatus::Completed);
  Checkpoint c = read_checkpoint(o.output_directory / "checkpoint.bin");
  ASSERT_TRUE(c.instruments);
  c.instruments->probes.clear();
  write_checkpoint(o.output_directory / "other.bin", c);
  RunOptions again;
  again.output_directory = o.output_directory / "resumed";
  try {
    resume_run(o.output_directory / "other.bin", again);
    FAIL() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("it stores 0 probes, 1 graspers and a pressing scalpel, "
                                         "its scene has 1, 1 and a pressing scalpel"),
              std::string::npos)
        << e.what();
  }
  c.instruments.reset();
  write_checkpoint(o.output_directory / "none.bin", c);
  try {
    resume_run(o.output_directory / "none.bin", again);
    FAIL() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("but it stores no instrument contacts"), std::string::npos)
        << e.what();
  }
  fs::remove_all(o.output_directory);
}

}  // namespace
}  // namespace sphcut
