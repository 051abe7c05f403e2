#include "sphcut/io/scene.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "sphcut/cutting/scalpel.hpp"
#include "sphcut/io/default_scene.hpp"

namespace sphcut {
namespace {

using nlohmann::json;

const std::filesystem::path scenes_dir = std::filesystem::path(SPHCUT_SOURCE_DIR) / "scenes";
const std::filesystem::path shipped_scene = scenes_dir / "thesis_prestretch.json";

std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The base of the patches below: the uncut thesis scene (the default scene is a cut).
json base_json() { return json::parse(read_text(shipped_scene)); }

// The base scene with an RFC 7386 merge patch applied (null removes a key).
Scene parse_patched(const char* patch) {
  json j = base_json();
  j.merge_patch(json::parse(patch));
  return parse_scene(j.dump());
}

::testing::AssertionResult rejected_text(const std::string& text,
                                         std::initializer_list<std::string> needles) {
  try {
    parse_scene(text);
  } catch (const SceneError& e) {
    const std::string what = e.what();
    if (what.rfind("scene: ", 0) != 0)
      return ::testing::AssertionFailure() << "message lacks the \"scene: \" prefix: " << what;
    for (const std::string& n : needles)
      if (what.find(n) == std::string::npos)
        return ::testing::AssertionFailure() << "message lacks \"" << n << "\": " << what;
    return ::testing::AssertionSuccess() << what;
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "not a SceneError: " << e.what();
  }
  return ::testing::AssertionFailure() << "accepted: " << text;
}

// The default scene patched as above must fail with a message holding every needle.
::testing::AssertionResult rejected(const char* patch, std::initializer_list<std::string> needles) {
  json j = base_json();
  j.merge_patch(json::parse(patch));
  return rejected_text(j.dump(), needles);
}

Mat3 prestretch() {
  Mat3 g = Mat3::Zero();
  g(0, 0) = 0.1;
  return g;
}

void expect_thesis_scene(const Scene& s) {
  EXPECT_EQ(s.name, "thesis_prestretch");
  EXPECT_NE(s.description.find("chapter 5"), std::string::npos);
  const ModelSpec& m = s.model;
  EXPECT_EQ(m.material.youngs_modulus, 0.7);
  EXPECT_EQ(m.material.poisson_ratio, 0.3);
  EXPECT_EQ(m.material.relaxation_time, 0.2);
  EXPECT_EQ(m.material.density, 1.0);
  EXPECT_EQ(m.body.counts, (Int3{9, 9, 9}));
  EXPECT_EQ(m.body.spacing, 0.25);
  EXPECT_EQ(m.body.origin, Vec3::Zero());
  EXPECT_EQ(m.smoothing_ratio, 0.75);
  EXPECT_EQ(m.operator_kind, OperatorKind::Variational);
  EXPECT_EQ(m.boundaries.stress_free_rule, StressFreeRule::TractionFree);
  for (int f = 0; f < face_count; ++f) {
    const FaceCondition& c = m.boundaries.faces[static_cast<std::size_t>(f)];
    SCOPED_TRACE(face_name(f));
    if (face_axis(f) == 0) {
      EXPECT_EQ(c.type, FaceType::Fixed);
      EXPECT_EQ(c.displacement.gradient, prestretch());
      EXPECT_EQ(c.displacement.offset, Vec3::Zero());
    } else {
      EXPECT_EQ(c.type, FaceType::StressFree);
    }
  }
  EXPECT_EQ(m.gravity, Vec3(0, 0, -0.1));
  EXPECT_EQ(s.initial_displacement.gradient, prestretch());
  EXPECT_EQ(s.initial_displacement.offset, Vec3::Zero());
  EXPECT_EQ(s.dt, 0.01);
  EXPECT_EQ(s.steps, 1000);
  EXPECT_EQ(s.integrator.kind, IntegratorKind::Beeman);
  EXPECT_EQ(s.integrator.startup, StartupKind::EulerCromer);
  EXPECT_EQ(s.output_interval, 50);
  ASSERT_EQ(s.probes.size(), 2u);
  EXPECT_EQ(s.probes[0].name, "center");
  EXPECT_EQ(s.probes[0].position, Vec3(1.125, 1.125, 1.125));
  EXPECT_EQ(s.probes[1].name, "top_center");
  EXPECT_EQ(s.probes[1].position, Vec3(1.125, 1.125, 2.125));
}

TEST(SceneParse, ShippedSceneFile) {
  const Scene s = load_scene(shipped_scene);
  expect_thesis_scene(s);
  EXPECT_FALSE(s.cutting.has_value());
}

// The default scene is scenes/thesis_vertical_cut.json, embedded at build time: the
// thesis scene above with a blade sweeping the mid-plane x = 1.125 along y.
TEST(SceneParse, DefaultSceneIsTheVerticalCut) {
  EXPECT_EQ(std::string(default_scene_json()), read_text(scenes_dir / "thesis_vertical_cut.json"));
  const Scene s = default_scene();
  EXPECT_EQ(s.name, "thesis_vertical_cut");
  EXPECT_NE(s.description.find("Fig. 5-2"), std::string::npos);
  EXPECT_EQ(s.model.material.youngs_modulus, 0.7);
  EXPECT_EQ(s.model.material.poisson_ratio, 0.3);
  EXPECT_EQ(s.model.material.relaxation_time, 0.2);
  EXPECT_EQ(s.model.body.counts, (Int3{9, 9, 9}));
  EXPECT_EQ(s.model.body.spacing, 0.25);
  EXPECT_EQ(s.model.gravity, Vec3(0, 0, -0.1));
  EXPECT_EQ(s.initial_displacement.gradient, prestretch());
  EXPECT_EQ(s.dt, 0.01);
  EXPECT_EQ(s.steps, 3000);
  EXPECT_EQ(s.output_interval, 50);
  ASSERT_GE(s.probes.size(), 2u);
  EXPECT_EQ(s.probes[0].name, "center");
  EXPECT_EQ(s.probes[1].name, "top_center");
  ASSERT_TRUE(s.cutting.has_value());
  const SceneCutting& c = *s.cutting;
  EXPECT_EQ(c.settings.method, CutMethod::Split);
  EXPECT_EQ(c.settings.positions, CutPositions::Reference);
  ASSERT_EQ(c.path.keyframes.size(), 2u);
  for (const ScalpelKeyframe& k : c.path.keyframes) {
    EXPECT_EQ(k.tip.x(), 1.125);  // the mid-plane
    EXPECT_EQ(k.edge, Vec3::UnitZ());
    // Vertical and longer than the cube is high, below and above it.
    EXPECT_LT(k.tip.z(), 0);
    EXPECT_GT(k.tip.z() + c.settings.blade.length, 2.25);
  }
  // Swept along y from outside the body to outside.
  EXPECT_LT(c.path.keyframes.front().tip.y(), 0);
  EXPECT_GT(c.path.keyframes.back().tip.y(), 2.25);
}

TEST(SceneParse, EmptyObjectGivesStructDefaults) {
  const Scene s = parse_scene("{}");
  const Scene d;
  EXPECT_EQ(s.name, d.name);
  EXPECT_EQ(s.description, "");
  EXPECT_EQ(s.model.material.youngs_modulus, d.model.material.youngs_modulus);
  EXPECT_EQ(s.model.material.poisson_ratio, d.model.material.poisson_ratio);
  EXPECT_EQ(s.model.material.relaxation_time, d.model.material.relaxation_time);
  EXPECT_EQ(s.model.material.density, d.model.material.density);
  EXPECT_EQ(s.model.body.counts, d.model.body.counts);
  EXPECT_EQ(s.model.body.spacing, d.model.body.spacing);
  EXPECT_EQ(s.model.smoothing_ratio, d.model.smoothing_ratio);
  EXPECT_EQ(s.model.operator_kind, d.model.operator_kind);
  EXPECT_EQ(s.model.boundaries.stress_free_rule, d.model.boundaries.stress_free_rule);
  for (const FaceCondition& c : s.model.boundaries.faces) EXPECT_EQ(c.type, FaceType::StressFree);
  EXPECT_EQ(s.model.gravity, Vec3::Zero());
  EXPECT_EQ(s.initial_displacement.gradient, Mat3::Zero());
  EXPECT_EQ(s.dt, d.dt);
  EXPECT_EQ(s.steps, d.steps);
  EXPECT_EQ(s.integrator.kind, d.integrator.kind);
  EXPECT_EQ(s.integrator.startup, d.integrator.startup);
  EXPECT_EQ(s.output_interval, d.output_interval);
  EXPECT_TRUE(s.probes.empty());
}

TEST(SceneParse, ConstantDisplacement) {
  const Scene s = parse_patched(R"({
    "boundaries": {"+x": {"type": "fixed", "displacement": [0.5, -1, 2]}},
    "initial": {"displacement": [1, 2, 3]}})");
  const FaceCondition& c = s.model.boundaries.faces[static_cast<std::size_t>(Face::PlusX)];
  EXPECT_EQ(c.type, FaceType::Fixed);
  EXPECT_EQ(c.displacement.gradient, Mat3::Zero());
  EXPECT_EQ(c.displacement.offset, Vec3(0.5, -1, 2));
  EXPECT_EQ(s.initial_displacement.gradient, Mat3::Zero());
  EXPECT_EQ(s.initial_displacement.offset, Vec3(1, 2, 3));
}

TEST(SceneParse, AffineDisplacementRowsAndOffset) {
  const Scene s = parse_patched(R"({
    "boundaries": {"-z": {"type": "fixed", "displacement":
        {"gradient": [[1, 2, 3], [4, 5, 6], [7, 8, 9]], "offset": [0.1, 0.2, 0.3]}},
                   "+z": {"type": "fixed", "displacement": {"offset": [0, 0, -1]}},
                   "-y": {"type": "fixed"}},
    "initial": {"displacement": {"gradient": [[0, 1, 0], [0, 0, 0], [0, 0, 0]]}}})");
  const AffineField& f =
      s.model.boundaries.faces[static_cast<std::size_t>(Face::MinusZ)].displacement;
  Mat3 rows;
  rows << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  EXPECT_EQ(f.gradient, rows);  // rows of the JSON are rows of the matrix
  EXPECT_EQ(f.offset, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(f.at(Vec3(1, 0, 0)), Vec3(1.1, 4.2, 7.3));
  const FaceCondition& top = s.model.boundaries.faces[static_cast<std::size_t>(Face::PlusZ)];
  EXPECT_EQ(top.displacement.gradient, Mat3::Zero());
  EXPECT_EQ(top.displacement.offset, Vec3(0, 0, -1));
  const FaceCondition& clamped = s.model.boundaries.faces[static_cast<std::size_t>(Face::MinusY)];
  EXPECT_EQ(clamped.type, FaceType::Fixed);  // fixed without displacement: clamped at zero
  EXPECT_EQ(clamped.displacement.offset, Vec3::Zero());
  EXPECT_EQ(s.initial_displacement.gradient(0, 1), 1.0);
  EXPECT_EQ(s.initial_displacement.gradient.sum(), 1.0);
}

TEST(SceneParse, ExtentAndParticlesAgree) {
  const Scene a = parse_patched(R"({"body": {"particles": null, "extent": [2.25, 2.25, 2.25]}})");
  const Scene b = load_scene(shipped_scene);
  EXPECT_EQ(a.model.body.counts, b.model.body.counts);
  EXPECT_EQ(a.model.body.extent(), b.model.body.extent());
  // 0.3 / 0.1 = 2.9999999999999996 in binary: within the 1e-9 tolerance.
  const Scene c = parse_scene(R"({"body": {"extent": [0.3, 0.7, 1.1], "spacing": 0.1,
                                           "origin": [-1, 0, 2.5]}})");
  EXPECT_EQ(c.model.body.counts, (Int3{3, 7, 11}));
  EXPECT_EQ(c.model.body.origin, Vec3(-1, 0, 2.5));
}

TEST(SceneParse, EveryEnumValueAndIntegralFloats) {
  const Scene s = parse_patched(R"({
    "operator": "thesis", "stress_free_rule": "copy",
    "body": {"particles": [4.0, 5, 6], "spacing": 2},
    "time": {"integrator": "euler_cromer", "startup": "extrapolated", "steps": 0, "dt": 1},
    "output": {"interval": 0}, "probes": [{"name": "corner", "position": [0, 0, 0]},
                                          {"name": "far", "position": [8, 10, 12]}]})");
  EXPECT_EQ(s.model.operator_kind, OperatorKind::Thesis);
  EXPECT_EQ(s.model.boundaries.stress_free_rule, StressFreeRule::Copy);
  EXPECT_EQ(s.model.body.counts, (Int3{4, 5, 6}));
  EXPECT_EQ(s.model.body.spacing, 2.0);
  EXPECT_EQ(s.integrator.kind, IntegratorKind::EulerCromer);
  EXPECT_EQ(s.integrator.startup, StartupKind::Extrapolated);
  EXPECT_EQ(s.steps, 0);
  EXPECT_EQ(s.dt, 1.0);
  EXPECT_EQ(s.output_interval, 0);
  ASSERT_EQ(s.probes.size(), 2u);  // probes on the body's surface are inside
}

TEST(SceneParse, ImplicitIntegratorsAndTheirSolver) {
  const Scene be = parse_patched(R"({"time": {"integrator": "backward_euler"}})");
  EXPECT_EQ(be.integrator.kind, IntegratorKind::BackwardEuler);
  EXPECT_EQ(be.integrator.solver.method, KrylovMethod::Automatic);  // the defaults
  EXPECT_EQ(be.integrator.solver.tolerance, 1e-8);
  EXPECT_EQ(be.integrator.solver.max_iterations, 500);
  const Scene nm = parse_patched(R"({"time": {"integrator": "newmark", "solver":
      {"method": "bicgstab", "tolerance": 1e-6, "max_iterations": 40}}})");
  EXPECT_EQ(nm.integrator.kind, IntegratorKind::Newmark);
  EXPECT_EQ(nm.integrator.solver.method, KrylovMethod::BiCgStab);
  EXPECT_EQ(nm.integrator.solver.tolerance, 1e-6);
  EXPECT_EQ(nm.integrator.solver.max_iterations, 40);
  EXPECT_EQ(parse_patched(R"({"time": {"integrator": "newmark", "solver": {"method": "cg"}}})")
                .integrator.solver.method,
            KrylovMethod::ConjugateGradient);
  EXPECT_EQ(be.integrator.solver.preconditioner, PreconditionerKind::BlockJacobi);
  for (const auto& [name, kind] :
       {std::pair{"block_jacobi", PreconditionerKind::BlockJacobi},
        std::pair{"incomplete_cholesky", PreconditionerKind::IncompleteCholesky},
        std::pair{"cholesky", PreconditionerKind::Cholesky},
        std::pair{"multigrid", PreconditionerKind::Multigrid}}) {
    const std::string patch = std::string(R"({"time": {"integrator": "newmark", "solver": {)") +
                              R"("preconditioner": ")" + name + "\"}}}";
    EXPECT_EQ(parse_patched(patch.c_str()).integrator.solver.preconditioner, kind) << name;
  }
}

// Clamps with an implicit integrator: accepted (the clamped rows are eliminated,
// implicit_step_with_clamps), as the shipped liver scene run implicitly needs.
TEST(SceneParse, ClampsWithAnImplicitIntegrator) {
  const Scene s = parse_patched(R"({"time": {"integrator": "backward_euler"},
      "clamps": [{"name": "left", "region": {"box": {"min": [-1, -1, -1], "max": [0.3, 9, 9]}}}]})");
  EXPECT_EQ(s.integrator.kind, IntegratorKind::BackwardEuler);
  ASSERT_EQ(s.clamps.size(), 1u);
}

TEST(SceneReject, ImplicitSolver) {
  EXPECT_TRUE(rejected(R"({"time": {"solver": {"tolerance": 1e-6}}})",
                       {"time.solver", "only the implicit integrators"}));
  EXPECT_TRUE(rejected(R"({"time": {"integrator": "newmark", "solver": {"tolerance": 0}}})",
                       {"time.solver.tolerance = 0", "[1e-14, 1)"}));
  EXPECT_TRUE(rejected(R"({"time": {"integrator": "newmark", "solver": {"tolerance": 2}}})",
                       {"time.solver.tolerance = 2"}));
  EXPECT_TRUE(
      rejected(R"({"time": {"integrator": "backward_euler", "solver": {"max_iterations": 0}}})",
               {"time.solver.max_iterations = 0", "[1, 100000]"}));
  EXPECT_TRUE(rejected(R"({"time": {"integrator": "newmark", "solver": {"method": "gmres"}}})",
                       {"time.solver.method = \"gmres\"", "\"auto\", \"cg\", \"bicgstab\""}));
  EXPECT_TRUE(
      rejected(R"({"time": {"integrator": "newmark", "solver": {"restart": 3}}})", {"restart"}));
  EXPECT_TRUE(
      rejected(R"({"time": {"integrator": "newmark", "solver": {"preconditioner": "ilu"}}})",
               {"time.solver.preconditioner = \"ilu\"",
                "\"block_jacobi\", \"incomplete_cholesky\", \"cholesky\", \"multigrid\""}));
}

TEST(SceneParse, SiUnitsAreAccepted) {
  const Scene s = parse_patched(R"({"material": {"youngs_modulus": 3e4, "poisson_ratio": 0.45,
                                                 "relaxation_time": 0.001, "density": 1060},
                                    "body": {"spacing": 0.002},
                                    "probes": [{"name": "c", "position": [0.009, 0.009, 0.009]}],
                                    "gravity": [0, 0, -9.81], "time": {"dt": 1e-5}})");
  EXPECT_EQ(s.model.material.density, 1060.0);
  EXPECT_EQ(s.model.material.youngs_modulus, 3e4);
}

// --- Rejected fields: each names the key path and the offending value. ---

TEST(SceneReject, YoungsModulus) {
  EXPECT_TRUE(
      rejected(R"({"material": {"youngs_modulus": 0}})", {"material.youngs_modulus = 0", "> 0"}));
  EXPECT_TRUE(
      rejected(R"({"material": {"youngs_modulus": -2.5}})", {"material.youngs_modulus = -2.5"}));
}

TEST(SceneReject, PoissonRatio) {
  EXPECT_TRUE(rejected(R"({"material": {"poisson_ratio": 0.5}})",
                       {"scene: material.poisson_ratio = 0.5: Poisson's ratio must be < 0.5"}));
  EXPECT_TRUE(
      rejected(R"({"material": {"poisson_ratio": 0.7}})", {"material.poisson_ratio = 0.7"}));
  EXPECT_TRUE(
      rejected(R"({"material": {"poisson_ratio": -1}})", {"material.poisson_ratio = -1", "> -1"}));
  EXPECT_TRUE(
      rejected(R"({"material": {"poisson_ratio": -1.5}})", {"material.poisson_ratio = -1.5"}));
}

TEST(SceneReject, RelaxationTime) {
  EXPECT_TRUE(rejected(R"({"material": {"relaxation_time": -0.1}})",
                       {"material.relaxation_time = -0.1", ">= 0"}));
}

TEST(SceneReject, Density) {
  EXPECT_TRUE(rejected(R"({"material": {"density": 0}})", {"material.density = 0", "> 0"}));
  EXPECT_TRUE(rejected(R"({"material": {"density": -1000}})", {"material.density = -1000"}));
}

TEST(SceneReject, ParticleCounts) {
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, -3, 9]}})", {"body.particles[1] = -3"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, 9, 0]}})", {"body.particles[2] = 0"}));
  EXPECT_TRUE(
      rejected(R"({"body": {"particles": [9.5, 9, 9]}})", {"body.particles[0] = 9.5", "integer"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, 9]}})",
                       {"body.particles = [9,9]", "3 positive integers"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, "9", 9]}})", {"body.particles[1] = \"9\""}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, 9, 3000000000]}})",
                       {"body.particles[2] = 3000000000"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": [2000, 2000, 2000]}})",
                       {"body.particles", "index range"}));
}

TEST(SceneReject, ExtentNotAWholeNumberOfSpacings) {
  EXPECT_TRUE(rejected(R"({"body": {"particles": null, "extent": [2.25, 2.3, 2.25]}})",
                       {"body.extent[1] = 2.3", "whole number of spacings", "9.2"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": null, "extent": [2.25, 2.25, 0.1]}})",
                       {"body.extent[2] = 0.1"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": null, "extent": [2.25, -2.25, 2.25]}})",
                       {"body.extent[1] = -2.25", "> 0"}));
}

TEST(SceneReject, ParticlesXorExtent) {
  EXPECT_TRUE(rejected(R"({"body": {"extent": [2.25, 2.25, 2.25]}})",
                       {"body = ", "exactly one of \"particles\" and \"extent\""}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": null}})", {"body = ", "exactly one"}));
}

TEST(SceneReject, Spacing) {
  EXPECT_TRUE(rejected(R"({"body": {"spacing": 0}})", {"body.spacing = 0", "> 0"}));
  EXPECT_TRUE(rejected(R"({"body": {"spacing": -0.25}})", {"body.spacing = -0.25"}));
  EXPECT_TRUE(rejected(R"({"body": {"particles": null, "extent": [1, 1, 1], "spacing": -1}})",
                       {"body.spacing = -1", "> 0"}));
  EXPECT_TRUE(
      rejected(R"({"body": {"spacing": null}})", {"body", "missing required key \"spacing\""}));
  EXPECT_TRUE(rejected(R"({"body": {"spacing": [0.25]}})", {"body.spacing = [0.25]", "number"}));
}

TEST(SceneReject, SmoothingRatio) {
  EXPECT_TRUE(rejected(R"({"kernel": {"smoothing_ratio": 0.3}})",
                       {"scene: kernel.smoothing_ratio = 0.3", "[0.6, 3]"}));
  EXPECT_TRUE(rejected(R"({"kernel": {"smoothing_ratio": 10}})", {"kernel.smoothing_ratio = 10"}));
}

TEST(SceneReject, EnumStrings) {
  EXPECT_TRUE(rejected(R"({"boundaries": {"+x": {"type": "clamped"}}})",
                       {"scene: boundaries.+x.type = \"clamped\": expected one of \"fixed\", "
                        "\"stress_free\""}));
  EXPECT_TRUE(
      rejected(R"({"operator": "plain"})", {"operator = \"plain\"", "\"corrected\", \"thesis\""}));
  EXPECT_TRUE(rejected(R"({"stress_free_rule": "mirror"})",
                       {"stress_free_rule = \"mirror\"", "\"traction_free\", \"copy\""}));
  EXPECT_TRUE(rejected(R"({"time": {"integrator": "verlet"}})",
                       {"time.integrator = \"verlet\"",
                        "\"beeman\", \"euler_cromer\", \"backward_euler\", \"newmark\""}));
  EXPECT_TRUE(rejected(R"({"time": {"startup": "none"}})",
                       {"time.startup = \"none\"", "\"euler_cromer\", \"extrapolated\""}));
  EXPECT_TRUE(rejected(R"({"operator": 1})", {"operator = 1", "expected one of"}));
}

TEST(SceneReject, UnknownKeys) {
  EXPECT_TRUE(rejected(R"({"materail": {}})",
                       {"scene: unknown key \"materail\" at top level", "\"material\""}));
  EXPECT_TRUE(rejected(R"({"material": {"youngs": 1}})",
                       {"unknown key \"youngs\" in material", "\"youngs_modulus\""}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"x+": {"type": "fixed"}}})",
                       {"unknown key \"x+\" in boundaries"}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"-x": {"displacement": {"gradiant": []}}}})",
                       {"unknown key \"gradiant\" in boundaries.-x.displacement"}));
  EXPECT_TRUE(rejected(R"({"time": {"dt": 0.01, "end": 10}})", {"unknown key \"end\" in time"}));
  EXPECT_TRUE(rejected(R"({"probes": [{"name": "a", "position": [1, 1, 1], "radius": 1}]})",
                       {"unknown key \"radius\" in probes[0]"}));
  EXPECT_TRUE(rejected(R"({"kernel": {"h": 1}})", {"unknown key \"h\" in kernel"}));
  EXPECT_TRUE(rejected(R"({"output": {"every": 1}})", {"unknown key \"every\" in output"}));
  EXPECT_TRUE(
      rejected(R"({"initial": {"velocity": [0, 0, 0]}})", {"unknown key \"velocity\" in initial"}));
}

TEST(SceneReject, DuplicateKeys) {
  EXPECT_TRUE(
      rejected_text(R"({"time": {"dt": 0.01, "dt": 0.02}})", {"duplicate key \"dt\" in time"}));
  EXPECT_TRUE(rejected_text(R"({"probes": [{"name": "a"}, {"name": "b", "name": "c"}]})",
                            {"duplicate key \"name\" in probes[1]"}));
  EXPECT_TRUE(
      rejected_text(R"({"name": "a", "name": "b"})", {"duplicate key \"name\" at top level"}));
}

TEST(SceneReject, WrongTypes) {
  EXPECT_TRUE(
      rejected(R"({"time": {"dt": "0.01"}})", {"scene: time.dt = \"0.01\": expected a number"}));
  EXPECT_TRUE(rejected(R"({"material": {"density": true}})",
                       {"material.density = true", "expected a number"}));
  EXPECT_TRUE(
      rejected(R"({"material": [0.7, 0.3]})", {"material = [0.7,0.3]", "expected an object"}));
  EXPECT_TRUE(rejected(R"({"name": 7})", {"name = 7", "expected a string"}));
  EXPECT_TRUE(rejected(R"({"description": ["a"]})", {"description = [\"a\"]", "string"}));
  EXPECT_TRUE(rejected(R"({"gravity": [0, 0]})", {"gravity = [0,0]", "3 numbers"}));
  EXPECT_TRUE(rejected(R"({"gravity": [0, 0, "down"]})", {"gravity[2] = \"down\""}));
  EXPECT_TRUE(rejected(R"({"body": {"origin": {"x": 0}}})", {"body.origin = {\"x\":0}"}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"-x": {"displacement": 0.1}}})",
                       {"boundaries.-x.displacement = 0.1", "expected an array of 3 numbers or"}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"-x": {"displacement": {"gradient": [[0.1, 0, 0],
                             [0, 0, 0]]}}}})",
                       {"boundaries.-x.displacement.gradient = [[0.1,0,0],[0,0,0]]", "3x3"}));
  EXPECT_TRUE(rejected(R"({"initial": {"displacement": {"gradient": [[0.1, 0, 0],
                             [0, 0, null], [0, 0, 0]]}}})",
                       {"initial.displacement.gradient[1][2] = null", "expected a number"}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"+x": {"displacement": {"offset": [1, 2]}}}})",
                       {"boundaries.+x.displacement.offset = [1,2]"}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"+y": "fixed"}})",
                       {"boundaries.+y = \"fixed\"", "expected an object"}));
  EXPECT_TRUE(rejected(R"({"time": {"steps": 10.5}})", {"time.steps = 10.5", "integer"}));
  EXPECT_TRUE(
      rejected(R"({"output": {"interval": "10"}})", {"output.interval = \"10\"", "integer"}));
  EXPECT_TRUE(rejected(R"({"probes": {"name": "a"}})", {"probes = {\"name\":\"a\"}", "array"}));
  EXPECT_TRUE(rejected_text("[1, 2]", {"top level = [1,2]", "expected an object"}));
}

TEST(SceneReject, DisplacementOnStressFreeFace) {
  EXPECT_TRUE(rejected(R"({"boundaries": {"-y": {"displacement": [0, 0, 1]}}})",
                       {"boundaries.-y.displacement = [0,0,1]", "only a face of type \"fixed\""}));
  EXPECT_TRUE(rejected(R"({"boundaries": {"-x": {"type": "stress_free"}}})",
                       {"boundaries.-x.displacement = {\"gradient\"", "fixed"}));
}

TEST(SceneReject, TimeStep) {
  EXPECT_TRUE(rejected(R"({"time": {"dt": 0}})", {"time.dt = 0", "> 0"}));
  EXPECT_TRUE(rejected(R"({"time": {"dt": -0.01}})", {"time.dt = -0.01", "> 0"}));
}

TEST(SceneReject, NegativeStepsAndInterval) {
  EXPECT_TRUE(rejected(R"({"time": {"steps": -1}})", {"time.steps = -1", ">= 0"}));
  EXPECT_TRUE(rejected(R"({"output": {"interval": -5}})", {"output.interval = -5", ">= 0"}));
}

TEST(SceneReject, ProbeOutsideTheBody) {
  EXPECT_TRUE(rejected(R"({"probes": [{"name": "c", "position": [1, 1, 1]},
                                      {"name": "out", "position": [1.125, 1.125, 2.5]}]})",
                       {"probes[1].position = [1.125,1.125,2.5]", "outside the body",
                        "[0, 2.25] x [0, 2.25] x [0, 2.25]"}));
  EXPECT_TRUE(rejected(R"({"body": {"origin": [10, 0, 0]}})",
                       {"probes[0].position = [1.125,1.125,1.125]", "outside the body"}));
}

TEST(SceneReject, ProbeNames) {
  EXPECT_TRUE(rejected(R"({"probes": [{"name": "a", "position": [1, 1, 1]},
                                      {"name": "a", "position": [2, 2, 2]}]})",
                       {"probes[1].name = \"a\"", "duplicate probe name", "probes[0]"}));
  EXPECT_TRUE(rejected(R"({"probes": [{"name": "", "position": [1, 1, 1]}]})",
                       {"probes[0].name = \"\"", "empty"}));
  EXPECT_TRUE(rejected(R"({"probes": [{"position": [1, 1, 1]}]})",
                       {"probes[0]", "missing required key \"name\""}));
  EXPECT_TRUE(rejected(R"({"probes": [{"name": "a"}]})",
                       {"probes[0]", "missing required key \"position\""}));
}

TEST(SceneReject, MalformedJson) {
  EXPECT_TRUE(rejected_text("{\"name\": \"a\",\n \"time\": {\"dt\": 0.01,}}",
                            {"malformed JSON", "line 2"}));
  EXPECT_TRUE(rejected_text("", {"malformed JSON"}));
  EXPECT_TRUE(rejected_text(R"({"time": {"dt": 1e999}})", {"malformed JSON", "1e999"}));
  EXPECT_TRUE(rejected_text(R"({"gravity": [0, 0, NaN]})", {"malformed JSON"}));
}

TEST(SceneLoad, ErrorsNameTheFile) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "scene_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "bad.json";
  {
    std::ofstream out(file);
    out << R"({"material": {"poisson_ratio": 0.5}})";
  }
  try {
    load_scene(file);
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(
                  "scene " + file.string() + ": material.poisson_ratio = 0.5: Poisson's ratio", 0),
              0u)
        << e.what();
  }
  const std::filesystem::path missing = dir / "no_such_scene.json";
  try {
    load_scene(missing);
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("scene " + missing.string() + ": cannot open"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(load_scene(dir), SceneError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

// A sheet one particle thick has no gradient across it without stress-free ghosts.
TEST(SceneReject, VariationalSheetOneParticleThick) {
  EXPECT_TRUE(rejected(R"({"body": {"particles": [9, 9, 1], "spacing": 0.25}})",
                       {"body.particles[2] = 1", "variational", "corrected"}));
  EXPECT_TRUE(rejected(R"({"operator": "variational",
                           "body": {"particles": [9, 9, 1], "spacing": 0.25}})",
                       {"body.particles[2] = 1"}));
}

}  // namespace
}  // namespace sphcut

// --- The cutting section ("cutting"): a scripted scalpel. ---

namespace sphcut {
namespace {

// A blade sweeping x = 1 along y through the base scene's cube; patches add to it.
json with_blade(const char* patch = "{}") {
  json j = base_json();
  j.merge_patch(json::parse(R"({"cutting": {"blade": {"length": 3},
      "path": [{"time": 0, "tip": [1, -1, -0.5], "edge": [0, 0, 1]},
               {"time": 1, "tip": [1, 3.5, -0.5], "edge": [0, 0, 1]}]}})"));
  j.merge_patch(json::parse(patch));
  return j;
}

// with_blade(patch) must fail with a message holding every needle.
::testing::AssertionResult cut_rejected(const char* patch,
                                        std::initializer_list<std::string> needles) {
  return rejected_text(with_blade(patch).dump(), needles);
}

// The same with cutting.path replaced by `path` (merge patches replace arrays whole).
::testing::AssertionResult path_rejected(const char* path,
                                         std::initializer_list<std::string> needles) {
  json j = with_blade();
  j["cutting"]["path"] = json::parse(path);
  return rejected_text(j.dump(), needles);
}

TEST(SceneCutting, AbsentMeansNoCut) {
  EXPECT_FALSE(parse_patched("{}").cutting.has_value());
  EXPECT_FALSE(parse_scene("{}").cutting.has_value());
}

TEST(SceneCutting, Defaults) {
  const Scene s = parse_scene(with_blade().dump());
  ASSERT_TRUE(s.cutting.has_value());
  const CuttingSettings d;
  EXPECT_EQ(s.cutting->settings.method, CutMethod::Split);
  EXPECT_EQ(s.cutting->settings.method, d.method);
  EXPECT_EQ(s.cutting->settings.positions, CutPositions::Reference);
  EXPECT_EQ(s.cutting->settings.positions, d.positions);
  EXPECT_EQ(s.cutting->settings.blade.length, 3.0);
  ASSERT_EQ(s.cutting->path.keyframes.size(), 2u);
  // The rest of the scene is that of the base.
  expect_thesis_scene(s);
}

TEST(SceneCutting, EveryFieldRoundTrips) {
  json j = with_blade(R"({"cutting": {"method": "convert", "positions": "current",
                                      "blade": {"length": 2.5}}})");
  j["cutting"]["path"] = json::parse(R"([
      {"time": -0.5, "tip": [0.25, -1, 3], "edge": [0, 0, 2]},
      {"time": 0, "tip": [1.5, 0.5, 2.75], "edge": [3, 4, 0]},
      {"time": 2.25, "tip": [2, 3, -1.5], "edge": [1e-200, 0, 0]},
      {"time": 7.0, "tip": [2, 3, -1.5], "edge": [1e300, -1e300, 0]}])");
  const Scene s = parse_scene(j.dump());
  ASSERT_TRUE(s.cutting.has_value());
  const SceneCutting& c = *s.cutting;
  EXPECT_EQ(c.settings.method, CutMethod::Convert);
  EXPECT_EQ(c.settings.positions, CutPositions::Current);
  EXPECT_EQ(c.settings.blade.length, 2.5);
  ASSERT_EQ(c.path.keyframes.size(), 4u);
  const std::vector<ScalpelKeyframe>& k = c.path.keyframes;
  EXPECT_EQ(k[0].time, -0.5);
  EXPECT_EQ(k[1].time, 0.0);
  EXPECT_EQ(k[2].time, 2.25);
  EXPECT_EQ(k[3].time, 7.0);
  EXPECT_EQ(k[0].tip, Vec3(0.25, -1, 3));
  EXPECT_EQ(k[1].tip, Vec3(1.5, 0.5, 2.75));
  EXPECT_EQ(k[2].tip, Vec3(2, 3, -1.5));
  EXPECT_EQ(k[3].tip, Vec3(2, 3, -1.5));
  // Edges are normalised, without under- or overflow for tiny and huge ones.
  EXPECT_EQ(k[0].edge, Vec3::UnitZ());
  EXPECT_LT((k[1].edge - Vec3(0.6, 0.8, 0)).norm(), 1e-15);
  EXPECT_EQ(k[2].edge, Vec3::UnitX());
  EXPECT_LT((k[3].edge - Vec3(1, -1, 0).normalized()).norm(), 1e-15);
  for (const ScalpelKeyframe& key : k) EXPECT_NEAR(key.edge.norm(), 1.0, 1e-15);
  // What the core makes of it: a valid path, clamped outside its keyframes.
  EXPECT_NO_THROW(validate(c.path, c.settings.blade));
  EXPECT_EQ(pose_at(c.path, -10).tip, k[0].tip);
  EXPECT_EQ(pose_at(c.path, 100).tip, k[3].tip);

  const Scene split = parse_scene(
      with_blade(R"({"cutting": {"method": "split", "positions": "reference"}})").dump());
  EXPECT_EQ(split.cutting->settings.method, CutMethod::Split);
  EXPECT_EQ(split.cutting->settings.positions, CutPositions::Reference);
}

TEST(SceneCutting, StrongFormOperatorsNeedTheCopyRule) {
  // The base scene names "traction_free" explicitly; without it the default is named.
  EXPECT_TRUE(cut_rejected(R"({"operator": "corrected"})",
                           {"scene: operator = \"corrected\": a scene with \"cutting\" cannot",
                            "stress_free_rule \"traction_free\": its ghost rules reach across the "
                            "cut; use operator \"variational\" or stress_free_rule \"copy\""}));
  EXPECT_TRUE(cut_rejected(R"({"operator": "thesis", "stress_free_rule": null})",
                           {"operator = \"thesis\"", "\"traction_free\" (the default)"}));
  const Scene copy =
      parse_scene(with_blade(R"({"operator": "corrected", "stress_free_rule": "copy"})").dump());
  EXPECT_EQ(copy.model.operator_kind, OperatorKind::Corrected);
  EXPECT_NO_THROW(parse_scene(with_blade(R"({"operator": "thesis", "stress_free_rule": "copy",
                                             "cutting": {"method": "convert"}})")
                                  .dump()));
  EXPECT_NO_THROW(parse_scene(with_blade(R"({"operator": "variational"})").dump()));
  // Uncut, the strong-form operators keep their traction-free ghosts.
  EXPECT_NO_THROW(parse_patched(R"({"operator": "corrected"})"));
  EXPECT_TRUE(cut_rejected(R"({"operator": "corrected", "cutting": {"method": "convert"}})",
                           {"operator = \"corrected\"", "\"copy\""}));
}

TEST(SceneCutting, UnknownAndMissingKeys) {
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"speed": 1}})", {"unknown key \"speed\" in cutting",
                                                            "\"method\", \"positions\", "
                                                            "\"blade\", \"path\""}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": {"width": 0.1}}})",
                           {"unknown key \"width\" in cutting.blade", "\"length\""}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1], "roll": 2}])",
                            {"unknown key \"roll\" in cutting.path[1]"}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": null}})",
                           {"scene: cutting: missing required key \"blade\""}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"path": null}})",
                           {"scene: cutting: missing required key \"path\""}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": {"length": null}}})",
                           {"scene: cutting.blade: missing required key \"length\""}));
  for (const char* key : {"time", "tip", "edge"}) {
    json j = with_blade();
    j["cutting"]["path"][1].erase(key);
    EXPECT_TRUE(rejected_text(
        j.dump(), {"cutting.path[1]: missing required key \"" + std::string(key) + "\""}));
  }
  EXPECT_TRUE(rejected_text(R"({"cutting": {"blade": {"length": 1}, "blade": {"length": 2}}})",
                            {"duplicate key \"blade\" in cutting"}));
  EXPECT_TRUE(rejected_text(R"({"cutting": {"path": [{"time": 0, "time": 1}]}})",
                            {"duplicate key \"time\" in cutting.path[0]"}));
}

TEST(SceneCutting, WrongTypesAndChoices) {
  EXPECT_TRUE(cut_rejected(R"({"cutting": true})", {"cutting = true", "expected an object"}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"method": "slice"}})",
                           {"scene: cutting.method = \"slice\": expected one of \"split\", "
                            "\"convert\""}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"positions": "initial"}})",
                           {"cutting.positions = \"initial\": expected one of \"reference\", "
                            "\"current\""}));
  EXPECT_TRUE(
      cut_rejected(R"({"cutting": {"blade": 3}})", {"cutting.blade = 3", "expected an object"}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": {"length": "3"}}})",
                           {"cutting.blade.length = \"3\": expected a number"}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"path": {"time": 0}}})",
                           {"cutting.path = {\"time\":0}", "expected an array of keyframes"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]}, 5])",
                            {"cutting.path[1] = 5", "expected an object"}));
  EXPECT_TRUE(path_rejected(R"([{"time": "0", "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1]}])",
                            {"cutting.path[0].time = \"0\": expected a number"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, "z"], "edge": [0, 0, 1]}])",
                            {"scene: cutting.path[1].tip[2] = \"z\": expected a number"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1]}])",
                            {"cutting.path[0].tip = [0,0]", "3 numbers"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, null, 1]}])",
                            {"cutting.path[1].edge[1] = null", "expected a number"}));
  EXPECT_TRUE(rejected_text(R"({"cutting": {"blade": {"length": 1e999}}})", {"malformed JSON"}));
}

TEST(SceneCutting, BladeLength) {
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": {"length": 0}}})",
                           {"scene: cutting.blade.length = 0: ", "> 0"}));
  EXPECT_TRUE(cut_rejected(R"({"cutting": {"blade": {"length": -2.5}}})",
                           {"scene: cutting.blade.length = -2.5: ", "> 0"}));
}

TEST(SceneCutting, KeyframeCount) {
  EXPECT_TRUE(path_rejected("[]", {"scene: cutting.path = []: needs at least 2 keyframes, has 0"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]}])",
                            {"cutting.path = [{", "needs at least 2 keyframes, has 1",
                             "two keyframes with the same tip and edge"}));
  // A resting blade: two keyframes with the same pose.
  json j = with_blade();
  j["cutting"]["path"][1]["tip"] = j["cutting"]["path"][0]["tip"];
  EXPECT_NO_THROW(parse_scene(j.dump()));
}

TEST(SceneCutting, EdgeDirection) {
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 0]}])",
                            {"scene: cutting.path[1].edge = [0,0,0]: edge direction must be "
                             "non-zero"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, -0.0, 0]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1]}])",
                            {"cutting.path[0].edge = [0,-0.0,0]", "non-zero"}));
  // Successive edges opposite: the core refuses it; the value is the file's, not the
  // normalised one the core saw.
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, -2]}])",
                            {"scene: cutting.path[1].edge = [0,0,-2]: edge is opposite to the "
                             "previous keyframe's",
                             "insert a keyframe in between"}));
}

TEST(SceneCutting, KeyframeTimesMustIncrease) {
  EXPECT_TRUE(path_rejected(R"([{"time": 0, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1]},
                                {"time": 0.5, "tip": [0, 2, 0], "edge": [0, 0, 1]}])",
                            {"scene: cutting.path[2].time = 0.5: keyframe times must increase"}));
  EXPECT_TRUE(path_rejected(R"([{"time": 1, "tip": [0, 0, 0], "edge": [0, 0, 1]},
                                {"time": 1, "tip": [0, 1, 0], "edge": [0, 0, 1]}])",
                            {"cutting.path[1].time = 1: keyframe times must increase"}));
}

TEST(SceneCutting, ErrorsNameTheFile) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "cut_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "bad_cut.json";
  std::ofstream(file) << with_blade(R"({"cutting": {"blade": {"length": 0}}})").dump();
  try {
    load_scene(file);
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(
        std::string(e.what()).rfind("scene " + file.string() + ": cutting.blade.length = 0", 0), 0u)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneParse, SurfaceSettings) {
  json j = base_json();
  j["surface"] =
      json::parse(R"({"formats": ["ply", "vtp", "obj"], "field": "volume_fraction", "kernel": "m5",
      "support_ratio": 2, "iso": 0.7, "resolution": 64, "face_offset": false,
      "update": {"every": 3, "mode": "near_iso", "move_tolerance": 0.01, "iso_band": 0.1,
                 "full_every": 5}})");
  const Scene s = parse_scene(j.dump());
  ASSERT_TRUE(s.surface);
  const SurfaceSettings& m = *s.surface;
  EXPECT_EQ(m.formats,
            (std::vector<MeshFormat>{MeshFormat::Ply, MeshFormat::Vtp, MeshFormat::Obj}));
  EXPECT_EQ(m.field, SurfaceField::VolumeFraction);
  EXPECT_EQ(m.density.kernel, DisplayKernelKind::M5);
  EXPECT_EQ(m.density.support_ratio, 2);
  EXPECT_EQ(m.density.iso, 0.7);
  EXPECT_EQ(m.density.resolution, 64);
  EXPECT_FALSE(m.face_offset);
  EXPECT_EQ(m.update_every, 3);
  EXPECT_EQ(m.density.mode, DensityUpdateMode::NearIso);
  EXPECT_EQ(m.density.move_tolerance, 0.01);
  EXPECT_EQ(m.density.iso_band, 0.1);
  EXPECT_EQ(m.density.full_every, 5);
  // An empty object takes every default; no key, no surface.
  j["surface"] = json::object();
  const Scene d = parse_scene(j.dump());
  ASSERT_TRUE(d.surface);
  EXPECT_EQ(d.surface->formats, std::vector<MeshFormat>{MeshFormat::Vtp});
  EXPECT_EQ(d.surface->density.resolution, 20);
  EXPECT_TRUE(d.surface->face_offset);
  EXPECT_EQ(d.surface->field, SurfaceField::Density);
  j.erase("surface");
  EXPECT_FALSE(parse_scene(j.dump()).surface);
}

TEST(SceneReject, SurfaceSettings) {
  EXPECT_TRUE(
      rejected(R"({"surface": {"resolution": 0}})", {"scene: surface.resolution = 0", "[1, 512]"}));
  EXPECT_TRUE(rejected(R"({"surface": {"formats": []}})", {"surface.formats = []"}));
  EXPECT_TRUE(rejected(R"({"surface": {"formats": ["stl"]}})",
                       {"surface.formats[0] = \"stl\"", "\"vtp\", \"obj\", \"ply\""}));
  EXPECT_TRUE(rejected(R"({"surface": {"formats": ["vtp", "vtp"]}})",
                       {"surface.formats[1] = \"vtp\"", "listed twice"}));
  EXPECT_TRUE(rejected(R"({"surface": {"kernel": "gauss"}})", {"surface.kernel = \"gauss\""}));
  EXPECT_TRUE(rejected(R"({"surface": {"field": "mass"}})",
                       {"surface.field = \"mass\"", "\"volume_fraction\""}));
  EXPECT_TRUE(rejected(R"({"surface": {"support_ratio": -1}})", {"surface.support_ratio = -1"}));
  EXPECT_TRUE(rejected(R"({"surface": {"support_ratio": 15}})",
                       {"surface.support_ratio = 15", "at most 4"}));
  EXPECT_TRUE(rejected(R"({"surface": {"iso": 0}})", {"surface.iso = 0"}));
  EXPECT_TRUE(rejected(R"({"surface": {"iso": 5}})", {"surface", "5"}));
  EXPECT_TRUE(
      rejected(R"({"surface": {"face_offset": 1}})", {"surface.face_offset = 1", "true or false"}));
  EXPECT_TRUE(rejected(R"({"surface": {"update": {"every": -2}}})", {"surface.update.every = -2"}));
  EXPECT_TRUE(rejected(R"({"surface": {"update": {"mode": "lazy"}}})",
                       {"surface.update.mode = \"lazy\"", "\"moved_particles\""}));
  EXPECT_TRUE(rejected(R"({"surface": {"update": {"iso_band": -0.1}}})",
                       {"surface.update.iso_band = -0.1"}));
  EXPECT_TRUE(rejected(R"({"surface": {"update": {"move_tolerance": -1}}})",
                       {"surface.update.move_tolerance = -1"}));
  EXPECT_TRUE(
      rejected(R"({"surface": {"update": {"full_every": 0}}})", {"surface.update.full_every = 0"}));
  EXPECT_TRUE(rejected(R"({"surface": {"colour": "red"}})", {"unknown key \"colour\" in surface"}));
}

// --- Mesh bodies and clamps (docs/shapes.md) ---

const char* mesh_scene = R"({
  "body": {"mesh": "meshes/liver.obj", "spacing": 0.012, "scale": 1.0,
           "rotate_degrees": [0, 0, 90], "translate": [1, 2, 3]},
  "material": {"youngs_modulus": 3000, "poisson_ratio": 0.45, "density": 1000},
  "clamps": [
    {"name": "bed", "region": {"half_space": {"point": [0, 0, 2.99], "normal": [0, 0, 1]}}},
    {"region": {"sphere": {"centre": [1, 2, 3], "radius": 0.02}},
     "motion": {"rigid": {"pivot": [1, 2, 3], "keyframes": [
        {"time": 0}, {"time": 1, "translate": [0, 0, 0.01], "rotate_degrees": [0, 0, 10]}]}}},
    {"name": "box", "region": {"box": {"min": [0, 0, 0], "max": [2, 2, 2.97]}},
     "motion": {"affine": [{"time": 0, "displacement": [0, 0, 0]},
                           {"time": 2, "displacement": {"gradient": [[0.1, 0, 0], [0, 0, 0], [0, 0, 0]]}}]}}
  ]
})";

TEST(SceneParse, MeshBodyIsSampledRelativeToTheSceneDirectoryAndPlaced) {
  const Scene s = parse_scene(mesh_scene, scenes_dir);
  ASSERT_TRUE(s.body_mesh.has_value());
  EXPECT_EQ(s.body_mesh->file, scenes_dir / "meshes/liver.obj");
  EXPECT_FALSE(s.model.body.inside.empty());
  // Turned 90 degrees about z: the organ's 17 cm length now lies along y.
  EXPECT_GT(s.model.body.extent().y(), s.model.body.extent().x());
  EXPECT_NEAR(s.model.body.origin.x() + 0.5 * s.model.body.extent().x(), 1.0, 0.05);
  ASSERT_EQ(s.clamps.size(), 3u);
  EXPECT_EQ(s.clamps[0].name, "bed");
  EXPECT_EQ(s.clamps[1].name, "clamp1");
  EXPECT_EQ(s.clamps[1].motion.kind, MotionKind::Rigid);
  EXPECT_NEAR(s.clamps[1].motion.rigid[1].rotation_vector.z(), 10 * 3.14159265358979 / 180, 1e-12);
  EXPECT_EQ(s.clamps[2].motion.affine.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<BoxRegion>(s.clamps[2].region));
}

TEST(SceneReject, MeshBodiesAndClamps) {
  auto rejected_here = [](const std::string& text, const std::string& needle) {
    try {
      parse_scene(text, scenes_dir);
    } catch (const SceneError& e) {
      return std::string(e.what()).find(needle) != std::string::npos
                 ? ::testing::AssertionSuccess()
                 : ::testing::AssertionFailure() << e.what();
    }
    return ::testing::AssertionFailure() << "accepted";
  };
  EXPECT_TRUE(rejected_here(R"({"body": {"mesh": "meshes/none.stl", "spacing": 0.01}})",
                            "body.mesh = \"meshes/none.stl\": no such mesh file"));
  EXPECT_TRUE(rejected_here(R"({"body": {"mesh": "meshes/liver.obj", "spacing": 0.01,
                                         "particles": [2, 2, 2]}})",
                            "a body with \"mesh\" takes no \"particles\""));
  EXPECT_TRUE(rejected_here(R"({"body": {"particles": [2, 2, 2], "spacing": 1, "scale": 2}})",
                            "\"scale\" places a mesh"));
  EXPECT_TRUE(rejected_here(R"({"body": {"mesh": "meshes/liver.obj", "spacing": 0.01},
                                "boundaries": {"-z": {"type": "fixed"}}})",
                            "boundaries.-z: a shaped (mesh) body has no box faces"));
  EXPECT_TRUE(
      rejected_here(R"({"clamps": [{"region": {"sphere": {"centre": [0, 0, 0], "radius": -1}}}]})",
                    "clamps[0].region"));
  EXPECT_TRUE(rejected_here(R"({"clamps": [{"region": {"box": {"min": [0, 0, 0], "max": [1, 1, 1]},
                                                       "sphere": {"centre": [0, 0, 0], "radius": 1}}}]})",
                            "give exactly one of"));
  EXPECT_TRUE(rejected_here(
      R"({"clamps": [{"region": {"half_space": {"point": [0, 0, 0], "normal": [0, 0, 1]}},
                                  "motion": {"affine": [{"time": 1, "displacement": [0, 0, 0]},
                                                        {"time": 0, "displacement": [0, 0, 0]}]}}]})",
      "keyframe 1 time does not increase"));
  EXPECT_TRUE(rejected_here(
      R"({"clamps": [{"name": "a", "region": {"half_space": {"point": [0, 0, 0], "normal": [0, 0, 1]}}},
                                           {"name": "a", "region": {"half_space": {"point": [0, 0, 0], "normal": [0, 0, 1]}}}]})",
      "a second clamp of this name"));
}

// "instruments" and "cutting.penetration" (docs/shapes.md#instruments).
TEST(SceneParse, InstrumentsAndPenetration) {
  const Scene s = parse_scene(R"({
    "body": {"particles": [4, 4, 4], "spacing": 0.1},
    "instruments": [
      {"name": "tip", "type": "probe", "sphere": {"centre": [0.2, 0.2, 0.5], "radius": 0.05},
       "path": [{"time": 0, "translate": [0, 0, 0]}, {"time": 1, "translate": [0, 0, -0.1]}]},
      {"type": "grasper", "capsule": {"a": [0, 0, 0], "b": [0.1, 0, 0], "radius": 0.02},
       "close_time": 0.5, "open_time": 2}
    ],
    "cutting": {"blade": {"length": 1},
                "path": [{"time": 0, "tip": [0, 0, 1], "edge": [0, 1, 0]},
                         {"time": 1, "tip": [0, 0, 0], "edge": [0, 1, 0]}],
                "penetration": {"cutting_direction": [0, 0, -1], "force_threshold": 0.5,
                                "max_angle_degrees": 20, "push_radius": 0.03}}
  })");
  ASSERT_EQ(s.instruments.size(), 2u);
  EXPECT_EQ(s.instruments[0].name, "tip");
  EXPECT_EQ(s.instruments[0].kind, InstrumentKind::Probe);
  EXPECT_EQ(s.instruments[0].shape.a, Vec3(0.2, 0.2, 0.5));
  EXPECT_EQ(s.instruments[0].shape.b, s.instruments[0].shape.a);
  EXPECT_EQ(s.instruments[0].shape.radius, 0.05);
  EXPECT_EQ(translation_at(s.instruments[0].path, 0.5), Vec3(0, 0, -0.05));
  EXPECT_EQ(s.instruments[1].name, "grasper1");  // the default name: type and index
  EXPECT_EQ(s.instruments[1].kind, InstrumentKind::Grasper);
  EXPECT_EQ(s.instruments[1].close_time, 0.5);
  EXPECT_EQ(s.instruments[1].open_time, 2.0);
  EXPECT_EQ(translation_at(s.instruments[1].path, 3), Vec3::Zero());  // no path: at rest
  ASSERT_TRUE(s.cutting && s.cutting->penetration);
  const PenetrationSettings& p = *s.cutting->penetration;
  EXPECT_EQ(p.cutting_direction, Vec3(0, 0, -1));
  EXPECT_EQ(p.force_threshold, 0.5);
  EXPECT_EQ(p.max_angle_degrees, 20);
  EXPECT_EQ(p.push_radius, 0.03);
}

TEST(SceneReject, InstrumentsAndPenetration) {
  const std::string body = R"("body": {"particles": [4, 4, 4], "spacing": 0.1}, )";
  auto instrument = [&](const std::string& json_item) {
    return "{" + body + R"("instruments": [)" + json_item + "]}";
  };
  const std::string ball = R"("sphere": {"centre": [0, 0, 0], "radius": 0.1})";
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "forceps", )" + ball + "}"),
                            {"instruments[0].type = \"forceps\""}));
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "probe"})"),
                            {"instruments[0]: give exactly one of \"sphere\""}));
  EXPECT_TRUE(rejected_text(
      instrument(R"({"type": "probe", "sphere": {"centre": [0, 0, 0], "radius": 0}})"),
      {"instruments[0].sphere.radius = 0: must be > 0"}));
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "probe", "close_time": 1, )" + ball + "}"),
                            {"instruments[0].close_time = 1: only a grasper closes"}));
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "grasper", )" + ball + "}"),
                            {"instruments[0]", "missing required key \"close_time\""}));
  EXPECT_TRUE(rejected_text(
      instrument(R"({"type": "grasper", "close_time": 2, "open_time": 1, )" + ball + "}"),
      {"instruments[0].open_time = 1: must be later than close_time = 2"}));
  EXPECT_TRUE(
      rejected_text(instrument(R"({"type": "probe", "path": [{"time": 1, "translate": [0, 0, 0]},
                                               {"time": 0, "translate": [0, 0, 0]}], )" +
                               ball + "}"),
                    {"instruments[0].path[1].time = 0: keyframe times must increase"}));
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "probe", "name": "a,b", )" + ball + "}"),
                            {"instruments[0].name = \"a,b\": must be non-empty, without commas"}));
  EXPECT_TRUE(rejected_text(instrument(R"({"type": "probe", "name": "a", )" + ball +
                                       R"(}, {"type": "probe", "name": "a", )" + ball + "}"),
                            {"instruments[1].name = \"a\": a second instrument of this name"}));
  EXPECT_TRUE(rejected_text(
      "{" + body +
          R"("time": {"integrator": "backward_euler"}, "instruments": [{"type": "probe", )" + ball +
          "}]}",
      {"time.integrator", "instruments and cutting.penetration need an explicit integrator"}));
  auto penetration = [&](const std::string& settings) {
    return "{" + body + R"("cutting": {"blade": {"length": 1},
                "path": [{"time": 0, "tip": [0, 0, 1], "edge": [0, 1, 0]},
                         {"time": 1, "tip": [0, 0, 0], "edge": [0, 1, 0]}],
                "penetration": )" +
           settings + "}}";
  };
  EXPECT_TRUE(rejected_text(penetration(R"({"cutting_direction": [0, 0, -1]})"),
                            {"cutting.penetration", "missing required key \"force_threshold\""}));
  EXPECT_TRUE(
      rejected_text(penetration(R"({"cutting_direction": [0, 0, -1], "force_threshold": -1})"),
                    {"cutting.penetration.force_threshold = -1: must be > 0"}));
  EXPECT_TRUE(
      rejected_text(penetration(R"({"cutting_direction": [0, 3, 0], "force_threshold": 1})"),
                    {"cutting.penetration.cutting_direction = [0,3,0]: is parallel to the edge of "
                     "cutting.path[0]"}));
  EXPECT_TRUE(rejected_text(
      penetration(
          R"({"cutting_direction": [0, 0, -1], "force_threshold": 1, "max_angle_degrees": 90})"),
      {"cutting.penetration.max_angle_degrees = 90: must lie in (0, 90)"}));
}

// --- material.model (docs/nonlinear.md) ---

TEST(SceneParse, MaterialModel) {
  EXPECT_EQ(parse_patched("{}").model.material.model, MaterialModel::Linear);  // the default
  EXPECT_EQ(parse_patched(R"({"operator": "variational", "material": {"model": "corotational"}})")
                .model.material.model,
            MaterialModel::Corotational);
  EXPECT_EQ(parse_patched(R"({"operator": "variational", "material": {"model": "neo_hookean"}})")
                .model.material.model,
            MaterialModel::NeoHookean);
  // With the implicit integrators too (docs/nonlinear.md "Implicit integration").
  EXPECT_EQ(parse_patched(R"({"operator": "variational", "material": {"model": "neo_hookean"},
                              "time": {"integrator": "newmark"}})")
                .integrator.kind,
            IntegratorKind::Newmark);
}

TEST(SceneReject, MaterialModel) {
  EXPECT_TRUE(
      rejected(R"({"material": {"model": "hyper"}})",
               {"material.model = \"hyper\"", "\"linear\", \"corotational\", \"neo_hookean\""}));
  EXPECT_TRUE(rejected(R"({"operator": "corrected", "material": {"model": "corotational"}})",
                       {"material.model = \"corotational\"", "operator \"variational\""}));
}

}  // namespace
}  // namespace sphcut
