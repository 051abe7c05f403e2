#include "sphcut/driver/run.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <omp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "test_support.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/default_scene.hpp"

extern char** environ;

namespace sphcut {
namespace {

namespace fs = std::filesystem;
using test_support::fresh_directory;
using test_support::read_file;

// The default scene's JSON text with some keys replaced: a checkpoint needs the text.
std::string scene_text(const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(default_scene_json());
  // Pinned, so that the figures below do not follow the default; the copy rule is stable
  // without the dense spectrum (fast set-up) and the corrected operator steps fast.
  j["operator"] = "corrected";
  j["stress_free_rule"] = "copy";
  j.erase("cutting");  // an uncut body; cut_scene_text keeps the scalpel
  edit(j);
  return j.dump(2) + "\n";
}

// The default scene (the thesis vertical cut, variational operator) at 6^3 particles of
// spacing 0.375, the same 2.25 cube with a quarter of the particles, its scalpel kept:
// the blade meets the body at step 15, leaves it at step 116, and the path ends at 130.
std::string cut_scene_text(const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(default_scene_json());
  j["body"]["particles"] = {6, 6, 6};
  j["body"]["spacing"] = 0.375;
  edit(j);
  return j.dump(2) + "\n";
}

// Every file a .pvd index lists must be the same in both directories; returns how many.
int expect_same_frames(const fs::path& a, const fs::path& b, const char* index) {
  const std::string pvd = read_file(a / index);
  int frames = 0;
  for (std::size_t at = pvd.find("file=\""); at != std::string::npos;
       at = pvd.find("file=\"", at + 1)) {
    const std::size_t begin = at + 6;
    const std::string file = pvd.substr(begin, pvd.find('"', begin) - begin);
    EXPECT_TRUE(read_file(a / file) == read_file(b / file)) << file << " differs";
    ++frames;
  }
  return frames;
}

// Every output of two runs that must be the same run: probes.csv, particles.pvd, every
// frame it lists, checkpoint.bin, and the final state as summary.json reports it; for a
// cut scene also cut_surfaces.pvd, every cut_surfaces_*.vtp and the cutting figures.
void expect_same_outputs(const fs::path& a, const fs::path& b) {
  const bool cut = fs::exists(a / "cut_surfaces.pvd");
  for (const char* f : {"probes.csv", "particles.pvd", "checkpoint.bin", "cut_surfaces.pvd"}) {
    if (!cut && std::string(f) == "cut_surfaces.pvd") continue;
    ASSERT_TRUE(fs::exists(a / f)) << a / f;
    EXPECT_TRUE(read_file(a / f) == read_file(b / f)) << f << " differs";
  }
  EXPECT_GT(expect_same_frames(a, b, "particles.pvd"), 1);
  if (cut) {
    EXPECT_GT(expect_same_frames(a, b, "cut_surfaces.pvd"), 1);
  }
  // The organ surface (scenes with "surface", such as the default one).
  const bool surface = fs::exists(a / "surface.pvd");
  EXPECT_EQ(surface, fs::exists(b / "surface.pvd"));
  if (surface) {
    EXPECT_TRUE(read_file(a / "surface.pvd") == read_file(b / "surface.pvd"))
        << "surface.pvd differs";
    EXPECT_GT(expect_same_frames(a, b, "surface.pvd"), 1);
  }
  const nlohmann::json sa = nlohmann::json::parse(read_file(a / "summary.json"));
  const nlohmann::json sb = nlohmann::json::parse(read_file(b / "summary.json"));
  for (const char* key : {"status", "steps", "simulated_time", "max_displacement", "kinetic_energy",
                          "elastic_energy", "frames", "stability", "particles"})
    EXPECT_EQ(sa[key], sb[key]) << key;  // doubles round-trip in JSON: equal means identical
  EXPECT_EQ(sa.contains("cutting"), cut);
  if (cut) {
    nlohmann::json ca = sa["cutting"], cb = sb["cutting"];
    ca.erase("seconds");  // wall time, of each call
    cb.erase("seconds");
    EXPECT_EQ(ca, cb);
  }
}

TEST(Run, DefaultSceneWritesEveryOutput) {
  Scene scene = default_scene();
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "default");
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
  const nlohmann::json summary = nlohmann::json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "completed");
  EXPECT_EQ(summary["particles"]["material"], 729);
  EXPECT_EQ(summary["particles"]["ghost"], 1468);
  EXPECT_EQ(summary["steps"], 100);
  EXPECT_NEAR(summary["simulated_time"].get<double>(), 1.0, 1e-12);
  for (const char* key :
       {"wall_time_s", "steps_per_second", "max_displacement", "kinetic_energy", "elastic_energy"})
    EXPECT_TRUE(summary[key].is_number()) << key;
  // probes.csv: header plus one line per step, including step 0.
  const std::string csv = read_file(dir / "probes.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 102);
  EXPECT_EQ(csv.rfind("step,time,center_dx,center_dy,center_dz,top_center_dx", 0), 0u);
}

TEST(Run, RefusesTimeStepAboveStabilityLimitUnlessForced) {
  Scene scene = default_scene();
  scene.dt = 1.0;
  scene.steps = 5;
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "refuse");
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
  options.output_directory = fresh_directory("run_test", "diverge");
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
  const nlohmann::json summary = nlohmann::json::parse(read_file(dir / "summary.json"));
  EXPECT_EQ(summary["status"], "diverged");
  EXPECT_EQ(summary["message"], r.message);
  // A Scene without its text cannot be checkpointed, and the message says so.
  EXPECT_NE(r.message.find("no last good state kept"), std::string::npos) << r.message;
  EXPECT_FALSE(fs::exists(dir / "last_good_checkpoint.bin"));
}

// A blow-up is caught while the numbers are still finite: the displacement runs away.
TEST(Run, RunawayDisplacementStopsTheRunBeforeOverflow) {
  Scene scene = default_scene();
  scene.dt = 1.0;
  scene.steps = 500;  // measured: |d| ~ 1e278 at step 500, still finite
  scene.output_interval = 0;
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "runaway");
  options.force = true;
  const RunSummary r = run_scene(scene, options);
  ASSERT_EQ(r.status, RunStatus::Diverged);
  EXPECT_NE(r.message.find("runaway displacement"), std::string::npos) << r.message;
  EXPECT_LT(r.steps, 100);
}

// A run stopped at step 60 and resumed to 100 is the run of 100 steps, bit for bit, and its
// checkpoints continue at the stored interval.
TEST(Run, ResumedRunIsBitIdenticalToAnUninterruptedOne) {
  const std::string text = scene_text([](nlohmann::json& j) {
    j["time"]["steps"] = 100;
    j["output"]["interval"] = 20;
  });
  const Scene scene = parse_scene(text);
  RunOptions whole;
  whole.output_directory = fresh_directory("run_test", "resume_whole");
  whole.checkpoint_every = 30;
  const RunSummary a = run_scene(scene, text, whole);
  ASSERT_EQ(a.status, RunStatus::Completed);
  EXPECT_EQ(a.checkpoints, 4);  // steps 30, 60, 90 and the last

  RunOptions part = whole;
  part.output_directory = fresh_directory("run_test", "resume_part");
  part.steps = 60;
  ASSERT_EQ(run_scene(scene, text, part).steps, 60);
  EXPECT_EQ(read_checkpoint(part.output_directory / "checkpoint.bin").state.step, 60);

  RunOptions rest;
  rest.output_directory = part.output_directory;
  rest.steps = 100;
  const RunSummary b = resume_run(part.output_directory / "checkpoint.bin", rest);
  ASSERT_EQ(b.status, RunStatus::Completed);
  EXPECT_EQ(b.resumed_from, 60);
  EXPECT_EQ(b.steps, 100);
  EXPECT_EQ(b.checkpoints, 2);  // 90 and 100: the stored interval
  EXPECT_EQ(b.frames, a.frames);
  expect_same_outputs(whole.output_directory, part.output_directory);
  EXPECT_EQ(
      nlohmann::json::parse(read_file(part.output_directory / "summary.json"))["resumed_from"], 60);

  rest.steps = 50;
  try {
    resume_run(part.output_directory / "checkpoint.bin", rest);
    FAIL() << "expected a RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("already at step 100"), std::string::npos) << e.what();
  }
}

// A scene whose body is a mesh named relative to the scene's directory, checkpointed and
// resumed from another current directory: the resumed run finds the mesh where the scene
// is (the checkpoint stores the scene's directory) and continues bit for bit.
TEST(Run, ResumedMeshSceneFindsItsMeshFromAnotherDirectory) {
  const fs::path dir = fresh_directory("run_test", "resume_mesh_scene");
  fs::create_directories(dir / "meshes");
  {
    // The unit cube, wound outward.
    std::ofstream obj(dir / "meshes" / "cube.obj");
    obj << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
           "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n"
           "f 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n";
    std::ofstream scene(dir / "scene.json");
    scene << R"({"name": "mesh_cube", "body": {"mesh": "meshes/cube.obj", "spacing": 0.25},
                 "material": {"youngs_modulus": 1, "poisson_ratio": 0.3, "relaxation_time": 0.5,
                              "density": 1},
                 "gravity": [0, 0, -0.1], "time": {"dt": 0.01, "steps": 20},
                 "output": {"interval": 0}})";
  }
  const std::string text = read_file(dir / "scene.json");
  const Scene scene = load_scene(dir / "scene.json");
  EXPECT_EQ(scene.base_directory, fs::absolute(dir).lexically_normal());
  RunOptions whole;
  whole.output_directory = dir / "whole";
  const RunSummary a = run_scene(scene, text, whole);
  ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
  EXPECT_EQ(a.material_particles, 64);  // 4 x 4 x 4 lattice points inside the cube
  RunOptions part;
  part.output_directory = dir / "part";
  part.steps = 10;
  part.checkpoint_every = 10;
  ASSERT_EQ(run_scene(scene, text, part).steps, 10);

  const fs::path elsewhere = fresh_directory("run_test", "resume_mesh_elsewhere");
  fs::create_directories(elsewhere);
  const fs::path previous = fs::current_path();
  fs::current_path(elsewhere);  // meshes/cube.obj does not exist here
  RunOptions rest;
  rest.output_directory = dir / "part";
  rest.steps = 20;
  RunSummary b;
  try {
    b = resume_run(dir / "part" / "checkpoint.bin", rest);
  } catch (...) {
    fs::current_path(previous);
    throw;
  }
  fs::current_path(previous);
  ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
  EXPECT_EQ(b.steps, 20);
  EXPECT_EQ(read_file(dir / "whole" / "probes.csv"), read_file(dir / "part" / "probes.csv"));
  expect_same_frames(dir / "whole", dir / "part", "particles.pvd");
}

// A cut scene stopped before the blade reaches the body (step 30), while it is in the
// body and cutting (60), and after the cut (120), then resumed, is the run left alone,
// bit for bit: the cuts, the scalpel's progress and the cut-surface output included.
// Converting is stopped mid-cut only (the sanitized suite runs this ten times slower).
TEST(Run, CutSceneResumedBeforeDuringAndAfterTheCutIsBitIdentical) {
  for (const std::string method : {"split", "convert"}) {
    SCOPED_TRACE(method);
    const std::string text = cut_scene_text([&](nlohmann::json& j) {
      j["cutting"]["method"] = method;
      // The blade starts further out and moves twice as fast: it meets the body at step
      // 38, issues cut surfaces at steps 51, 64, ... and leaves the body at step 88; the
      // path ends at 95.
      j["cutting"]["path"][0]["tip"][1] = -2.0;
      j["cutting"]["path"][1]["time"] = 0.95;
      j["time"]["steps"] = 150;
      j["output"]["interval"] = 30;  // a stopped run writes a frame at its last step
    });
    const Scene scene = parse_scene(text);
    RunOptions whole;
    whole.output_directory = fresh_directory("run_test", "cut_whole_" + method);
    whole.checkpoint_every = 30;
    const RunSummary a = run_scene(scene, text, whole);
    ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
    ASSERT_TRUE(a.cutting);
    if (method == "split") {
      EXPECT_EQ(a.hybrid_particles, 72);  // both sides of the mid-plane, 36 each
    } else {
      EXPECT_GT(a.cutting->converted, 0);
    }

    const std::vector<std::int64_t> stops =
        method == "split" ? std::vector<std::int64_t>{30, 60, 120} : std::vector<std::int64_t>{60};
    for (const std::int64_t stop : stops) {
      SCOPED_TRACE(stop);
      RunOptions part = whole;
      part.output_directory =
          fresh_directory("run_test", "cut_part_" + method + std::to_string(stop));
      part.steps = stop;
      ASSERT_EQ(run_scene(scene, text, part).steps, stop);
      const Checkpoint c = read_checkpoint(part.output_directory / "checkpoint.bin");
      ASSERT_TRUE(c.cutting);
      const CutStatistics& cut = c.cutting->session.statistics;
      EXPECT_EQ(cut.pairs_severed + cut.converted > 0, stop > 30);  // nothing cut before
      EXPECT_EQ(c.cutting->path_finished, stop == 120);
      if (method == "split") {
        EXPECT_EQ(c.cutting->session.generator.cutting, stop == 60);
      }
      if (stop == 60) {  // mid-cut: a part of what the whole run cuts
        EXPECT_LT(cut.pairs_severed + cut.converted,
                  a.cutting->pairs_severed + a.cutting->converted);
      }

      RunOptions rest;
      rest.output_directory = part.output_directory;
      rest.steps = 150;
      const RunSummary b = resume_run(part.output_directory / "checkpoint.bin", rest);
      ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
      EXPECT_EQ(b.hybrid_particles, a.hybrid_particles);
      expect_same_outputs(whole.output_directory, part.output_directory);
    }
  }
}

// A checkpoint of a cut scene whose scene was exchanged (or whose model a different
// sphcut would build otherwise) is refused, naming what does not fit; so are a truncated
// and a corrupted one. Nothing is written then.
TEST(Run, CutCheckpointThatDoesNotFitItsSceneIsRefused) {
  const std::string text = cut_scene_text([](nlohmann::json& j) { j["time"]["steps"] = 60; });
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "cut_mismatch");
  options.checkpoint_every = 60;
  ASSERT_EQ(run_scene(parse_scene(text), text, options).status, RunStatus::Completed);
  const fs::path& dir = options.output_directory;
  const Checkpoint c = read_checkpoint(dir / "checkpoint.bin");
  ASSERT_TRUE(c.cutting);
  ASSERT_GT(c.cutting->session.statistics.pairs_severed, 0);

  RunOptions rest;
  rest.output_directory = dir / "resumed";
  rest.steps = 80;
  auto refusal = [&](const fs::path& file) -> std::string {
    try {
      resume_run(file, rest);
    } catch (const CheckpointError& e) {
      return e.what();
    }
    return "(no error)";
  };
  auto with_scene = [&](const std::function<void(nlohmann::json&)>& edit) {
    Checkpoint forged = c;
    nlohmann::json j = nlohmann::json::parse(c.scene_text);
    edit(j);
    forged.scene_text = j.dump(2);
    write_checkpoint(dir / "forged.bin", forged);
    return refusal(dir / "forged.bin");
  };
  std::string m = with_scene([](nlohmann::json& j) { j["material"]["youngs_modulus"] = 0.8; });
  EXPECT_NE(m.find("forged.bin does not fit the model built from its scene: the operator "
                   "compiled from its scene and edits has checksum "),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("written for another scene or by another version of sphcut"), std::string::npos)
      << m;
  m = with_scene([](nlohmann::json& j) { j["kernel"]["smoothing_ratio"] = 0.8; });
  EXPECT_NE(m.find("neighbour pairs, the model has"), std::string::npos) << m;
  m = with_scene([](nlohmann::json& j) { j.erase("cutting"); });
  EXPECT_NE(m.find("it stores cuts but its scene has no \"cutting\""), std::string::npos) << m;

  const std::string bytes = read_file(dir / "checkpoint.bin");
  std::ofstream(dir / "short.bin", std::ios::binary) << bytes.substr(0, bytes.size() - 1000);
  m = refusal(dir / "short.bin");
  EXPECT_NE(m.find("short.bin is truncated: expected " + std::to_string(bytes.size())),
            std::string::npos)
      << m;
  std::string flipped = bytes;
  flipped[bytes.find("CUTS") + 30] ^= 0x01;  // a blade pose
  std::ofstream(dir / "flipped.bin", std::ios::binary) << flipped;
  m = refusal(dir / "flipped.bin");
  EXPECT_NE(m.find("checksum mismatch: the file is corrupt"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(rest.output_directory));
}

TEST(Run, CheckpointsNeedTheSceneText) {
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "no_text");
  options.checkpoint_every = 10;
  EXPECT_THROW(run_scene(default_scene(), options), RunError);
}

// dt above the limit, forced: the energy check stops the run long before anything
// overflows, names the step, the particle and the cause, and keeps the last good state,
// from which a resumed run reproduces the same stop.
TEST(Run, UnstableSceneStopsWithThePromisedMessageAndKeepsTheLastGoodState) {
  const std::string text = scene_text([](nlohmann::json& j) {
    j["body"]["particles"] = {6, 6, 6};
    j["body"]["spacing"] = 0.375;  // same 2.25 cube, stable limit 0.094
    j["time"]["dt"] = 0.1;
    j["time"]["steps"] = 5000;
    j["output"]["interval"] = 100;
  });
  const Scene scene = parse_scene(text);
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "unstable");
  options.force = true;
  const RunSummary r = run_scene(scene, text, options);
  ASSERT_EQ(r.status, RunStatus::Diverged);
  EXPECT_LT(r.steps, 5000);
  const std::string& m = r.message;
  EXPECT_EQ(m.rfind("energy growth at step " + std::to_string(r.steps) + ": total energy ", 0), 0u)
      << m;
  EXPECT_NE(m.find("times the reference energy"), std::string::npos) << m;
  EXPECT_NE(m.find("largest |acceleration| at particle "), std::string::npos) << m;
  EXPECT_NE(m.find("(lattice "), std::string::npos) << m;
  EXPECT_NE(m.find("likely cause: dt too large for the material (stable limit 0.09"),
            std::string::npos)
      << m;
  const fs::path kept = options.output_directory / "last_good_checkpoint.bin";
  EXPECT_EQ(r.last_good_checkpoint, kept);
  EXPECT_NE(m.find(kept.string()), std::string::npos) << m;

  // The kept state: checked good at an energy check before the stop, and finite.
  const Checkpoint c = read_checkpoint(kept);
  EXPECT_LT(c.state.step, r.steps);
  EXPECT_GE(c.state.step, r.steps - options.energy_check_interval);
  EXPECT_NE(m.find("last good state (step " + std::to_string(c.state.step) + ")"),
            std::string::npos)
      << m;
  for (const Vec3& d : c.state.displacement) ASSERT_TRUE(d.allFinite());
  EXPECT_EQ(std::count(c.probes_csv.begin(), c.probes_csv.end(), '\n'), c.state.step + 2);

  RunOptions again;
  again.output_directory = options.output_directory;
  const RunSummary r2 = resume_run(kept, again);
  EXPECT_EQ(r2.steps, r.steps);
  EXPECT_EQ(r2.message, r.message);
}

// The same for a cut scene: the kept state holds the cuts, and the replay from it stops
// where the run did, naming the cut as the likely cause.
TEST(Run, UnstableCutSceneKeepsTheLastGoodStateWithItsCuts) {
  const std::string text = cut_scene_text([](nlohmann::json& j) {
    j["operator"] = "corrected";  // as above; the copy rule lets it be cut
    j["stress_free_rule"] = "copy";
    j["time"]["dt"] = 0.1;  // the scalpel crosses the body in steps 2 to 12
    j["time"]["steps"] = 5000;
    j["output"]["interval"] = 100;
  });
  RunOptions options;
  options.output_directory = fresh_directory("run_test", "unstable_cut");
  options.force = true;
  const RunSummary r = run_scene(parse_scene(text), text, options);
  ASSERT_EQ(r.status, RunStatus::Diverged);
  EXPECT_NE(r.message.find("likely cause: too little damping after a cut (the model was edited "
                           "at step "),
            std::string::npos)
      << r.message;
  const fs::path kept = options.output_directory / "last_good_checkpoint.bin";
  EXPECT_EQ(r.last_good_checkpoint, kept);
  EXPECT_NE(r.message.find(kept.string()), std::string::npos) << r.message;
  const Checkpoint c = read_checkpoint(kept);
  ASSERT_TRUE(c.cutting);
  EXPECT_TRUE(c.cutting->path_finished);
  EXPECT_EQ(c.cutting->session.statistics.pairs_severed, r.cutting->pairs_severed);
  EXPECT_TRUE(c.cutting->last_model_edit_step);

  RunOptions again;
  again.output_directory = options.output_directory;
  const RunSummary r2 = resume_run(kept, again);
  EXPECT_EQ(r2.steps, r.steps);
  EXPECT_EQ(r2.message, r.message);
  EXPECT_EQ(r2.hybrid_particles, r.hybrid_particles);
}

TEST(Run, LikelyCauseNamesTheDtLimitAGrowingModeOrACut) {
  Scene scene = default_scene();
  StabilityEstimate stability;
  stability.dt_beeman = 0.05;
  scene.dt = 0.1;
  EXPECT_NE(likely_blow_up_cause(scene, stability, std::nullopt)
                .find("dt too large for the material (stable limit 0.05"),
            std::string::npos);
  EXPECT_NE(likely_blow_up_cause(scene, stability, 120).find("too little damping after a cut"),
            std::string::npos);
  scene.dt = 0.01;
  stability.growth_rate = 0.01;
  EXPECT_NE(likely_blow_up_cause(scene, stability, std::nullopt).find("growing boundary mode"),
            std::string::npos);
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
  const fs::path dir = fresh_directory("run_test", "cli");
  fs::create_directories(dir);
  const std::string cli = SPHCUT_CLI;
  auto status = [](const std::string& cmd) {
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  EXPECT_EQ(status(cli + " run --steps 20 --out " + (dir / "out").string() + " 2>/dev/null"), 0);
  EXPECT_TRUE(fs::exists(dir / "out" / "summary.json"));
  EXPECT_EQ(status(cli + " info > " + (dir / "info.txt").string()), 0);
  const std::string info = read_file(dir / "info.txt");
  EXPECT_NE(info.find("729 material, 1468 ghost, 2197 total"), std::string::npos) << info;
  EXPECT_NE(info.find("stable dt"), std::string::npos) << info;

  std::ofstream(dir / "bad.json") << R"({"material": {"poisson_ratio": 0.5}})";
  EXPECT_EQ(
      status(cli + " run " + (dir / "bad.json").string() + " 2> " + (dir / "err.txt").string()), 2);
  EXPECT_NE(read_file(dir / "err.txt").find("material.poisson_ratio = 0.5"), std::string::npos);

  std::ofstream(dir / "fast.json") << R"({"time": {"dt": 1.0, "steps": 3}})";
  EXPECT_EQ(status(cli + " run " + (dir / "fast.json").string() + " --out " +
                   (dir / "fast").string() + " 2> " + (dir / "err2.txt").string()),
            2);
  EXPECT_NE(read_file(dir / "err2.txt").find("largest stable explicit step"), std::string::npos);
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

int wait_status(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

// A CLI run of `scene_text` killed with SIGKILL after a checkpoint appeared, resumed with
// --resume, gives the outputs of the same run left alone, bit for bit. The uninterrupted
// run goes alongside (one thread each). Returns the checkpoint the resumed run started from.
Checkpoint expect_killed_run_resumes_bit_identically(const std::string& name,
                                                     const std::string& scene_text,
                                                     std::int64_t total, std::int64_t every) {
  const fs::path dir = fresh_directory("run_test", name);
  fs::create_directories(dir);
  std::ofstream(dir / "scene.json") << scene_text;
  const std::string cli = SPHCUT_CLI;
  const std::string scene = (dir / "scene.json").string(), interval = std::to_string(every);
  auto run_args = [&](const std::string& out) {
    return std::vector<std::string>{
        cli, "run", scene, "--out", out, "--checkpoint-every", interval, "--threads", "1"};
  };
  const pid_t whole =
      spawn(run_args((dir / "whole").string()), dir / "whole.out", dir / "whole.err");
  const pid_t killed =
      spawn(run_args((dir / "killed").string()), dir / "killed.out", dir / "killed.err");
  EXPECT_GT(whole, 0);
  EXPECT_GT(killed, 0);
  if (whole <= 0 || killed <= 0) return {};

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(dir / "killed" / "checkpoint.bin") &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // into the next interval
  kill(killed, SIGKILL);
  const int killed_status = wait_status(killed);
  EXPECT_TRUE(WIFSIGNALED(killed_status) && WTERMSIG(killed_status) == SIGKILL)
      << "the run finished before it was killed: make the scene longer";
  const Checkpoint at = read_checkpoint(dir / "killed" / "checkpoint.bin");
  EXPECT_GT(at.state.step, 0);
  EXPECT_LT(at.state.step, total);
  EXPECT_FALSE(fs::exists(dir / "killed" / "summary.json"));  // it never got to the end

  // --out defaults to the checkpoint's directory: the outputs are appended to.
  const pid_t resumed =
      spawn({cli, "run", "--resume", (dir / "killed" / "checkpoint.bin").string()},
            dir / "resumed.out", dir / "resumed.err");
  EXPECT_GT(resumed, 0);
  const int resumed_status = resumed > 0 ? wait_status(resumed) : -1;
  const int whole_status = wait_status(whole);
  EXPECT_TRUE(WIFEXITED(resumed_status) && WEXITSTATUS(resumed_status) == 0)
      << read_file(dir / "resumed.err");
  EXPECT_TRUE(WIFEXITED(whole_status) && WEXITSTATUS(whole_status) == 0)
      << read_file(dir / "whole.err");
  EXPECT_NE(read_file(dir / "resumed.out").find("resumed at step " + std::to_string(at.state.step)),
            std::string::npos)
      << read_file(dir / "resumed.out");
  expect_same_outputs(dir / "whole", dir / "killed");
  return at;
}

// The issue's test, for an uncut scene: about a second and a half of stepping, so the
// kill lands well before the end.
TEST(Cli, KilledRunResumedFromItsCheckpointIsBitIdentical) {
  expect_killed_run_resumes_bit_identically("kill", scene_text([](nlohmann::json& j) {
                                              j["time"]["steps"] = 8000;
                                              j["output"]["interval"] = 1000;
                                            }),
                                            8000, 1000);
}

// And for a cut scene killed while the blade is in the body: the scalpel crosses it
// slowly (from step 280 to about 2200, a cut surface at step 780 and every 470 steps
// after), so the checkpoint the run resumes from (step 900, or a later one on a fast
// machine) holds part of the cut and the scalpel in the body.
TEST(Cli, KilledCutRunResumedMidCutIsBitIdentical) {
  const Checkpoint at =
      expect_killed_run_resumes_bit_identically("kill_cut", cut_scene_text([](nlohmann::json& j) {
                                                  j["time"]["steps"] = 3000;
                                                  j["output"]["interval"] = 500;
                                                  j["cutting"]["path"][1]["time"] = 25.0;
                                                }),
                                                3000, 900);
  ASSERT_TRUE(at.cutting);
  EXPECT_TRUE(at.cutting->session.generator.cutting) << "resumed at step " << at.state.step;
  EXPECT_GT(at.cutting->session.statistics.pairs_severed, 0);
}

// Exit codes and messages of checkpointing: SCENE with --resume, a corrupt checkpoint, a
// target below the checkpoint, and a blow-up.
TEST(Cli, ResumeErrorsAndBlowUpExitCodes) {
  const fs::path dir = fresh_directory("run_test", "cli_resume");
  fs::create_directories(dir);
  const std::string cli = SPHCUT_CLI;
  auto status = [](const std::string& cmd) {
    const int s = std::system(cmd.c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  const std::string err = " 2> " + (dir / "err.txt").string();
  std::ofstream(dir / "scene.json")
      << scene_text([](nlohmann::json& j) { j["time"]["steps"] = 20; });
  const std::string scene = (dir / "scene.json").string();
  const std::string out = (dir / "out").string();
  ASSERT_EQ(status(cli + " run " + scene + " --out " + out + " --checkpoint-every 10 > " +
                   (dir / "stdout.txt").string() + err),
            0);
  EXPECT_NE(read_file(dir / "stdout.txt").find("checkpoint.bin"), std::string::npos);
  const fs::path checkpoint = dir / "out" / "checkpoint.bin";
  ASSERT_TRUE(fs::exists(checkpoint));

  EXPECT_EQ(status(cli + " run " + scene + " --resume " + checkpoint.string() + err), 108);
  EXPECT_NE(read_file(dir / "err.txt").find("give no SCENE with it"), std::string::npos)
      << read_file(dir / "err.txt");

  EXPECT_EQ(status(cli + " run --resume " + checkpoint.string() + " --steps 5" + err), 2);
  EXPECT_NE(read_file(dir / "err.txt").find("already at step 20"), std::string::npos)
      << read_file(dir / "err.txt");

  std::string bytes = read_file(checkpoint);
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 1);
  std::ofstream(dir / "corrupt.bin", std::ios::binary) << bytes;
  EXPECT_EQ(status(cli + " run --resume " + (dir / "corrupt.bin").string() + err), 4);
  EXPECT_NE(read_file(dir / "err.txt").find("checksum mismatch: the file is corrupt"),
            std::string::npos)
      << read_file(dir / "err.txt");

  std::ofstream(dir / "unstable.json") << scene_text([](nlohmann::json& j) {
    j["body"]["particles"] = {6, 6, 6};
    j["body"]["spacing"] = 0.375;
    j["time"]["dt"] = 0.1;
    j["time"]["steps"] = 5000;
  });
  EXPECT_EQ(status(cli + " run " + (dir / "unstable.json").string() + " --force --out " +
                   (dir / "unstable").string() + " > /dev/null" + err),
            3);
  const std::string stopped = read_file(dir / "err.txt");
  EXPECT_NE(stopped.find("sphcut: run stopped: energy growth at step "), std::string::npos)
      << stopped;
  EXPECT_NE(stopped.find("last_good_checkpoint.bin"), std::string::npos) << stopped;
  EXPECT_TRUE(fs::exists(dir / "unstable" / "last_good_checkpoint.bin"));
}

}  // namespace
}  // namespace sphcut
