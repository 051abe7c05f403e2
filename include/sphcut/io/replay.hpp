#pragma once
// Replay files (JSON, docs/viewer.md "Replay files"): a scene, the scalpel it is cut with,
// and what happened to it step by step (blade poses, the end of a cut, parameter changes),
// as the viewer records an interactive session. `sphcut run --replay FILE` and the viewer
// play one back through the same code (driver/live_simulation.hpp), so the particles end
// bit-identical.
//
//   {"format": "sphcut-replay", "version": 1,
//    "scene": { ...a scene, docs/scene-format.md... },
//    "scalpel": {"method": "split", "positions": "reference", "blade": {"length": 1.5}},
//    "steps": 300,
//    "events": [{"step": 12, "pose": {"tip": [..], "edge": [..]}},
//               {"step": 40, "finish": true},
//               {"step": 50, "set": "material.youngs_modulus", "value": 0.9}]}
//
// An event at step n is applied when the simulation is at step n (after its n-th time
// step, before the next one), in file order.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/io/scene.hpp"

namespace sphcut {

constexpr int replay_format_version = 1;

enum class ReplayEventKind : std::uint8_t {
  Pose,    // the blade moves to `pose` (CuttingSession::move_to)
  Finish,  // the blade's motion ends: completes a cut it has not left (CuttingSession::finish)
  Set,     // a parameter changes
};

// The parameters a session can change while it runs (scene keys).
enum class ReplayParameter : std::uint8_t {
  YoungsModulus,   // material.youngs_modulus
  PoissonRatio,    // material.poisson_ratio
  RelaxationTime,  // material.relaxation_time
  Density,         // material.density
  Gravity,         // gravity (a vector)
  Dt,              // time.dt
  CutMethod,       // cutting.method ("split" or "convert")
};

struct ReplayEvent {
  std::int64_t step = 0;
  ReplayEventKind kind = ReplayEventKind::Pose;
  BladePose pose;                                              // Pose; edge of unit length
  ReplayParameter parameter = ReplayParameter::YoungsModulus;  // Set
  Vec3 value = Vec3::Zero();            // Set: the scalar in value[0], or gravity's vector
  CutMethod method = CutMethod::Split;  // Set of CutMethod
};

struct Replay {
  std::string scene_text;  // the scene's JSON text (the "scene" object as written)
  Scene scene;             // parse_scene(scene_text)
  CuttingSettings scalpel;
  std::int64_t steps = 0;           // the session's length; events lie in [0, steps]
  std::vector<ReplayEvent> events;  // by non-decreasing step
};

// Thrown for a malformed replay; what() names the key path and the offending value, e.g.
// "replay: events[3].step = 2: steps must not decrease (the event before is at step 5)".
class ReplayError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The JSON name of a parameter ("material.youngs_modulus", ...).
std::string_view parameter_name(ReplayParameter parameter);

Replay parse_replay(std::string_view json_text);
// Errors name the file: "replay FILE: ...".
Replay load_replay(const std::filesystem::path& file);
// The JSON text of a replay (doubles written so that they read back bit for bit).
std::string replay_json(const Replay& replay);
// Written atomically.
void write_replay(const std::filesystem::path& file, const Replay& replay);

// Whether a text is a replay rather than a scene (its top level has "format":
// "sphcut-replay"). False for text that is not a JSON object.
bool is_replay_text(std::string_view json_text);

// The scalpel of a scene: its "cutting" settings, or for a scene without them splitting,
// sides on the reference positions, a blade as long as the body's largest extent.
CuttingSettings scalpel_settings_of(const Scene& scene);

// The replay of a scene's own run: with a scripted scalpel, one pose per step along the
// path (at the times the run's steps reach) and the finish where `sphcut run` has them;
// `steps` the scene's. Played back it gives the particles of `sphcut run SCENE`. Without
// "cutting", no events. `scene` must be parse_scene(scene_text).
Replay replay_of_scene(const Scene& scene, std::string_view scene_text);

}  // namespace sphcut
