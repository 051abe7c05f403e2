#pragma once
// A simulation advanced one step at a time and changed between steps by replay events
// (io/replay.hpp): what the viewer's simulation thread runs, and what `sphcut run
// --replay` does between its steps (apply_replay_event is the one place an event takes
// effect), so that a session and its replay give bit-identical particles. It records every
// event it applies, so that the session can be saved as a replay.
#include <cstdint>
#include <optional>
#include <string>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/io/replay.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

// What an event may change besides the model and the state.
struct LiveControls {
  Real dt = 0.01;
  Index built_rules = 0;  // source rules of the model as built (for rebuilds)
};

// Applies one event to a running simulation at its current step:
// - Pose: the scalpel moves there (cuts if it is in the body);
// - Finish: completes a cut the blade has not left;
// - Set: a material parameter or gravity rebuilds the model from its spec with the new
//   value and re-applies the cuts made so far (the source rules the cuts added are kept as
//   they were made); dt changes controls.dt; the cut method restarts the session with the
//   new method, keeping its progress. Every Set marks a topology change (the integrator
//   restarts with Euler-Cromer, as Beeman's history is that of the old operator or dt).
// Returns whether the model changed. Throws std::invalid_argument for a value the core
// refuses (naming the parameter).
bool apply_replay_event(const ReplayEvent& event, Model& model, State& state,
                        CuttingSession& scalpel, LiveControls& controls);

class LiveSimulation {
 public:
  // The scene's initial state, the scalpel's settings. Throws RunError (driver/run.hpp)
  // when the scene's dt is above its stable limit, unless `force`.
  LiveSimulation(const Scene& scene, std::string scene_text, const CuttingSettings& scalpel,
                 bool force = false);
  explicit LiveSimulation(const Replay& replay, bool force = false)
      : LiveSimulation(replay.scene, replay.scene_text, replay.scalpel, force) {}

  // Applies the event now (its step is set to the current one) and records it.
  bool apply(ReplayEvent event);
  // One time step; returns false (and takes none) once the state is not finite.
  bool step();

  const Scene& scene() const { return scene_; }
  const Model& model() const { return model_; }
  const State& state() const { return state_; }
  const CuttingSession& scalpel() const { return scalpel_; }
  Real dt() const { return controls_.dt; }
  // The pose of the last Pose event applied, if any.
  std::optional<BladePose> last_pose() const { return last_pose_; }
  // The first particle with a non-finite value after a step, if any (the run stopped).
  std::optional<Index> diverged_at() const { return diverged_; }
  // The session so far as a replay: its scene, scalpel, the events applied, steps taken.
  Replay recording() const;

 private:
  Scene scene_;
  std::string scene_text_;
  Model model_;
  State state_;
  CuttingSession scalpel_;
  CuttingSettings initial_scalpel_;
  LiveControls controls_;
  std::vector<ReplayEvent> events_;
  std::optional<Index> diverged_;
  std::optional<BladePose> last_pose_;
};

}  // namespace sphcut
