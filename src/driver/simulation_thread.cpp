#include "sphcut/driver/simulation_thread.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/surface/surfel_normals.hpp"

namespace sphcut {
namespace {

using Clock = std::chrono::steady_clock;

Real seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<Real>(b - a).count();
}

}  // namespace

SimulationThread::SimulationThread(std::unique_ptr<LiveSimulation> simulation,
                                   SimulationThreadOptions options)
    : simulation_(std::move(simulation)), options_(std::move(options)) {
  if (!simulation_) throw std::invalid_argument("SimulationThread: no simulation");
  if (options_.publish_every < 1) options_.publish_every = 1;
  if (options_.surface)
    surface_.emplace(*options_.surface, simulation_->model().lattice.body.spacing);
  paused_ = options_.start_paused;
  publish(0);
  thread_ = std::thread([this] { run(); });
}

SimulationThread::~SimulationThread() { stop(); }

void SimulationThread::push(const ReplayEvent& event) {
  {
    const std::lock_guard lock(mutex_);
    queue_.push_back(event);
  }
  wake_.notify_one();
}

void SimulationThread::set_paused(bool paused) {
  {
    const std::lock_guard lock(mutex_);
    paused_ = paused;
  }
  wake_.notify_one();
}

void SimulationThread::single_step() {
  {
    const std::lock_guard lock(mutex_);
    ++single_steps_;
  }
  wake_.notify_one();
}

void SimulationThread::set_surface(std::optional<SurfaceSettings> settings, std::int64_t every) {
  {
    const std::lock_guard lock(mutex_);
    surface_request_ = std::move(settings);
    surface_every_request_ = std::max<std::int64_t>(every, 1);
  }
  wake_.notify_one();
}

std::shared_ptr<const SimulationFrame> SimulationThread::latest() const {
  const std::lock_guard lock(mutex_);
  return latest_;
}

std::shared_ptr<const SimulationFrame> SimulationThread::wait_for_step(std::int64_t step) {
  std::unique_lock lock(mutex_);
  published_.wait(lock, [&] {
    const SimulationFrame& f = *latest_;
    const bool idle = f.paused && queue_.empty() && single_steps_ == 0;
    return f.step >= step || f.at_end || !f.message.empty() || idle || stopped_;
  });
  return latest_;
}

std::unique_ptr<LiveSimulation> SimulationThread::stop() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  {
    const std::lock_guard lock(mutex_);
    stopped_ = true;
  }
  published_.notify_all();
  return std::move(simulation_);
}

std::deque<ReplayEvent> SimulationThread::pending_events() const {
  const std::lock_guard lock(mutex_);
  return queue_;
}

std::int64_t SimulationThread::pending_single_steps() const {
  const std::lock_guard lock(mutex_);
  return single_steps_;
}

SimulationFrame frame_of(const LiveSimulation& sim, OrganSurface* surface) {
  const Model& model = sim.model();
  const State& state = sim.state();
  SimulationFrame f;
  f.step = state.step;
  f.time = state.time;
  f.positions = current_positions(model, state);
  f.kind = model.kind;
  f.normals = surfel_normals(model, f.positions);
  f.speed.assign(model.kind.size(), 0);
  for (Index p = 0; p < model.particle_count(); ++p)
    if (has_state(model.kind[p])) f.speed[p] = state.velocity[p].norm();
  f.material = model.count(ParticleKind::Material);
  f.ghost = model.count(ParticleKind::Ghost);
  f.hybrid = model.count(ParticleKind::Hybrid);
  if (surface && !sim.diverged_at()) {
    surface->update(model, state);
    f.surface = surface->mesh();
    f.surface_ms = 1000 * surface->last_update().seconds;
  }
  f.cuts = sim.scalpel().surfaces();
  f.blade = sim.last_pose();
  f.blade_in_body = sim.scalpel().blade_in_body();
  f.material_parameters = model.spec.material;
  f.gravity = model.spec.gravity;
  f.dt = sim.dt();
  f.method = sim.scalpel().settings().method;
  return f;
}

// Called by the constructor (before the thread starts) and by the thread only.
void SimulationThread::publish(Real steps_per_second) {
  const LiveSimulation& sim = *simulation_;
  const State& state = sim.state();
  {
    const std::lock_guard lock(mutex_);
    surface_every_ = surface_every_request_;
    if (surface_request_) {
      last_surface_.reset();
      surface_.reset();
      if (*surface_request_) surface_.emplace(**surface_request_, sim.model().lattice.body.spacing);
      surface_request_.reset();
    }
  }
  const bool surface_due = surface_ && (published_count_++ % surface_every_ == 0 || !last_surface_);
  auto f = std::make_shared<SimulationFrame>(frame_of(sim, surface_due ? &*surface_ : nullptr));
  if (surface_ && !surface_due && last_surface_) {
    f->surface = last_surface_->surface;  // "every k": the last one computed
    f->surface_ms = 0;
  }
  f->steps_per_second = steps_per_second;
  f->at_end = options_.end_step >= 0 && state.step >= options_.end_step;
  {
    const std::lock_guard lock(mutex_);
    f->paused = paused_ && single_steps_ == 0;
    f->message = message_;
    if (sim.diverged_at() && f->message.empty())
      f->message = "the simulation blew up at step " + std::to_string(state.step) +
                   " (a non-finite value at particle " + std::to_string(*sim.diverged_at()) +
                   "); reset, or lower dt or raise the relaxation time";
    latest_ = f;
  }
  if (surface_due) last_surface_ = f;
  published_.notify_all();
}

void SimulationThread::run() {
  LiveSimulation& sim = *simulation_;
  const std::vector<ReplayEvent>& playback = options_.playback;
  auto pace_start = Clock::now();
  Real pace_time = sim.state().time;
  auto rate_start = Clock::now();
  std::int64_t rate_steps = 0;
  Real rate = 0;
  bool had_full_second = false;
  auto last_publish = Clock::now();
  std::int64_t unpublished = 0;
  bool dirty = false;  // changed since the last frame
  bool was_running = false;
  for (;;) {
    std::deque<ReplayEvent> events;
    bool paused = false, single = false;
    {
      std::unique_lock lock(mutex_);
      if (stopping_) break;
      events.swap(queue_);
      paused = paused_;
      single = single_steps_ > 0;
    }
    const std::int64_t now_step = sim.state().step;
    for (; next_playback_ < playback.size() && playback[next_playback_].step <= now_step;
         ++next_playback_) {
      sim.apply(playback[next_playback_]);
      dirty = true;
    }
    for (const ReplayEvent& e : events) {
      try {
        sim.apply(e);
      } catch (const std::invalid_argument& error) {
        const std::lock_guard lock(mutex_);
        message_ = std::string("refused: ") + error.what();
      }
      dirty = true;
    }
    const bool at_end = options_.end_step >= 0 && now_step >= options_.end_step;
    const bool can_step = !at_end && !sim.diverged_at() && (!paused || single);
    if (can_step) {
      if (!was_running) {  // pace from here, not from before a pause
        pace_start = Clock::now();
        pace_time = sim.state().time;
      }
      was_running = !single || !paused;
      sim.step();
      if (single) {
        const std::lock_guard lock(mutex_);
        if (single_steps_ > 0) --single_steps_;
      }
      ++rate_steps;
      ++unpublished;
      dirty = true;
      const auto now = Clock::now();
      // Steps per second over the last second (until one has passed: since the start).
      const Real span = seconds_between(rate_start, now);
      if (span > 0 && (span >= 1.0 || !had_full_second))
        rate = static_cast<Real>(rate_steps) / span;
      if (span >= 1.0) {
        rate_start = now;
        rate_steps = 0;
        had_full_second = true;
      }
      const bool due = unpublished >= options_.publish_every ||
                       seconds_between(last_publish, now) >= 1.0 / 60 || single ||
                       sim.diverged_at() ||
                       (options_.end_step >= 0 && sim.state().step >= options_.end_step);
      if (due) {
        publish(rate);
        last_publish = now;
        unpublished = 0;
        dirty = false;
      }
      if (options_.speed > 0) {
        const Real ahead = (sim.state().time - pace_time) / options_.speed;
        const auto target = pace_start + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<Real>(ahead));
        std::unique_lock lock(mutex_);
        wake_.wait_until(lock, target, [&] { return stopping_ || !queue_.empty(); });
      }
      continue;
    }
    was_running = false;
    if (dirty) {
      publish(0);
      last_publish = Clock::now();
      unpublished = 0;
      dirty = false;
    }
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] {
      return stopping_ || !queue_.empty() || single_steps_ > 0 || paused_ != paused;
    });
  }
}

}  // namespace sphcut
