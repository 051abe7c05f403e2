#include "instrument_run.hpp"

#include <algorithm>
#include <cstdio>

namespace sphcut {

InstrumentRun::InstrumentRun(const Scene& scene, const Model& model) {
  for (const SceneInstrument& s : scene.instruments)
    if (s.kind == InstrumentKind::Probe) {
      probes_.emplace_back(s.shape, s.path);
      names_.push_back(s.name);
    }
  for (const SceneInstrument& s : scene.instruments)
    if (s.kind == InstrumentKind::Grasper) {
      graspers_.emplace_back(s.shape, s.path, s.close_time, s.open_time);
      names_.push_back(s.name);
    }
  if (scene.cutting && scene.cutting->penetration) {
    scalpel_.emplace(model, *scene.cutting->penetration, scene.cutting->path,
                     scene.cutting->settings.blade);
    names_.push_back("scalpel");
  }
  peak_.assign(names_.size(), 0);
  collect();
  if (active()) csv_ = "step,time,instrument,fx,fy,fz\n";
}

void InstrumentRun::collect() {
  held_.clear();
  for (const BluntProbe& p : probes_) held_.push_back(p.held());
  for (const Grasper& g : graspers_) held_.push_back(g.held());
  if (scalpel_) held_.push_back(scalpel_->held());
}

void InstrumentRun::before_step(const Model& model, const State& state, Real t_next) {
  bool changed = false;
  // One grid for every search of the step: the probes' and a pushing scalpel's.
  const bool search = !probes_.empty() || (scalpel_ && !scalpel_->cutting());
  // Kept from step to step while no particle moved half a spacing (the skin) from where it
  // was binned; rebuilt after a topology change.
  if (search) grid_.refresh(model, state, 0, 0.5 * model.lattice.body.spacing);
  for (BluntProbe& p : probes_) {
    p.update(model, state, t_next, grid_);
    changed = changed || p.changed();
  }
  for (Grasper& g : graspers_) {
    g.update(model, state, t_next);
    changed = changed || g.changed();
  }
  if (scalpel_) {
    scalpel_->before_step(model, state, t_next, &grid_);
    changed = changed || scalpel_->changed();
  }
  // The probes' offsets are part of the held clamps; they change only with the held sets.
  if (changed || changed_) collect();
  changed_ = changed_ || changed;
}

bool InstrumentRun::after_step(Model& model, State& state, CuttingSession* session) {
  changed_ = false;  // the step took held()
  bool changed = false;
  for (BluntProbe& p : probes_) {
    p.after_step(model, state);
    changed = changed || p.changed();
  }
  bool edited = false;
  if (scalpel_ && session) {
    edited = scalpel_->after_step(model, state, *session);
    changed = changed || scalpel_->changed();
  }
  if (changed) collect();
  changed_ = changed;
  const std::vector<Vec3> f = forces(model, state);
  for (std::size_t i = 0; i < f.size(); ++i) peak_[i] = std::max(peak_[i], f[i].norm());
  return edited;
}

std::vector<Vec3> InstrumentRun::forces(const Model& model, const State& state) const {
  std::vector<Vec3> f;
  for (const Clamp& c : held_)
    f.push_back(state.acceleration_valid ? clamp_reaction(model, c, state) : Vec3::Zero());
  return f;
}

void InstrumentRun::record(const Model& model, const State& state) {
  if (!active()) return;
  const std::vector<Vec3> f = forces(model, state);
  char buffer[128];
  for (std::size_t i = 0; i < f.size(); ++i) {
    std::snprintf(buffer, sizeof buffer, "%lld,%.17g,", static_cast<long long>(state.step),
                  state.time);
    csv_ += buffer;
    csv_ += names_[i];
    std::snprintf(buffer, sizeof buffer, ",%.17g,%.17g,%.17g\n", f[i].x(), f[i].y(), f[i].z());
    csv_ += buffer;
  }
}

std::vector<InstrumentSummary> InstrumentRun::summary(const Model& model,
                                                      const State& state) const {
  const std::vector<Vec3> f = forces(model, state);
  std::vector<InstrumentSummary> out;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const char* type = i < probes_.size()                      ? "probe"
                       : i < probes_.size() + graspers_.size() ? "grasper"
                                                               : "scalpel";
    out.push_back({names_[i], type, static_cast<Index>(held_[i].particles.size()), f[i], peak_[i]});
  }
  return out;
}

CheckpointInstruments InstrumentRun::progress() const {
  CheckpointInstruments c;
  for (const BluntProbe& p : probes_) c.probes.push_back(p.progress());
  for (const Grasper& g : graspers_) c.graspers.push_back(g.progress());
  if (scalpel_) c.scalpel = scalpel_->progress();
  c.peak = peak_;
  c.changed = changed_;
  return c;  // without csv: the driver cuts csv() to its snapshot's step
}

void InstrumentRun::restore(const CheckpointInstruments& c, const Model& model) {
  if (c.probes.size() != probes_.size() || c.graspers.size() != graspers_.size() ||
      c.scalpel.has_value() != scalpel_.has_value() || c.peak.size() != names_.size())
    throw CheckpointError("it stores " + std::to_string(c.probes.size()) + " probes, " +
                          std::to_string(c.graspers.size()) + " graspers and " +
                          (c.scalpel ? "a" : "no") + " pressing scalpel, its scene has " +
                          std::to_string(probes_.size()) + ", " + std::to_string(graspers_.size()) +
                          " and " + (scalpel_ ? "a" : "no") + " pressing scalpel");
  auto check = [&](const InstrumentProgress& p) {
    for (Index q : p.particles)
      if (q < 0 || q >= model.particle_count())
        throw CheckpointError("an instrument holds particle " + std::to_string(q) +
                              ", not one of the model's " + std::to_string(model.particle_count()));
  };
  for (const InstrumentProgress& p : c.probes) check(p);
  for (const InstrumentProgress& p : c.graspers) check(p);
  if (c.scalpel) check(c.scalpel->contact);
  try {
    for (std::size_t i = 0; i < probes_.size(); ++i) probes_[i].restore(c.probes[i]);
    for (std::size_t i = 0; i < graspers_.size(); ++i) graspers_[i].restore(c.graspers[i]);
    if (scalpel_) scalpel_->restore(*c.scalpel);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(std::string("its instruments do not fit the scene: ") + e.what());
  }
  peak_ = c.peak;
  changed_ = c.changed;
  csv_ = c.csv;
  collect();
}

}  // namespace sphcut
