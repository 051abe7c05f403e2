#include "viewer_session.hpp"

#include <Eigen/Geometry>
#include <algorithm>

#include "viewer.hpp"

namespace sphcut::viewer {

ViewerSession::ViewerSession(Replay replay, bool is_replay, const SessionOptions& options)
    : replay_(std::move(replay)), is_replay_(is_replay), options_(options) {
  paused_ = options.paused;
  start();
}

SimulationThreadOptions ViewerSession::thread_options(std::vector<ReplayEvent> playback) const {
  SimulationThreadOptions o;
  o.speed = options_.speed;
  o.playback = std::move(playback);
  o.end_step = is_replay_ || options_.exit_at_end ? replay_.steps : -1;
  o.surface = surface_settings_;
  o.start_paused = paused_;
  return o;
}

void ViewerSession::start() {
  auto sim = std::make_unique<LiveSimulation>(replay_, options_.force);
  surface_settings_ = replay_.scene.surface.value_or(SurfaceSettings{});
  surface_every_ = 1;
  playback_ = replay_.events;
  thread_.reset();
  thread_ = std::make_unique<SimulationThread>(std::move(sim), thread_options(playback_));
  frame_ = thread_->latest();
  // The blade waits beside the body, edge up, until the user moves it.
  const BoxBody& body = replay_.scene.model.body;
  pose_.tip = body.origin +
              Vec3(0.5 * body.extent().x(), -0.25 * body.extent().y(), -0.15 * body.extent().z());
  pose_.edge = Vec3::UnitZ();
  user_moved_blade_ = false;
  blade_pending_ = false;
}

std::shared_ptr<const SimulationFrame> ViewerSession::refresh() {
  frame_ = thread_->latest();
  return frame_;
}

void ViewerSession::toggle_pause() {
  paused_ = !paused_;
  thread_->set_paused(paused_);
}

void ViewerSession::single_step() { thread_->single_step(); }

void ViewerSession::reset() {
  start();
  status_ = "reset to the initial state";
}

std::filesystem::path ViewerSession::record_path() const {
  return options_.record.empty() ? std::filesystem::path("session.replay.json") : options_.record;
}

void ViewerSession::save_replay() {
  // Stops the thread for a moment: the recording is the simulation's own.
  std::unique_ptr<LiveSimulation> sim = thread_->stop();
  // What the thread had not played yet goes to the next one.
  playback_.erase(playback_.begin(),
                  playback_.begin() + static_cast<std::ptrdiff_t>(thread_->playback_applied()));
  // So does input that arrived in the same frame as the save (keys N, blade moves).
  const std::deque<ReplayEvent> events = thread_->pending_events();
  const std::int64_t single_steps = thread_->pending_single_steps();
  const Replay r = sim->recording();
  try {
    write_replay(record_path(), r);
    status_ = "saved " + record_path().string() + " (" + std::to_string(r.events.size()) +
              " events, " + std::to_string(r.steps) + " steps)";
  } catch (const std::exception& e) {
    status_ = e.what();
  }
  restart_with(std::move(sim));
  for (const ReplayEvent& e : events) thread_->push(e);
  for (std::int64_t k = 0; k < single_steps; ++k) thread_->single_step();
}

void ViewerSession::restart_with(std::unique_ptr<LiveSimulation> sim) {
  thread_ = std::make_unique<SimulationThread>(std::move(sim), thread_options(playback_));
  if (surface_every_ != 1) thread_->set_surface(surface_settings_, surface_every_);
  frame_ = thread_->latest();
}

bool ViewerSession::load(const std::string& path) {
  try {
    bool is_replay = false;
    Replay r = load_source(path, is_replay);
    // Built before the old session is given up: a refused scene leaves it running.
    std::swap(replay_, r);
    std::swap(is_replay_, is_replay);
    try {
      start();
    } catch (...) {
      std::swap(replay_, r);
      std::swap(is_replay_, is_replay);
      throw;
    }
    status_ = "loaded " + path;
    return true;
  } catch (const std::exception& e) {
    status_ = e.what();
    return false;
  }
}

void ViewerSession::set_parameter(ReplayParameter parameter, Real value) {
  ReplayEvent e;
  e.kind = ReplayEventKind::Set;
  e.parameter = parameter;
  e.value = Vec3(value, 0, 0);
  push(e);
}

void ViewerSession::set_gravity(const Vec3& gravity) {
  ReplayEvent e;
  e.kind = ReplayEventKind::Set;
  e.parameter = ReplayParameter::Gravity;
  e.value = gravity;
  push(e);
}

void ViewerSession::set_method(CutMethod method) {
  ReplayEvent e;
  e.kind = ReplayEventKind::Set;
  e.parameter = ReplayParameter::CutMethod;
  e.method = method;
  push(e);
}

void ViewerSession::end_cut() {
  ReplayEvent e;
  e.kind = ReplayEventKind::Finish;
  push(e);
}

void ViewerSession::set_surface_mode(SurfaceMode mode, int every) {
  SurfaceSettings s = surface_settings_;
  s.density.mode = mode == SurfaceMode::ChangedOnly ? DensityUpdateMode::MovedParticles
                   : mode == SurfaceMode::IsoBand   ? DensityUpdateMode::NearIso
                                                    : DensityUpdateMode::Full;
  surface_settings_ = s;
  surface_every_ = mode == SurfaceMode::EveryK ? std::max(every, 1) : 1;
  thread_->set_surface(s, surface_every_);
}

void ViewerSession::move_blade(const BladePose& pose) {
  pose_ = pose;
  blade_pending_ = true;
}

void ViewerSession::push_blade(Real depth, const Vec3& forward) {
  move_blade({pose_.tip + depth * forward, pose_.edge});
}

void ViewerSession::turn_blade(Real angle, const Vec3& axis) {
  move_blade({pose_.tip, Eigen::AngleAxisd(angle, axis.normalized()) * pose_.edge});
}

void ViewerSession::send_blade() {
  if (!blade_pending_) return;
  blade_pending_ = false;
  ReplayEvent e;
  e.pose = {pose_.tip, pose_.edge.normalized()};
  pose_.edge = e.pose.edge;
  push(e);
  user_moved_blade_ = true;
}

std::unique_ptr<LiveSimulation> ViewerSession::stop() {
  frame_ = thread_->latest();
  return thread_->stop();
}

}  // namespace sphcut::viewer
