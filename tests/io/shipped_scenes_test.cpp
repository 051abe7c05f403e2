// Every scene shipped in scenes/ loads, is within its explicit stability limit, has no
// growing modes, and runs a few steps to a finite result: a shipped scene that `sphcut run`
// would refuse, or that blows up, is a bug in the scene (or in the code). A scene with
// "cutting" must also cut: its blade enters the body, and a split issues cut surfaces; the
// three thesis chapter 5 experiments cut what their descriptions say.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/blade_contact.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/default_scene.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

const fs::path& scenes_directory() {
  static const fs::path dir = fs::path(SPHCUT_SOURCE_DIR) / "scenes";
  return dir;
}

std::vector<fs::path> shipped_scenes() {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(scenes_directory(), ec))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// A GoogleTest parameter name: the file's stem with anything but [A-Za-z0-9] as '_'.
std::string test_name(const testing::TestParamInfo<fs::path>& info) {
  std::string name = info.param.stem().string();
  for (char& c : name)
    if (std::isalnum(static_cast<unsigned char>(c)) == 0) c = '_';
  return name;
}

TEST(ShippedScenes, DirectoryHoldsTheDefaultScene) {
  const std::vector<fs::path> files = shipped_scenes();
  ASSERT_FALSE(files.empty()) << "no *.json in " << scenes_directory();
  for (const char* name : {"thesis_prestretch.json", "thesis_vertical_cut.json",
                           "thesis_perforation.json", "thesis_diagonal_cut.json"})
    EXPECT_NE(std::find(files.begin(), files.end(), scenes_directory() / name), files.end())
        << name;
  // The embedded default is the vertical cut.
  EXPECT_EQ(default_scene().name, load_scene(scenes_directory() / "thesis_vertical_cut.json").name);
}

class ShippedScene : public testing::TestWithParam<fs::path> {};

TEST_P(ShippedScene, LoadsIsStableAndRuns) {
  const fs::path& file = GetParam();
  Scene scene;
  ASSERT_NO_THROW(scene = load_scene(file)) << file;

  const SceneInfo info = describe(scene);
  EXPECT_GT(info.material_particles, 0);
  const Real limit = info.stability.dt_limit(scene.integrator.kind);
  EXPECT_GT(limit, 0);
  EXPECT_LE(scene.dt, limit) << "time.dt is above the explicit stability limit";
  EXPECT_EQ(info.stability.growth_rate, 0) << "growing modes: `sphcut run` would refuse it";

  RunOptions options;
  options.output_directory =
      fs::temp_directory_path() / ("sphcut_shipped_scene_" + file.stem().string());
  fs::remove_all(options.output_directory);
  options.steps = 20;
  RunSummary r;
  ASSERT_NO_THROW(r = run_scene(scene, options)) << file;
  EXPECT_EQ(r.status, RunStatus::Completed) << r.message;
  EXPECT_EQ(r.steps, 20);
  EXPECT_TRUE(std::isfinite(r.max_displacement));
  EXPECT_TRUE(fs::exists(options.output_directory / "summary.json"));
  fs::remove_all(options.output_directory);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, ShippedScene, testing::ValuesIn(shipped_scenes()),
                         test_name);

// --- Scenes with "cutting" ---

// The shipped scenes with a "cutting" section, judged from their JSON alone: this list is
// made when the test program starts, for every test it runs, and parsing a scene samples
// its mesh body (the liver's winding numbers: 1.3 s per start in Release, 17 s under the
// sanitizers). A scene that does not parse fails LoadsIsStableAndRuns.
std::vector<fs::path> cut_scenes() {
  std::vector<fs::path> files;
  for (const fs::path& file : shipped_scenes()) {
    std::ifstream in(file);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (!j.is_discarded() && j.is_object() && j.contains("cutting")) files.push_back(file);
  }
  return files;
}

// The times the run loop moves the blade to: after every step up to the last keyframe.
std::vector<Real> blade_times(const Scene& scene) {
  std::vector<Real> times;
  const Real end = scene.cutting->path.keyframes.back().time;
  for (std::int64_t n = 1; n <= scene.steps; ++n) {
    times.push_back(static_cast<Real>(n) * scene.dt);
    if (times.back() >= end) break;
  }
  return times;
}

// The scene's scalpel run along its whole path on the initial state, without stepping: what
// it cuts, as the run loop would cut it in a body that does not move.
struct DryCut {
  Model model;
  std::vector<CutSurface> surfaces;
  CutStatistics statistics;
};

DryCut cut_without_motion(const Scene& scene) {
  DryCut r{build_model(scene.model), {}, {}};
  State state = initial_state(r.model, scene);
  CuttingSession session(r.model, scene.cutting->settings);
  for (const Real t : blade_times(scene))
    session.move_to(r.model, state, pose_at(scene.cutting->path, t));
  session.finish(r.model, state);
  r.surfaces = session.surfaces();
  r.statistics = session.statistics();
  return r;
}

// Operator entries that couple a particle with `side` true to one with `side` false (an
// explicit zero a cut leaves is no coupling: compiled_operator.hpp).
template <typename Side>
Index coupling(const Model& m, const Side& side) {
  Index n = 0;
  for (Index row = 0; row < m.op.row_count(); ++row)
    for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e)
      n +=
          !is_explicit_zero(entry_block(m.op, row, e)) &&
          side(m.reference_position[m.op.rows[row]]) != side(m.reference_position[m.op.columns[e]]);
  return n;
}

class ShippedCutScene : public testing::TestWithParam<fs::path> {};

// The blade starts and ends outside the body and is inside it in between, tested as the
// cutting session tests it (the current positions of the initial state).
TEST_P(ShippedCutScene, BladeEntersTheBodyFromOutside) {
  const Scene scene = load_scene(GetParam());
  const Model model = build_model(scene.model);
  const State state = initial_state(model, scene);
  std::vector<std::uint8_t> counted(model.particle_count());
  for (Index p = 0; p < model.particle_count(); ++p) counted[p] = has_state(model.kind[p]);
  const BodyProximity body(current_positions(model, state), counted,
                           default_contact_radius(model.lattice.body.spacing));
  const ScalpelPath& path = scene.cutting->path;
  const Blade& blade = scene.cutting->settings.blade;
  const std::vector<Real> times = blade_times(scene);
  ASSERT_GE(times.size(), 2u);
  EXPECT_GE(times.back(), path.keyframes.back().time) << "the run ends before the blade does";
  EXPECT_FALSE(body.touches(pose_at(path, times.front()), blade))
      << "the blade starts inside the body";
  EXPECT_FALSE(body.touches(pose_at(path, times.back()), blade)) << "the blade ends inside";
  std::size_t inside = 0;
  for (const Real t : times) inside += body.touches(pose_at(path, t), blade);
  EXPECT_GT(inside, 0u) << "the blade never touches the body";
  // The cut is over early: at least 10 times as long is left for the relaxation.
  EXPECT_GE(scene.steps, 10 * static_cast<std::int64_t>(times.size()));
}

// A split issues cut surfaces and severs pairs; a conversion converts particles.
TEST_P(ShippedCutScene, ScalpelCuts) {
  const Scene scene = load_scene(GetParam());
  const DryCut cut = cut_without_motion(scene);
  if (scene.cutting->settings.method == CutMethod::Split) {
    EXPECT_GE(cut.statistics.surfaces, 1);
    EXPECT_EQ(cut.statistics.surfaces, static_cast<Index>(cut.surfaces.size()));
    EXPECT_GT(cut.statistics.pairs_severed, 0);
    EXPECT_GT(cut.model.count(ParticleKind::Hybrid), 0);
  } else {
    EXPECT_EQ(cut.statistics.surfaces, 0);
    EXPECT_GT(cut.statistics.converted, 0);
  }
}

// The run loop through the whole cut and a little beyond stays finite and reports the cut.
TEST_P(ShippedCutScene, RunsThroughItsCut) {
  const fs::path& file = GetParam();
  const Scene scene = load_scene(file);
  RunOptions options;
  options.output_directory =
      fs::temp_directory_path() / ("sphcut_shipped_cut_" + file.stem().string());
  fs::remove_all(options.output_directory);
  options.steps = static_cast<std::int64_t>(blade_times(scene).size()) + 50;
  options.energy_check_interval = 10;
  RunSummary r;
  ASSERT_NO_THROW(r = run_scene(scene, options)) << file;
  EXPECT_EQ(r.status, RunStatus::Completed) << r.message;
  EXPECT_TRUE(std::isfinite(r.max_displacement));
  ASSERT_TRUE(r.cutting.has_value());
  if (scene.cutting->settings.method == CutMethod::Split) {
    EXPECT_GE(r.cutting->surfaces, 1);
    EXPECT_GT(r.hybrid_particles, 0);
  } else {
    EXPECT_GT(r.cutting->converted, 0);
  }
  fs::remove_all(options.output_directory);
}

INSTANTIATE_TEST_SUITE_P(ShippedScenes, ShippedCutScene, testing::ValuesIn(cut_scenes()),
                         test_name);

TEST(ShippedCutScenes, TheThreeThesisExperimentsCut) {
  const std::vector<fs::path> files = cut_scenes();
  for (const char* name :
       {"thesis_perforation.json", "thesis_vertical_cut.json", "thesis_diagonal_cut.json"})
    EXPECT_NE(std::find(files.begin(), files.end(), scenes_directory() / name), files.end())
        << name << " is missing or has no \"cutting\"";
}

// Fig. 5-2: the cube is cut apart at the mid-plane x = 1.125, all the way through. No
// operator entry couples the two pieces (column 4, on the plane, goes with the -x piece).
TEST(ShippedCutScenes, VerticalCutSeparatesTheCubeAtItsMidPlane) {
  const DryCut cut =
      cut_without_motion(load_scene(scenes_directory() / "thesis_vertical_cut.json"));
  EXPECT_GE(cut.surfaces.size(), 3u);
  EXPECT_EQ(coupling(cut.model, [](const Vec3& xi) { return xi.x() > 1.125; }), 0);
  for (const CutSurface& s : cut.surfaces) {
    EXPECT_LT((normal(s).cwiseAbs() - Vec3::UnitX()).norm(), 1e-12);  // the plane x = const
    EXPECT_NEAR(s.origin.x(), 1.125, 1e-12);
  }
  // The uncut cube couples the halves, so the test above can fail.
  const Model uncut =
      build_model(load_scene(scenes_directory() / "thesis_vertical_cut.json").model);
  EXPECT_GT(coupling(uncut, [](const Vec3& xi) { return xi.x() > 1.125; }), 0);
}

// Fig. 5-1: an incomplete perforation along z: the middle column is converted except its
// two lowest particles.
TEST(ShippedCutScenes, PerforationConvertsTheColumnButTwoParticles) {
  const Scene scene = load_scene(scenes_directory() / "thesis_perforation.json");
  EXPECT_EQ(scene.cutting->settings.method, CutMethod::Convert);
  const DryCut cut = cut_without_motion(scene);
  EXPECT_EQ(cut.statistics.converted, 7);
  const Model original = build_model(scene.model);
  Index column_material = 0;
  for (Index p = 0; p < cut.model.particle_count(); ++p) {
    const Vec3& xi = cut.model.reference_position[p];
    const bool in_column = std::abs(xi.x() - 1.125) < 1e-9 && std::abs(xi.y() - 1.125) < 1e-9 &&
                           xi.z() > 0 && xi.z() < 2.25;
    if (!in_column) {
      EXPECT_EQ(cut.model.kind[p], original.kind[p]) << "particle " << p << " outside the column";
      continue;
    }
    if (cut.model.kind[p] == ParticleKind::Ghost) {
      EXPECT_GT(xi.z(), 0.5) << "converted below the tip";
    } else {
      EXPECT_LT(xi.z(), 0.5) << "left above the tip";
      ++column_material;
    }
  }
  EXPECT_EQ(column_material, 2);
}

// Fig. 5-3: a diagonal cut into the top surface: pairs are severed only in the top four
// layers (above the tip at z = 1.25) and only near the line y = x + 0.125; the lower layers
// keep the two sides together.
TEST(ShippedCutScenes, DiagonalCutIsASurfaceCutAlongTheDiagonal) {
  const DryCut cut =
      cut_without_motion(load_scene(scenes_directory() / "thesis_diagonal_cut.json"));
  EXPECT_GE(cut.surfaces.size(), 3u);
  const Model& m = cut.model;
  Index severed = 0;
  for (Index a = 0; a < m.particle_count(); ++a)
    for (Index e = m.pairs.offsets[a]; e < m.pairs.offsets[a + 1]; ++e) {
      if (!m.pairs.severed[e]) continue;
      ++severed;
      const Vec3& xa = m.reference_position[a];
      const Vec3& xb = m.reference_position[m.pairs.neighbor[e]];
      EXPECT_GT(std::min(xa.z(), xb.z()), 1.25) << "severed below the blade's tip";
      // Each end within the kernel support of the line (|y - x - 0.125| / sqrt 2).
      for (const Vec3& x : {xa, xb})
        EXPECT_LT(std::abs(x.y() - x.x() - 0.125) / std::sqrt(2.0), 0.5);
    }
  EXPECT_GT(severed, 0);
  const auto above_line = [](const Vec3& xi) { return xi.y() > xi.x() + 0.125; };
  // Incomplete: the layers below still couple the two sides.
  EXPECT_GT(coupling(m, above_line), 0);
  // The cut layers do not, except where the cut meets the clamped x faces at the corners:
  // a fixed-face ghost is the odd image of a particle across the face, and one lying on the
  // other side of the cut line from its image (beyond the -x face next to the corner
  // particle at x = y = 0.125, and likewise at +x) couples the sides through the energy
  // cells around it, up to two neighbour hops into the body (docs/cutting.md, "Not done
  // yet"). Hence only rows whose two-hop stencil stays in the cut layers (z > 1.75) and
  // that lie more than two hops from the clamped faces.
  const auto away = [](const Vec3& xi) { return xi.z() > 1.75 && xi.x() > 0.6 && xi.x() < 1.65; };
  Index top_coupling = 0;
  for (Index row = 0; row < m.op.row_count(); ++row)
    for (Index e = m.op.offsets[row]; e < m.op.offsets[row + 1]; ++e) {
      const Vec3& xa = m.reference_position[m.op.rows[row]];
      const Vec3& xb = m.reference_position[m.op.columns[e]];
      top_coupling += !is_explicit_zero(entry_block(m.op, row, e)) && away(xa) &&
                      above_line(xa) != above_line(xb);
    }
  EXPECT_EQ(top_coupling, 0) << "entries across the cut within the cut layers";
}

}  // namespace
}  // namespace sphcut
