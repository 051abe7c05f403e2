#pragma once
// The instruments of a run (private to src/driver): the scene's probes and graspers and a
// scalpel that pushes before it cuts (cutting.penetration), their contacts each step, and
// instruments.csv, the force the tissue exerts on each instrument per step
// (docs/shapes.md#instruments). A scene without them steps exactly as before.
#include <optional>
#include <string>
#include <vector>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/instruments/contact_grid.hpp"
#include "sphcut/instruments/instrument.hpp"
#include "sphcut/instruments/penetrating_scalpel.hpp"
#include "sphcut/io/checkpoint.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

class InstrumentRun {
 public:
  InstrumentRun(const Scene& scene, const Model& model);
  bool active() const { return !probes_.empty() || !graspers_.empty() || scalpel_.has_value(); }
  bool penetrating() const { return scalpel_.has_value(); }
  // Contacts for the step to t_next.
  void before_step(const Model& model, const State& state, Real t_next);
  // The particles the instruments hold for the step (one clamp each).
  const std::vector<Clamp>& held() const { return held_; }
  // Whether held() changed since the last step took it.
  bool changed() const { return changed_; }
  // Releases after the step; a pressing scalpel then decides whether it cuts (returns
  // whether the model changed).
  bool after_step(Model& model, State& state, CuttingSession* session);
  // Appends the rows of the current step (one per instrument).
  void record(const Model& model, const State& state);
  const std::string& csv() const { return csv_; }
  std::vector<InstrumentSummary> summary(const Model& model, const State& state) const;
  // What a checkpoint stores of them (csv left empty: the caller takes csv() as far as its
  // snapshot goes), and continuing from it (a run of the same scene): throws
  // CheckpointError when it does not fit the scene's instruments.
  CheckpointInstruments progress() const;
  void restore(const CheckpointInstruments& progress, const Model& model);

 private:
  std::vector<Vec3> forces(const Model& model, const State& state) const;
  void collect();

  std::vector<std::string> names_;  // probes, graspers, scalpel: the order of held_
  std::vector<BluntProbe> probes_;
  std::vector<Grasper> graspers_;
  std::optional<PenetratingScalpel> scalpel_;
  std::vector<Clamp> held_;
  ContactGrid grid_;  // the current positions, for the probes' and the scalpel's search
                      // (not checkpointed: a kept grid and a rebuilt one find the same)
  std::vector<Real> peak_;
  bool changed_ = true;
  std::string csv_;
};

}  // namespace sphcut
