#pragma once
// A scalpel cutting a body while it is simulated (thesis 3.3.1 and 3.4): each sample of
// the blade's pose (from a scripted path or the viewer) is tested against the body's
// current geometry; while the blade is inside, the cut surfaces it sweeps split the
// particles (or the particles under it are converted) and the state is told of the
// change in topology, so that the integrator restarts with Euler-Cromer.
#include <vector>

#include "sphcut/cutting/convert.hpp"
#include "sphcut/cutting/cut_surface.hpp"
#include "sphcut/cutting/scalpel.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {

struct Model;
struct State;

enum class CutMethod : std::uint8_t {
  Split,    // hybrid particles along the swept cut surfaces (thesis 3.3), the default
  Convert,  // material under the blade becomes stress-free ghosts (thesis 3.2)
};

enum class CutPositions : std::uint8_t {
  Reference,  // sides decided on the particles' initial positions xi (thesis choice)
  Current,    // on their current positions x = xi + d
};

struct CuttingSettings {
  CutMethod method = CutMethod::Split;
  CutPositions positions = CutPositions::Reference;
  Blade blade{1.0};
};

// Throws std::invalid_argument naming the field (blade.length).
void validate(const CuttingSettings& settings);

struct CutStatistics {
  Index surfaces = 0;         // cut surfaces applied
  Index pairs_severed = 0;    // neighbour pairs the cuts separated
  Index edge_links = 0;       // of them, added by the edge pass
  Index rows_recompiled = 0;  // operator rows recompiled, summed over the edits
  Index converted = 0;        // particles converted to ghosts
  Real volume_lost = 0;       // their volume
  Real seconds = 0;           // wall time spent in cutting (contact tests included)
};

// What a session has done so far and continues from (checkpoints): its surface
// generator, the surfaces issued and the statistics.
struct CuttingProgress {
  CutSurfaceGenerator::Progress generator;
  std::vector<CutSurface> surfaces;
  CutStatistics statistics;
};

class CuttingSession {
 public:
  CuttingSession(const Model& model, const CuttingSettings& settings);

  // The set-up a first cut needs, done now so that it falls in no frame: the room cuts
  // write into, written once (the operator's blocks and classes, reserve_cut_room; the
  // rules, prepare_edits), and the recompile's scratch, warmed by compiling the rows a cut
  // of the blade's length through the middle of the body recompiles. At 46^3 it takes about 60 ms
  // the first time in a process (mostly fresh pages) and 17 ms after; it changes no result.
  // move_to does it on its first call when it was not done.
  void prepare(Model& model);

  // The blade's next pose. Cuts what it passed since the last pose, if it is in the body,
  // and then marks the state's topology change. Returns whether the model changed.
  // `corner`: the pose is a corner of the path (CutSurfaceGenerator::corner).
  bool move_to(Model& model, State& state, const BladePose& pose, bool corner = false);
  // The end of the blade's motion: completes a cut the blade has not left yet.
  bool finish(Model& model, State& state);

  const std::vector<CutSurface>& surfaces() const { return surfaces_; }
  const CutStatistics& statistics() const { return statistics_; }
  const CuttingSettings& settings() const { return settings_; }
  bool blade_in_body() const { return generator_.cutting(); }

  CuttingProgress progress() const { return {generator_.progress(), surfaces_, statistics_}; }
  // Continues a session of the same settings on the model its progress was taken from
  // (restored with it): the next move_to cuts as the original session's would.
  void restore(const CuttingProgress& progress);

 private:
  bool apply(Model& model, State& state, const CutSurface& surface);

  CuttingSettings settings_;
  CutSurfaceGenerator generator_;
  std::vector<CutSurface> surfaces_;
  CutStatistics statistics_;
  bool room_reserved_ = false;  // reserve_cut_room done (compiled_operator.hpp)
};

// Current positions xi + d of every particle: its own d for particles with state, the
// displayed (rule) value for ghosts.
std::vector<Vec3> current_positions(const Model& model, const State& state);

}  // namespace sphcut
