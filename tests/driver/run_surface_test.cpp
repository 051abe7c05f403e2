// The organ surface in a run: written per frame in every format, indexed, summarised, split
// in two by a full cut and not by an incision, and unchanged by a checkpoint and resume.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_support.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/default_scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;
using test_support::fresh_directory;
using test_support::read_file;

RunSummary run(const Scene& scene, const fs::path& dir, std::int64_t steps) {
  RunOptions options;
  options.output_directory = dir;
  options.steps = steps;
  return run_scene(scene, options);
}

TEST(RunSurface, DefaultSceneWritesTheSurfaceOfEveryFrameInEveryFormat) {
  Scene scene = default_scene();
  ASSERT_TRUE(scene.surface);
  scene.surface->formats = {MeshFormat::Vtp, MeshFormat::Obj, MeshFormat::Ply};
  const fs::path dir = fresh_directory("run_surface", "formats");
  const RunSummary r = run(scene, dir, 100);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  for (const char* step : {"000000", "000050", "000100"})
    for (const char* ext : {".vtp", ".obj", ".ply"})
      EXPECT_TRUE(fs::exists(dir / (std::string("surface_") + step + ext))) << step << ext;
  const std::string pvd = read_file(dir / "surface.pvd");
  EXPECT_NE(pvd.find("surface_000050.vtp"), std::string::npos);
  EXPECT_EQ(pvd.find(".obj"), std::string::npos);  // the index lists the VTK files only

  ASSERT_TRUE(r.surface);
  EXPECT_EQ(r.surface->updates, 3);  // at the frames (update every = 0)
  EXPECT_TRUE(r.surface->closed_manifold);
  EXPECT_GT(r.surface->triangles, 100);
  const nlohmann::json s = nlohmann::json::parse(read_file(dir / "summary.json"))["surface"];
  EXPECT_EQ(s["triangles"], r.surface->triangles);
  EXPECT_EQ(s["components"], r.surface->components);
  EXPECT_EQ(s["closed_manifold"], true);
  EXPECT_EQ(s["material_volume"].get<double>(), 729 * 0.25 * 0.25 * 0.25);
  EXPECT_GT(s["face_offset"].get<double>(), 0.0);
}

TEST(RunSurface, AFullCutMakesTwoClosedSurfacesAndAnIncisionOne) {
  // The default scene: the uncut, prestretched cube is one closed surface.
  Scene scene = default_scene();
  const RunSummary before = run(scene, fresh_directory("run_surface", "uncut"), 0);
  ASSERT_TRUE(before.surface);
  EXPECT_EQ(before.surface->components, 1);
  EXPECT_TRUE(before.surface->closed_manifold);

  // By t = 2 the blade (through the body from t = 0.2 to 1.1) has cut it in two and the
  // prestretch has opened the gap to about 0.9 spacings: two closed surfaces. (Later the
  // pieces sag unequally and, with no contact between them, their corners may overlap.)
  const RunSummary cut = run(scene, fresh_directory("run_surface", "cut"), 200);
  ASSERT_EQ(cut.status, RunStatus::Completed) << cut.message;
  ASSERT_TRUE(cut.surface);
  EXPECT_EQ(cut.surface->components, 2);
  EXPECT_TRUE(cut.surface->closed_manifold);

  // An incision: the blade's edge starts at mid-height, so only the top half is cut; the
  // cut opens but the body stays one piece.
  for (ScalpelKeyframe& k : scene.cutting->path.keyframes) k.tip.z() = 1.125;
  const RunSummary incision = run(scene, fresh_directory("run_surface", "incision"), 200);
  ASSERT_EQ(incision.status, RunStatus::Completed) << incision.message;
  ASSERT_TRUE(incision.surface);
  ASSERT_GT(incision.hybrid_particles, 0);
  EXPECT_EQ(incision.surface->components, 1);
  EXPECT_TRUE(incision.surface->closed_manifold);
}

TEST(RunSurface, ResumedRunWritesTheSameSurfacesInEveryUpdateMode) {
  // The incremental modes keep history that checkpoints do not store: the run restarts
  // them at each checkpoint, as a resumed run does, so both write the same files.
  nlohmann::json j = nlohmann::json::parse(default_scene_json());
  j.erase("cutting");
  j["time"]["steps"] = 60;
  j["output"]["interval"] = 5;  // the partial run's last step, 25, is a frame of both
  for (const char* mode : {"near_iso", "moved_particles"}) {
    j["surface"] = {{"update", {{"mode", mode}, {"every", 3}, {"full_every", 4}}}};
    const std::string text = j.dump();
    const Scene scene = parse_scene(text);
    RunOptions whole;
    whole.output_directory = fresh_directory("run_surface", std::string("whole_") + mode);
    whole.checkpoint_every = 25;
    ASSERT_EQ(run_scene(scene, text, whole).status, RunStatus::Completed);
    RunOptions part = whole;
    part.output_directory = fresh_directory("run_surface", std::string("part_") + mode);
    part.steps = 25;
    ASSERT_EQ(run_scene(scene, text, part).status, RunStatus::Completed);
    RunOptions rest;
    rest.output_directory = part.output_directory;
    rest.steps = 60;
    const RunSummary b = resume_run(part.output_directory / "checkpoint.bin", rest);
    ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
    EXPECT_EQ(read_file(whole.output_directory / "surface.pvd"),
              read_file(part.output_directory / "surface.pvd"));
    for (int step = 0; step <= 60; step += 5) {
      char name[32];
      std::snprintf(name, sizeof name, "surface_%06d.vtp", step);
      ASSERT_TRUE(fs::exists(whole.output_directory / name)) << name;
      EXPECT_TRUE(read_file(whole.output_directory / name) ==
                  read_file(part.output_directory / name))
          << mode << ": " << name << " differs";
    }
  }
}

}  // namespace
}  // namespace sphcut
