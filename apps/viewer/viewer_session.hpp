#pragma once
// What `sphcut view` does, without its window: the simulation on its thread, the blade the
// user holds, the display style and the actions of the panel and the keys. The viewer's
// panel and key handlers call these functions and nothing else, so that the tests drive
// the same actions without a display (tests/viewer/viewer_session_test.cpp). No GL in here.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "renderer.hpp"
#include "sphcut/driver/simulation_thread.hpp"
#include "sphcut/io/replay.hpp"

namespace sphcut::viewer {

struct SessionOptions {
  Real speed = 1;                // simulated time per second; 0: as fast as possible
  bool exit_at_end = false;      // a scene's steps end the simulation (a replay's always do)
  bool paused = false;           // start paused
  bool force = false;            // run an unstable dt
  std::filesystem::path record;  // the replay file Save replay writes; empty: the default
};

// The panel's surface modes (thesis 4.2): the density of every frame, of every k-th
// frame, of the moved particles only, or of the iso band only (surface/organ_surface.hpp).
enum class SurfaceMode : int { Full = 0, EveryK = 1, ChangedOnly = 2, IsoBand = 3 };

class ViewerSession {
 public:
  // Starts the simulation of `replay` (playing its events). Throws RunError for an
  // unstable dt unless forced.
  ViewerSession(Replay replay, bool is_replay, const SessionOptions& options);

  // The newest frame the simulation published (refreshed by refresh()).
  const SimulationFrame& frame() const { return *frame_; }
  std::shared_ptr<const SimulationFrame> refresh();
  const Replay& replay() const { return replay_; }
  // What the last action reported (a file saved, a value refused, ...).
  const std::string& status() const { return status_; }
  bool paused() const { return paused_; }

  // Panel: Pause / Run, Step, Reset, Save replay, Load.
  void toggle_pause();
  void single_step();
  void reset();  // the scene's initial state and a new recording, the blade beside the body
  void save_replay();
  // A scene or replay; returns whether it loaded (else only the status changes).
  bool load(const std::string& path);
  // Panel: material, gravity, dt, the cut method, End cut; each an event of the recording.
  void set_parameter(ReplayParameter parameter, Real value);
  void set_gravity(const Vec3& gravity);
  void set_method(CutMethod method);
  void end_cut();
  // Panel: the surface mode (`every` for SurfaceMode::EveryK).
  void set_surface_mode(SurfaceMode mode, int every = 5);

  // The blade the user holds (mouse and keys): its pose; moves of it, to a pose, in depth
  // along `forward` (W / S, right button + wheel), turned about `axis` (Q / E, Z / X);
  // send_blade() pushes the pose so reached to the simulation as one Pose event (the
  // viewer calls it once a frame, after the input of the frame).
  const BladePose& blade() const { return pose_; }
  bool user_moved_blade() const { return user_moved_blade_; }
  void move_blade(const BladePose& pose);
  void push_blade(Real depth, const Vec3& forward);
  void turn_blade(Real angle, const Vec3& axis);
  void send_blade();

  // Display (the panel's and the options'); screenshot and movie requests (P, M).
  RenderStyle style;
  bool movie = false;
  bool screenshot_requested = false;
  void set_status(std::string s) { status_ = std::move(s); }

  std::filesystem::path record_path() const;
  // Stops the simulation and hands it over (at exit: its recording and state).
  std::unique_ptr<LiveSimulation> stop();

 private:
  void start();
  void restart_with(std::unique_ptr<LiveSimulation> sim);
  SimulationThreadOptions thread_options(std::vector<ReplayEvent> playback) const;
  void push(const ReplayEvent& e) { thread_->push(e); }

  Replay replay_;
  bool is_replay_;
  SessionOptions options_;
  std::unique_ptr<SimulationThread> thread_;
  std::shared_ptr<const SimulationFrame> frame_;
  SurfaceSettings surface_settings_;
  int surface_every_ = 1;
  std::vector<ReplayEvent> playback_;  // the replay's events the thread has not played yet
  BladePose pose_;
  bool user_moved_blade_ = false;
  bool blade_pending_ = false;
  bool paused_ = false;
  std::string status_;
};

}  // namespace sphcut::viewer
