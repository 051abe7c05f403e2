#pragma once
// The clamps of a run (private to src/driver): their particles, chosen once from the built
// model, the clamped step, and clamps.csv, the force the tissue exerts on each clamp per
// step. A scene without clamps steps exactly as before (step()).
#include <string>
#include <vector>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

class ClampRun {
 public:
  ClampRun(const Scene& scene, const Model& model);
  bool active() const { return !clamps_.empty(); }
  const std::vector<Clamp>& clamps() const { return clamps_; }
  // Sets the clamped particles to their motion at the state's time.
  void start(const Model& model, State& state) const;
  // `instruments`: the particles the instruments hold this step, clamps too (InstrumentRun);
  // `instruments_changed`: whether they differ from the last step's.
  void step(const Model& model, State& state, Real dt, const IntegratorSettings& settings,
            const std::vector<Clamp>& instruments = {}, bool instruments_changed = false);
  // Appends the row of the current step to the CSV (after a step: the reactions of its
  // force evaluation; at the start: zero, no force evaluated yet).
  void record(const Model& model, const State& state);
  const std::string& csv() const { return csv_; }
  // A resumed run continues the CSV as its checkpoint stored it.
  void restore_csv(std::string csv) { csv_ = std::move(csv); }

 private:
  std::vector<Clamp> clamps_;
  ClampWorkspace workspace_;
  std::vector<Clamp> all_;  // clamps_ and the instruments' of the step
  std::string csv_;
};

}  // namespace sphcut
