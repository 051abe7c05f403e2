#pragma once
// What the replay-reader fuzz target checks for one input, shared with the seed replay
// (tests/io/replay_fuzz_corpus_test.cpp) so that both judge an input the same way:
//
// - parse_replay either returns a Replay or throws ReplayError; anything else escapes;
// - a parsed replay's events lie in [0, steps] by non-decreasing step, poses are finite
//   with a unit edge, values finite;
// - written (replay_json) and read again it is the same replay, bit for bit;
// - when the lattice is small, its first events and steps play (LiveSimulation): an event
//   the reader accepts is applied or refused with std::invalid_argument, never a crash.
//
// A broken invariant throws InvariantViolation.
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sphcut/core/body.hpp"
#include "sphcut/driver/live_simulation.hpp"
#include "sphcut/io/replay.hpp"

namespace sphcut::fuzz {

class ReplayInvariantViolation : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

enum class ReplayOutcome { Parsed, Refused };

inline void replay_require(bool ok, const std::string& what) {
  if (!ok) throw ReplayInvariantViolation("replay invariant broken: " + what);
}

inline bool same_bits(const Vec3& a, const Vec3& b) {
  return std::memcmp(a.data(), b.data(), sizeof(Vec3)) == 0;
}

inline ReplayOutcome check_replay_input(std::string_view text) {
  Replay r;
  try {
    r = parse_replay(text);
  } catch (const ReplayError&) {
    return ReplayOutcome::Refused;
  }
  replay_require(r.steps >= 0, "steps >= 0");
  replay_require(std::isfinite(r.scalpel.blade.length) && r.scalpel.blade.length > 0,
                 "blade length finite and > 0");
  std::int64_t previous = 0;
  for (const ReplayEvent& e : r.events) {
    replay_require(e.step >= previous && e.step <= r.steps, "event steps ordered in [0, steps]");
    previous = e.step;
    if (e.kind == ReplayEventKind::Pose) {
      replay_require(e.pose.tip.allFinite() && e.pose.edge.allFinite(), "finite pose");
      replay_require(std::abs(e.pose.edge.norm() - 1) < 1e-12, "unit edge");
    }
    if (e.kind == ReplayEventKind::Set) replay_require(e.value.allFinite(), "finite value");
  }
  const Replay back = parse_replay(replay_json(r));  // must not throw: it was written by us
  replay_require(back.steps == r.steps && back.events.size() == r.events.size() &&
                     back.scene_text == r.scene_text,
                 "written and read again: the same steps, events and scene");
  for (std::size_t i = 0; i < r.events.size(); ++i) {
    const ReplayEvent &a = r.events[i], &b = back.events[i];
    replay_require(a.step == b.step && a.kind == b.kind, "the same event kinds and steps");
    if (a.kind == ReplayEventKind::Pose)
      replay_require(same_bits(a.pose.tip, b.pose.tip) && same_bits(a.pose.edge, b.pose.edge),
                     "the same poses, bit for bit");
    if (a.kind == ReplayEventKind::Set)
      replay_require(a.parameter == b.parameter &&
                         (a.parameter == ReplayParameter::CutMethod ? a.method == b.method
                                                                    : same_bits(a.value, b.value)),
                     "the same parameter changes, bit for bit");
  }

  // Play the start of a small one: the events of its first 3 steps and 3 steps.
  const BoxBody& body = r.scene.model.body;
  const Index layers = ghost_layers_for(r.scene.model.smoothing_ratio);
  double lattice = 1;
  for (int a = 0; a < 3; ++a)
    lattice *= static_cast<double>(body.counts[static_cast<std::size_t>(a)]) + 2.0 * layers;
  if (lattice > 2000) return ReplayOutcome::Parsed;
  LiveSimulation sim(r, true);
  std::size_t next = 0;
  for (int n = 0; n <= 3 && n <= r.steps; ++n) {
    for (; next < r.events.size() && r.events[next].step <= n; ++next) {
      try {
        sim.apply(r.events[next]);
      } catch (const std::invalid_argument&) {
        // A parameter the core refuses (named in the message): the viewer shows it.
      }
    }
    if (n < 3 && n < r.steps) sim.step();
  }
  return ReplayOutcome::Parsed;
}

}  // namespace sphcut::fuzz
