#pragma once
// A LiveSimulation on its own std::thread, as the viewer runs it: it steps at its own
// rate, takes scalpel poses and parameter changes from a thread-safe queue (applied
// between two steps, in the order pushed, and recorded), and publishes what a renderer
// draws as immutable frames. Neither side waits for the other: push() and latest() hold a
// mutex only to move a queue entry or a pointer, and a frame is never changed once
// published.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "sphcut/cutting/cut_surface.hpp"
#include "sphcut/driver/live_simulation.hpp"
#include "sphcut/surface/organ_surface.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

// What the renderer draws: a copy of the simulation at one step.
struct SimulationFrame {
  std::int64_t step = 0;
  Real time = 0;
  std::vector<Vec3> positions;     // (particles) xi + d (ghosts: their displayed value)
  std::vector<ParticleKind> kind;  // (particles)
  std::vector<Real> speed;         // (particles) |u|, 0 for ghosts
  // (particles) outward unit normals of the surface particles, from the particles alone
  // (surface/surfel_normals.hpp): what the surfel splats face; zero inside and for ghosts
  std::vector<Vec3> normals;
  TriangleMesh surface;            // the organ surface (empty when none was asked for)
  std::vector<CutSurface> cuts;    // cut surfaces so far
  std::optional<BladePose> blade;  // the blade's last pose, if it has one
  bool blade_in_body = false;
  Index material = 0, ghost = 0, hybrid = 0;
  Real steps_per_second = 0;  // physics rate over the last second of running
  Real surface_ms = 0;        // the surface update of this frame
  bool paused = false;
  bool at_end = false;  // reached SimulationThreadOptions::end_step
  std::string message;  // why it stopped (a blow-up, a refused event); empty otherwise
  Material material_parameters;
  Vec3 gravity = Vec3::Zero();
  Real dt = 0;
  CutMethod method = CutMethod::Split;
};

class LiveSimulation;

// The frame of a simulation now; `surface`, if given, is updated to it.
SimulationFrame frame_of(const LiveSimulation& simulation, OrganSurface* surface);

struct SimulationThreadOptions {
  // Simulated time per wall-clock second; 0: as fast as possible.
  Real speed = 1;
  // The thread pauses when the simulation reaches this step; -1: never.
  std::int64_t end_step = -1;
  // Events to play back (a replay's), applied at their steps before any queued event.
  std::vector<ReplayEvent> playback;
  // The organ surface computed for each published frame; none: no surface.
  std::optional<SurfaceSettings> surface;
  // Steps between published frames while running (a paused thread publishes after each
  // change); the thread also publishes at least every 1/60 s of wall time.
  std::int64_t publish_every = 1;
  bool start_paused = false;
};

class SimulationThread {
 public:
  SimulationThread(std::unique_ptr<LiveSimulation> simulation, SimulationThreadOptions options);
  ~SimulationThread();  // stops the thread
  SimulationThread(const SimulationThread&) = delete;
  SimulationThread& operator=(const SimulationThread&) = delete;

  // Thread-safe, never waits for a step: the event is applied before the next step.
  void push(const ReplayEvent& event);
  void set_paused(bool paused);
  // One step while paused.
  void single_step();
  // Changes the organ surface from the next frame on (none: no surface), computed for
  // every `every`-th frame (the frames between show the last one).
  void set_surface(std::optional<SurfaceSettings> settings, std::int64_t every = 1);
  // The newest frame (never null after construction).
  std::shared_ptr<const SimulationFrame> latest() const;
  // Waits until the simulation reaches `step` or stops or pauses with nothing to do.
  // Returns the newest frame.
  std::shared_ptr<const SimulationFrame> wait_for_step(std::int64_t step);
  // Stops the thread and hands back the simulation (its recording, its state).
  std::unique_ptr<LiveSimulation> stop();
  // How many of the playback events have been applied (final once stopped).
  std::size_t playback_applied() const { return next_playback_; }
  // Input that arrived but was not played before stop(): events pushed and single steps
  // asked for. A caller that restarts the simulation hands it to the next thread.
  std::deque<ReplayEvent> pending_events() const;
  std::int64_t pending_single_steps() const;

 private:
  void run();
  void publish(Real steps_per_second);

  std::unique_ptr<LiveSimulation> simulation_;
  SimulationThreadOptions options_;
  std::optional<OrganSurface> surface_;
  std::size_t next_playback_ = 0;
  std::int64_t surface_every_ = 1;
  std::int64_t published_count_ = 0;
  std::shared_ptr<const SimulationFrame> last_surface_;  // the last frame with a new surface

  mutable std::mutex mutex_;  // guards the members below
  std::condition_variable wake_;
  std::condition_variable published_;
  std::deque<ReplayEvent> queue_;
  bool paused_ = false;
  std::int64_t single_steps_ = 0;
  bool stopping_ = false;
  bool stopped_ = false;
  std::shared_ptr<const SimulationFrame> latest_;
  std::string message_;
  std::optional<std::optional<SurfaceSettings>> surface_request_;
  std::int64_t surface_every_request_ = 1;

  std::thread thread_;
};

}  // namespace sphcut
