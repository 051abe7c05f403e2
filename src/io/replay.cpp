#include "sphcut/io/replay.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "json_fields.hpp"
#include "sphcut/io/atomic_file.hpp"

namespace sphcut {
namespace {

using nlohmann::json;

using namespace json_fields;  // NOLINT: the field readers are this file's vocabulary

json vec3_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

const char* method_name(CutMethod m) { return m == CutMethod::Split ? "split" : "convert"; }

CutMethod method(const json& v, const std::string& path) {
  if (v == "split") return CutMethod::Split;
  if (v == "convert") return CutMethod::Convert;
  fail(path, v, "expected \"split\" or \"convert\"");
}

constexpr ReplayParameter all_parameters[] = {
    ReplayParameter::YoungsModulus, ReplayParameter::PoissonRatio, ReplayParameter::RelaxationTime,
    ReplayParameter::Density,       ReplayParameter::Gravity,      ReplayParameter::Dt,
    ReplayParameter::CutMethod};

CuttingSettings parse_scalpel(const json& v, const std::string& path) {
  check_keys(v, path, {"method", "positions", "blade"});
  CuttingSettings s;
  if (const auto it = v.find("method"); it != v.end()) s.method = method(*it, join(path, "method"));
  if (const auto it = v.find("positions"); it != v.end()) {
    if (*it == "reference")
      s.positions = CutPositions::Reference;
    else if (*it == "current")
      s.positions = CutPositions::Current;
    else
      fail(join(path, "positions"), *it, "expected \"reference\" or \"current\"");
  }
  const std::string blade_path = join(path, "blade");
  const json& blade = require(v, path, "blade");
  check_keys(blade, blade_path, {"length"});
  const std::string length_path = join(blade_path, "length");
  const json& length = require(blade, blade_path, "length");
  s.blade.length = number(length, length_path);
  if (s.blade.length <= 0) fail(length_path, length, "must be > 0");
  return s;
}

// A parameter's new value, checked as the scene checks it.
void parse_value(const json& v, const std::string& path, ReplayEvent& e) {
  switch (e.parameter) {
    case ReplayParameter::Gravity:
      e.value = vec3(v, path);
      return;
    case ReplayParameter::CutMethod:
      e.method = method(v, path);
      return;
    default:
      break;
  }
  const Real x = number(v, path);
  e.value = Vec3(x, 0, 0);
  const std::string name(parameter_name(e.parameter));
  switch (e.parameter) {
    case ReplayParameter::YoungsModulus:
      if (x <= 0) fail(path, v, name + " must be > 0");
      break;
    case ReplayParameter::PoissonRatio:
      if (x <= -1 || x >= 0.5) fail(path, v, name + " must lie in (-1, 0.5)");
      break;
    case ReplayParameter::RelaxationTime:
      if (x < 0) fail(path, v, name + " must be >= 0");
      break;
    case ReplayParameter::Density:
    case ReplayParameter::Dt:
      if (x <= 0) fail(path, v, name + " must be > 0");
      break;
    default:
      break;
  }
}

ReplayEvent parse_event(const json& v, const std::string& path, std::int64_t steps) {
  check_keys(v, path, {"step", "pose", "finish", "set", "value"});
  ReplayEvent e;
  const std::string step_path = join(path, "step");
  const json& step = require(v, path, "step");
  e.step = integer(step, step_path);
  if (e.step < 0 || e.step > steps)
    fail(step_path, step, "must lie in [0, steps = " + std::to_string(steps) + "]");
  const int kinds = int(v.contains("pose")) + int(v.contains("finish")) + int(v.contains("set"));
  if (kinds != 1) fail(path, v, "an event has exactly one of \"pose\", \"finish\" and \"set\"");
  if (v.contains("value") && !v.contains("set"))
    fail(path, v, "\"value\" belongs to a \"set\" event");
  if (const auto it = v.find("pose"); it != v.end()) {
    const std::string pose_path = join(path, "pose");
    check_keys(*it, pose_path, {"tip", "edge"});
    e.kind = ReplayEventKind::Pose;
    e.pose.tip = vec3(require(*it, pose_path, "tip"), join(pose_path, "tip"));
    const std::string edge_path = join(pose_path, "edge");
    const json& edge = require(*it, pose_path, "edge");
    e.pose.edge = vec3(edge, edge_path);
    const Real norm2 = e.pose.edge.squaredNorm();
    if (!(norm2 > 1e-24)) fail(edge_path, edge, "must be a non-zero direction");
    // A recorded edge is unit already and kept bit for bit (normalising it again could
    // change its last bit, and the replay would no longer repeat the session).
    if (std::abs(norm2 - 1) > 1e-14) e.pose.edge /= std::sqrt(norm2);
  } else if (const auto f = v.find("finish"); f != v.end()) {
    if (*f != true) fail(join(path, "finish"), *f, "expected true");
    e.kind = ReplayEventKind::Finish;
  } else {
    const json& set = v["set"];
    const std::string set_path = join(path, "set");
    bool found = false;
    for (ReplayParameter p : all_parameters)
      if (set.is_string() && set.get<std::string>() == parameter_name(p)) {
        e.parameter = p;
        found = true;
      }
    if (!found) {
      std::string list;
      for (ReplayParameter p : all_parameters)
        list += (list.empty() ? "\"" : ", \"") + std::string(parameter_name(p)) + "\"";
      fail(set_path, set, "expected one of " + list);
    }
    e.kind = ReplayEventKind::Set;
    parse_value(require(v, path, "value"), join(path, "value"), e);
  }
  return e;
}

json event_json(const ReplayEvent& e) {
  json j;
  j["step"] = e.step;
  switch (e.kind) {
    case ReplayEventKind::Pose:
      j["pose"] = {{"tip", vec3_json(e.pose.tip)}, {"edge", vec3_json(e.pose.edge)}};
      break;
    case ReplayEventKind::Finish:
      j["finish"] = true;
      break;
    case ReplayEventKind::Set:
      j["set"] = std::string(parameter_name(e.parameter));
      if (e.parameter == ReplayParameter::Gravity)
        j["value"] = vec3_json(e.value);
      else if (e.parameter == ReplayParameter::CutMethod)
        j["value"] = method_name(e.method);
      else
        j["value"] = e.value.x();
      break;
  }
  return j;
}

}  // namespace

std::string_view parameter_name(ReplayParameter parameter) {
  switch (parameter) {
    case ReplayParameter::YoungsModulus:
      return "material.youngs_modulus";
    case ReplayParameter::PoissonRatio:
      return "material.poisson_ratio";
    case ReplayParameter::RelaxationTime:
      return "material.relaxation_time";
    case ReplayParameter::Density:
      return "material.density";
    case ReplayParameter::Gravity:
      return "gravity";
    case ReplayParameter::Dt:
      return "time.dt";
    case ReplayParameter::CutMethod:
      return "cutting.method";
  }
  return "?";
}

CuttingSettings scalpel_settings_of(const Scene& scene) {
  if (scene.cutting) return scene.cutting->settings;
  CuttingSettings s;
  s.blade.length = scene.model.body.extent().maxCoeff();
  return s;
}

bool is_replay_text(std::string_view json_text) {
  const json root = json::parse(json_text.begin(), json_text.end(), nullptr, false);
  if (!root.is_object()) return false;
  const auto it = root.find("format");
  return it != root.end() && *it == "sphcut-replay";
}

namespace {

Replay replay_of(std::string_view json_text) {
  const json root = json_fields::parse(json_text);
  check_keys(root, "", {"format", "version", "scene", "scalpel", "steps", "events"});
  const json& format = require(root, "", "format");
  if (format != "sphcut-replay") fail("format", format, "expected \"sphcut-replay\"");
  const json& version = require(root, "", "version");
  if (integer(version, "version") != replay_format_version)
    fail("version", version,
         "this sphcut reads replay version " + std::to_string(replay_format_version));

  Replay r;
  const json& scene = require(root, "", "scene");
  if (!scene.is_object()) fail("scene", scene, "expected a scene object");
  r.scene_text = scene.dump();
  try {
    r.scene = parse_scene(r.scene_text);
  } catch (const SceneError& e) {
    const std::string_view what = e.what();
    fail("in \"scene\": " + std::string(what.substr(what.rfind("scene: ", 0) == 0 ? 7 : 0)));
  }
  if (const auto it = root.find("scalpel"); it != root.end())
    r.scalpel = parse_scalpel(*it, "scalpel");
  else
    r.scalpel = scalpel_settings_of(r.scene);

  const json& steps = require(root, "", "steps");
  r.steps = integer(steps, "steps");
  if (r.steps < 0) fail("steps", steps, "must be >= 0");
  const json& events = require(root, "", "events");
  if (!events.is_array()) fail("events", events, "expected an array of events");
  r.events.reserve(events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    const std::string path = indexed("events", i);
    ReplayEvent e = parse_event(events[i], path, r.steps);
    if (!r.events.empty() && e.step < r.events.back().step)
      fail(path + ".step", events[i]["step"],
           "steps must not decrease (the event before is at step " +
               std::to_string(r.events.back().step) + ")");
    r.events.push_back(e);
  }
  return r;
}

}  // namespace

Replay parse_replay(std::string_view json_text) {
  try {
    return replay_of(json_text);
  } catch (const FieldError& e) {
    throw ReplayError(std::string("replay: ") + e.what());
  }
}

Replay load_replay(const std::filesystem::path& file) {
  const std::string prefix = "replay " + file.string() + ": ";
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ReplayError(prefix + "cannot open the file (" + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ReplayError(prefix + "cannot read the file (" + std::strerror(errno) + ")");
  try {
    return parse_replay(text.str());
  } catch (const ReplayError& e) {
    const std::string_view what = e.what();
    throw ReplayError(prefix + std::string(what.substr(what.rfind("replay: ", 0) == 0 ? 8 : 0)));
  }
}

std::string replay_json(const Replay& replay) {
  json j;
  j["format"] = "sphcut-replay";
  j["version"] = replay_format_version;
  j["scene"] = json::parse(replay.scene_text);
  json scalpel;
  scalpel["method"] = method_name(replay.scalpel.method);
  scalpel["positions"] =
      replay.scalpel.positions == CutPositions::Reference ? "reference" : "current";
  scalpel["blade"] = {{"length", replay.scalpel.blade.length}};
  j["scalpel"] = scalpel;
  j["steps"] = replay.steps;
  json events = json::array();
  for (const ReplayEvent& e : replay.events) events.push_back(event_json(e));
  j["events"] = std::move(events);
  // One event per line: readable, and diffable.
  std::string text = "{\n";
  bool first = true;
  for (const char* key : {"format", "version", "scene", "scalpel", "steps"}) {
    text += std::string(first ? "" : ",\n") + "  \"" + key + "\": " + j[key].dump();
    first = false;
  }
  text += ",\n  \"events\": [";
  for (std::size_t i = 0; i < j["events"].size(); ++i)
    text += std::string(i ? ",\n    " : "\n    ") + j["events"][i].dump();
  text += j["events"].empty() ? "]\n}\n" : "\n  ]\n}\n";
  return text;
}

void write_replay(const std::filesystem::path& file, const Replay& replay) {
  write_file_atomically(file, replay_json(replay));
}

Replay replay_of_scene(const Scene& scene, std::string_view scene_text) {
  Replay r;
  r.scene_text = std::string(scene_text);
  r.scene = scene;
  r.scalpel = scalpel_settings_of(scene);
  r.steps = scene.steps;
  if (!scene.cutting) return r;
  // As run.cpp's loop: after step n (time accumulated as the integrator does) the blade
  // goes to the path's pose at that time; at the path's last keyframe it finishes.
  const ScalpelPath& path = scene.cutting->path;
  Real time = 0;
  for (std::int64_t n = 1; n <= scene.steps; ++n) {
    time += scene.dt;
    ReplayEvent e;
    e.step = n;
    e.pose = pose_at(path, time);
    r.events.push_back(e);
    if (time >= path.keyframes.back().time) {
      ReplayEvent f;
      f.step = n;
      f.kind = ReplayEventKind::Finish;
      r.events.push_back(f);
      break;
    }
  }
  return r;
}

}  // namespace sphcut
