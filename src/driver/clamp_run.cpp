#include "clamp_run.hpp"

#include <cstdio>

#include "sphcut/core/integrator.hpp"

namespace sphcut {

ClampRun::ClampRun(const Scene& scene, const Model& model) {
  for (const SceneClamp& c : scene.clamps) {
    Clamp clamp;
    clamp.name = c.name;
    clamp.particles = particles_in(c.region, model);
    clamp.motion = c.motion;
    clamps_.push_back(std::move(clamp));
  }
  if (clamps_.empty()) return;
  csv_ = "step,time";
  for (const Clamp& c : clamps_) csv_ += ',' + c.name + "_fx," + c.name + "_fy," + c.name + "_fz";
  csv_ += '\n';
}

void ClampRun::start(const Model& model, State& state) const {
  if (active()) apply_clamps(model, clamps_, state.time, state);
}

void ClampRun::step(const Model& model, State& state, Real dt, const IntegratorSettings& settings,
                    const std::vector<Clamp>& instruments, bool instruments_changed) {
  if (!instruments.empty()) {
    if (instruments_changed || all_.size() != clamps_.size() + instruments.size()) {
      all_ = clamps_;
      all_.insert(all_.end(), instruments.begin(), instruments.end());
      workspace_.valid = false;
    }
    step_with_clamps(model, all_, state, dt, settings, workspace_);
  } else if (active())
    step_with_clamps(model, clamps_, state, dt, settings, workspace_);
  else
    sphcut::step(model, state, dt, settings);
}

void ClampRun::record(const Model& model, const State& state) {
  if (!active()) return;
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%lld,%.17g", static_cast<long long>(state.step),
                state.time);
  csv_ += buffer;
  for (const Clamp& c : clamps_) {
    const Vec3 f = state.acceleration_valid ? clamp_reaction(model, c, state) : Vec3::Zero();
    std::snprintf(buffer, sizeof buffer, ",%.17g,%.17g,%.17g", f.x(), f.y(), f.z());
    csv_ += buffer;
  }
  csv_ += '\n';
}

}  // namespace sphcut
