#include "sphcut/driver/live_simulation.hpp"

#include <sstream>
#include <stdexcept>

#include "sphcut/core/diagnostics.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/checkpoint.hpp"

namespace sphcut {
namespace {

// The model built from `spec` with the edits (cuts) of `model` applied.
Model rebuilt(const Model& model, const ModelSpec& spec, Index built_rules) {
  const ModelEdits edits = model_edits_of(model, built_rules);
  Model m = build_model(spec);
  apply_model_edits(m, edits, "the model before the parameter change", false);
  return m;
}

bool set_parameter(const ReplayEvent& e, Model& model, State& state, CuttingSession& scalpel,
                   LiveControls& controls) {
  ModelSpec spec = model.spec;
  const Real x = e.value.x();
  switch (e.parameter) {
    case ReplayParameter::YoungsModulus:
      spec.material.youngs_modulus = x;
      break;
    case ReplayParameter::PoissonRatio:
      spec.material.poisson_ratio = x;
      break;
    case ReplayParameter::RelaxationTime:
      spec.material.relaxation_time = x;
      break;
    case ReplayParameter::Density:
      spec.material.density = x;
      break;
    case ReplayParameter::Gravity:
      spec.gravity = e.value;
      break;
    case ReplayParameter::Dt:
      if (!(x > 0)) {
        std::ostringstream m;
        m << "time.dt = " << x << ": must be > 0";
        throw std::invalid_argument(m.str());
      }
      controls.dt = x;
      mark_topology_change(state);
      return false;
    case ReplayParameter::CutMethod: {
      CuttingSettings settings = scalpel.settings();
      settings.method = e.method;
      const CuttingProgress progress = scalpel.progress();
      scalpel = CuttingSession(model, settings);
      scalpel.restore(progress);
      return false;
    }
  }
  validate(spec);  // names the field
  model = rebuilt(model, spec, controls.built_rules);
  mark_topology_change(state);
  return true;
}

}  // namespace

bool apply_replay_event(const ReplayEvent& event, Model& model, State& state,
                        CuttingSession& scalpel, LiveControls& controls) {
  switch (event.kind) {
    case ReplayEventKind::Pose:
      return scalpel.move_to(model, state, event.pose);
    case ReplayEventKind::Finish:
      return scalpel.finish(model, state);
    case ReplayEventKind::Set:
      return set_parameter(event, model, state, scalpel, controls);
  }
  return false;
}

LiveSimulation::LiveSimulation(const Scene& scene, std::string scene_text,
                               const CuttingSettings& scalpel, bool force)
    : scene_(scene),
      scene_text_(std::move(scene_text)),
      model_(build_model(scene.model)),
      state_(initial_state(model_, scene)),
      scalpel_(model_, scalpel),
      initial_scalpel_(scalpel) {
  controls_.dt = scene.dt;
  controls_.built_rules = model_.rules.size();
  if (force) return;
  const StabilityEstimate stability = estimate_stability(model_);
  const Real limit = stability.dt_limit(scene.integrator.kind);
  if (scene.dt > limit) {
    std::ostringstream m;
    m.precision(6);
    m << "time.dt = " << scene.dt << " is above the largest stable explicit step " << limit
      << " for this model; lower dt (or relaxation_time)";
    throw RunError(m.str());
  }
}

bool LiveSimulation::apply(ReplayEvent event) {
  event.step = state_.step;
  const bool changed = apply_replay_event(event, model_, state_, scalpel_, controls_);
  events_.push_back(event);
  if (event.kind == ReplayEventKind::Pose) last_pose_ = event.pose;
  return changed;
}

bool LiveSimulation::step() {
  if (diverged_) return false;
  sphcut::step(model_, state_, controls_.dt, scene_.integrator);
  diverged_ = first_non_finite(model_, state_);
  return !diverged_;
}

Replay LiveSimulation::recording() const {
  Replay r;
  r.scene_text = scene_text_;
  r.scene = scene_;
  r.scalpel = initial_scalpel_;
  r.steps = state_.step;
  r.events = events_;
  return r;
}

}  // namespace sphcut
