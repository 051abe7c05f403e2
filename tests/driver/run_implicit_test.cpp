// Runs with the implicit integrators (docs/implicit.md): the solver's report in probes.csv
// and summary.json, no explicit dt refusal, and checkpoints that resume bit-identically
// before, during and after a cut.
#include <gtest/gtest.h>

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
using test_support::fresh_directory;
using test_support::read_file;

// The default scene (thesis vertical cut, variational operator, organ surface) at 6^3
// particles of spacing 0.375 with dt = 0.05: the blade meets the body at step 3, leaves it
// at step 24 and its path ends at step 26. (This dt is within the explicit limit; the test
// is about the report and the checkpoints. Large steps: LargeStepIsNotRefused below and
// tests/core/implicit_integrator_test.cpp.)
std::string implicit_scene_text(const std::string& integrator,
                                const std::string& preconditioner = "block_jacobi") {
  nlohmann::json j = nlohmann::json::parse(default_scene_json());
  j["body"]["particles"] = {6, 6, 6};
  j["body"]["spacing"] = 0.375;
  j["time"]["integrator"] = integrator;
  j["time"]["dt"] = 0.05;
  j["time"]["steps"] = 40;
  j["time"]["solver"] = {{"tolerance", 1e-9}, {"preconditioner", preconditioner}};
  j["output"]["interval"] = 10;
  return j.dump(2) + "\n";
}

// With a factorisation preconditioner too: it is kept across the cut's steps and dropped at
// every checkpoint (restart_preconditioner), so a resumed run factors where the whole run
// does.
TEST(RunImplicit, ReportsTheSolverAndResumesBitIdenticallyThroughACut) {
  for (const std::string preconditioner :
       {"block_jacobi", "incomplete_cholesky", "cholesky", "multigrid"})
    for (const std::string integrator : {"backward_euler", "newmark"}) {
      SCOPED_TRACE(integrator + " " + preconditioner);
      const std::string text = implicit_scene_text(integrator, preconditioner);
      const Scene scene = parse_scene(text);
      RunOptions whole;
      whole.output_directory =
          fresh_directory("run_implicit_test", "whole_" + integrator + preconditioner);
      whole.checkpoint_every = 10;
      const RunSummary a = run_scene(scene, text, whole);
      ASSERT_EQ(a.status, RunStatus::Completed) << a.message;
      ASSERT_TRUE(a.solver);
      ASSERT_TRUE(a.cutting);
      EXPECT_GT(a.cutting->pairs_severed, 0);
      EXPECT_EQ(a.solver->solves, 40);
      EXPECT_EQ(a.solver->unconverged, 0);
      EXPECT_GT(a.solver->iterations_total, 40);
      EXPECT_LE(a.solver->residual_max, 1e-9);
      EXPECT_TRUE(a.solver->symmetric);  // the variational operator, cut or not
      EXPECT_EQ(a.solver->method, KrylovMethod::ConjugateGradient);

      const nlohmann::json summary =
          nlohmann::json::parse(read_file(whole.output_directory / "summary.json"));
      EXPECT_EQ(summary["integrator"], integrator);
      EXPECT_EQ(summary["solver"]["method"], "cg");
      EXPECT_EQ(summary["solver"]["preconditioner"], preconditioner);
      // Factored at the start and after each of the checkpoints at 10, 20, 30 (and more often
      // when a kept factor needed too many iterations after the cut's edits).
      if (preconditioner != "block_jacobi") {
        EXPECT_GE(summary["solver"]["factorisations"], 4);
      }
      EXPECT_EQ(summary["solver"]["tolerance"], 1e-9);
      EXPECT_EQ(summary["solver"]["iterations_total"], a.solver->iterations_total);
      const std::string csv = read_file(whole.output_directory / "probes.csv");
      EXPECT_NE(csv.find(",solver_iterations,solver_residual\n"), std::string::npos);
      EXPECT_NE(csv.find("\n0,0,"), std::string::npos);

      // Before the blade meets the body would be step 2, not a frame step (a stopped run
      // writes a frame at its last step, so its frame list differs from the whole run's);
      // 10 and 20 are during the cut, 30 after it.
      for (const std::int64_t stop : {10, 20, 30}) {
        SCOPED_TRACE(stop);
        RunOptions part = whole;
        part.output_directory = fresh_directory(
            "run_implicit_test", "part_" + integrator + preconditioner + std::to_string(stop));
        part.steps = stop;
        ASSERT_EQ(run_scene(scene, text, part).steps, stop);
        RunOptions rest;
        rest.output_directory = part.output_directory;
        rest.steps = 40;
        const RunSummary b = resume_run(part.output_directory / "checkpoint.bin", rest);
        ASSERT_EQ(b.status, RunStatus::Completed) << b.message;
        for (const char* f : {"probes.csv", "checkpoint.bin", "particles_000040.vtu"})
          EXPECT_TRUE(read_file(whole.output_directory / f) == read_file(part.output_directory / f))
              << f << " differs";
        const nlohmann::json sb =
            nlohmann::json::parse(read_file(part.output_directory / "summary.json"));
        for (const char* key : {"max_displacement", "kinetic_energy", "elastic_energy"})
          EXPECT_EQ(summary[key], sb[key]) << key;
        EXPECT_EQ(sb["solver"]["solves"], 40 - stop);
        const Checkpoint ca = read_checkpoint(whole.output_directory / "checkpoint.bin");
        const Checkpoint cb = read_checkpoint(part.output_directory / "checkpoint.bin");
        EXPECT_EQ(ca.scene_text, cb.scene_text);
        EXPECT_EQ(ca.total_steps, cb.total_steps);
        EXPECT_EQ(ca.checkpoint_every, cb.checkpoint_every);
        EXPECT_EQ(ca.probes_csv, cb.probes_csv);
        EXPECT_EQ(ca.frames.size(), cb.frames.size());
        EXPECT_EQ(ca.state.history, cb.state.history);
        EXPECT_EQ(ca.state.acceleration_valid, cb.state.acceleration_valid);
        EXPECT_EQ(ca.state.acceleration, cb.state.acceleration);
        EXPECT_EQ(ca.state.previous_acceleration, cb.state.previous_acceleration);
        EXPECT_EQ(ca.state.displacement, cb.state.displacement);
        EXPECT_EQ(ca.state.velocity, cb.state.velocity);
        EXPECT_EQ(ca.cutting->last_model_edit_step, cb.cutting->last_model_edit_step);
        EXPECT_EQ(ca.cutting->frames.size(), cb.cutting->frames.size());
        EXPECT_EQ(ca.cutting->path_finished, cb.cutting->path_finished);
      }
    }
}

// The explicit limit does not apply: dt = 100x Beeman's runs without --force.
TEST(RunImplicit, LargeStepIsNotRefused) {
  nlohmann::json j = nlohmann::json::parse(default_scene_json());
  j.erase("cutting");
  j.erase("surface");
  j["time"]["integrator"] = "backward_euler";
  j["time"]["dt"] = 5.0;  // the limit is 0.054
  j["time"]["steps"] = 10;
  const std::string text = j.dump();
  RunOptions o;
  o.output_directory = fresh_directory("run_implicit_test", "large_step");
  const RunSummary r = run_scene(parse_scene(text), text, o);
  ASSERT_EQ(r.status, RunStatus::Completed) << r.message;
  EXPECT_EQ(r.solver->unconverged, 0);
  EXPECT_LT(r.max_displacement, 2.25);  // bounded by the cube's size
}

}  // namespace
}  // namespace sphcut

namespace sphcut {
namespace {

// The explicit causes (dt limit, too little damping after a cut) do not apply.
TEST(RunImplicit, LikelyCauseNamesTheSolverOrAGrowingMode) {
  Scene scene = parse_scene(default_scene_json());
  scene.integrator.kind = IntegratorKind::Newmark;
  StabilityEstimate stability;
  stability.dt_beeman = 0.05;
  scene.dt = 0.1;
  const std::string cause = likely_blow_up_cause(scene, stability, 120);
  EXPECT_NE(cause.find("solves that did not converge"), std::string::npos) << cause;
  EXPECT_NE(cause.find("time.solver.max_iterations = 500"), std::string::npos) << cause;
  EXPECT_EQ(cause.find("damping after a cut"), std::string::npos) << cause;
  stability.growth_rate = 0.01;
  EXPECT_NE(likely_blow_up_cause(scene, stability, std::nullopt).find("growing boundary mode"),
            std::string::npos);
}

}  // namespace
}  // namespace sphcut
