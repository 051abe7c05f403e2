// Cutting: the scalpel (blade, poses, scripted paths), cut surfaces, the cutting session a
// run uses (which cuts at blade poses, by splitting or converting), and single cuts along
// a given surface.
#include <stdexcept>
#include <string>

#include "bindings.hpp"
#include "sphcut/cutting/cut_surface.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/cutting/scalpel.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut::python {

namespace {

Vec3 unit(const Vec3& v, const char* what) {
  const Real n = v.norm();
  if (!(n > 0) || !std::isfinite(n))
    throw std::invalid_argument(std::string(what) + ": must be a finite non-zero vector");
  return v / n;
}

// Where the sides of a cut are decided: the reference or the current positions.
std::vector<Vec3> separation_positions(const Model& model, const State& state, CutPositions p) {
  return p == CutPositions::Reference ? model.reference_position : current_positions(model, state);
}

}  // namespace

void bind_cutting(py::module_& m) {
  py::enum_<CutMethod>(m, "CutMethod", "How a scalpel cuts (scene key cutting.method).")
      .value("SPLIT", CutMethod::Split)
      .value("CONVERT", CutMethod::Convert);
  py::enum_<CutPositions>(m, "CutPositions",
                          "Where cut sides are decided (cutting.positions): reference xi or "
                          "current x = xi + d.")
      .value("REFERENCE", CutPositions::Reference)
      .value("CURRENT", CutPositions::Current);

  py::class_<Blade>(m, "Blade", "The blade's fixed geometry: the length of its cutting edge.")
      .def(py::init([](Real length) { return Blade{length}; }), py::arg("length"),
           "A blade whose cutting edge is `length` long.")
      .def_readwrite("length", &Blade::length, "Length of the cutting edge (> 0).");

  py::class_<BladePose>(m, "BladePose", R"(Where the blade is at one instant.

The cutting edge is the segment tip + s * edge for s in [0, blade.length]; edge is unit.)")
      .def(py::init([](const Vec3& tip, const Vec3& edge) {
             return BladePose{tip, unit(edge, "BladePose.edge")};
           }),
           py::arg("tip"), py::arg("edge"), "A pose; `edge` (non-zero) is normalised.")
      .def_readwrite("tip", &BladePose::tip, "The scalpel's point (3,).")
      .def_readwrite("edge", &BladePose::edge, "Unit direction from the tip along the edge (3,).")
      .def(
          "__repr__",
          [](const BladePose& p) {
            return "BladePose(tip=[" + std::to_string(p.tip.x()) + ", " +
                   std::to_string(p.tip.y()) + ", " + std::to_string(p.tip.z()) + "], edge=[" +
                   std::to_string(p.edge.x()) + ", " + std::to_string(p.edge.y()) + ", " +
                   std::to_string(p.edge.z()) + "])";
          },
          "Short description.");

  py::class_<ScalpelKeyframe>(m, "ScalpelKeyframe", "A keyframe of a scripted scalpel path.")
      .def(py::init([](Real time, const Vec3& tip, const Vec3& edge) {
             return ScalpelKeyframe{time, tip, edge};
           }),
           py::arg("time"), py::arg("tip"), py::arg("edge"),
           "At `time` the tip is at `tip` and the edge points along `edge` (non-zero).")
      .def_readwrite("time", &ScalpelKeyframe::time, "Time of the keyframe.")
      .def_readwrite("tip", &ScalpelKeyframe::tip, "Tip position (3,).")
      .def_readwrite("edge", &ScalpelKeyframe::edge, "Edge direction (3,), need not be unit.");

  py::class_<ScalpelPath>(m, "ScalpelPath", "Keyframes with strictly increasing times.")
      .def(py::init([](std::vector<ScalpelKeyframe> keyframes) {
             return ScalpelPath{std::move(keyframes)};
           }),
           py::arg("keyframes"), "A path through the given keyframes.")
      .def_readwrite("keyframes", &ScalpelPath::keyframes,
                     "The keyframes (a list copy: assign a new list to change them).")
      .def(
          "validate", [](const ScalpelPath& p, const Blade& b) { validate(p, b); },
          py::arg("blade"), "Raises ValueError naming the keyframe and value when not usable.")
      .def_property_readonly(
          "end_time",
          [](const ScalpelPath& p) {
            if (p.keyframes.empty()) throw std::invalid_argument("the path has no keyframes");
            return p.keyframes.back().time;
          },
          "Time of the last keyframe (the blade rests after it).");
  m.def(
      "pose_at",
      [](const ScalpelPath& p, Real time) {
        if (p.keyframes.empty()) throw std::invalid_argument("the path has no keyframes");
        return pose_at(p, time);
      },
      py::arg("path"), py::arg("time"),
      "The blade's pose on `path` at `time`: tip interpolated linearly, edge by slerp.");

  py::class_<CuttingSettings>(m, "CuttingSettings", "How a scalpel cuts (scene key \"cutting\").")
      .def(py::init([](CutMethod method, CutPositions positions, const Blade& blade) {
             return CuttingSettings{method, positions, blade};
           }),
           py::arg("method") = CutMethod::Split, py::arg("positions") = CutPositions::Reference,
           py::arg("blade") = Blade{1.0}, "Cutting settings.")
      .def_readwrite("method", &CuttingSettings::method, "CutMethod.")
      .def_readwrite("positions", &CuttingSettings::positions, "CutPositions.")
      .def_readwrite("blade", &CuttingSettings::blade, "The Blade.");

  py::class_<CutSurface>(m, "CutSurface", R"(A planar rectangle the blade swept (thesis 3.3.1).

The points origin + s * edge + t * sweep for s in [0, edge_length], t in [0, sweep_length];
edge and sweep are orthogonal unit vectors.)")
      .def(py::init([](const Vec3& origin, const Vec3& edge, const Vec3& sweep, Real edge_length,
                       Real sweep_length) {
             const Vec3 a = unit(edge, "CutSurface.edge");
             const Vec3 b = unit(sweep, "CutSurface.sweep");
             if (std::abs(a.dot(b)) > 1e-9)
               throw std::invalid_argument("CutSurface: edge and sweep must be orthogonal");
             if (!(edge_length > 0) || !(sweep_length > 0) || !std::isfinite(edge_length) ||
                 !std::isfinite(sweep_length))
               throw std::invalid_argument(
                   "CutSurface: edge_length and sweep_length must be finite and > 0");
             return CutSurface{origin, a, b, edge_length, sweep_length};
           }),
           py::arg("origin"), py::arg("edge"), py::arg("sweep"), py::arg("edge_length"),
           py::arg("sweep_length"),
           "A rectangle; edge and sweep (orthogonal, non-zero) are normalised.")
      .def_readonly("origin", &CutSurface::origin, "A corner, x1 (3,).")
      .def_readonly("edge", &CutSurface::edge, "Unit vector along the cutting edge (3,).")
      .def_readonly("sweep", &CutSurface::sweep, "Unit vector along the motion (3,).")
      .def_readonly("edge_length", &CutSurface::edge_length, "|a|.")
      .def_readonly("sweep_length", &CutSurface::sweep_length, "|b|.")
      .def(
          "normal", [](const CutSurface& s) { return normal(s); }, "Unit normal edge x sweep.")
      .def(
          "signed_distance",
          [](const CutSurface& s, const Vec3& x) { return signed_distance(s, x); }, py::arg("x"),
          "Distance of x from the plane, positive on the normal's side.")
      .def(
          "corners",
          [](const CutSurface& s) {
            Eigen::Matrix<Real, 4, 3, Eigen::RowMajor> c;
            const auto k = corners(s);
            for (int i = 0; i < 4; ++i) c.row(i) = k[static_cast<std::size_t>(i)].transpose();
            return c;
          },
          "(4, 3) corners, counter-clockwise seen from the normal's side.");
  m.def(
      "sweep_rectangle",
      [](const BladePose& from, const BladePose& to, const Blade& blade, Real min_sweep) {
        return sweep_rectangle(from, to, blade, min_sweep);
      },
      py::arg("from_pose"), py::arg("to_pose"), py::arg("blade"), py::arg("min_sweep") = 0.0,
      "The CutSurface the edge sweeps between two poses (Eq. 3.4), or None for no sideways "
      "motion.");

  py::class_<CutStatistics>(m, "CutStatistics", "What a cutting session has done.")
      .def_readonly("surfaces", &CutStatistics::surfaces, "Cut surfaces applied.")
      .def_readonly("pairs_severed", &CutStatistics::pairs_severed, "Neighbour pairs separated.")
      .def_readonly("edge_links", &CutStatistics::edge_links, "Of them, by the edge pass.")
      .def_readonly("rows_recompiled", &CutStatistics::rows_recompiled,
                    "Operator rows recompiled, summed.")
      .def_readonly("converted", &CutStatistics::converted, "Particles converted to ghosts.")
      .def_readonly("volume_lost", &CutStatistics::volume_lost, "Their volume.")
      .def_readonly("seconds", &CutStatistics::seconds, "Wall time spent cutting.");

  py::class_<EditResult>(m, "EditResult", "What a model edit did.")
      .def_readonly("pairs_severed", &EditResult::pairs_severed, "Pairs newly severed.")
      .def_readonly("hybrids_created", &EditResult::hybrids_created, "New hybrid particles.")
      .def_readonly("particles_converted", &EditResult::particles_converted,
                    "Particles that became ghosts.")
      .def_readonly("ghosts_relinked", &EditResult::ghosts_relinked, "Ghosts relinked.")
      .def_readonly("rows_recompiled", &EditResult::rows_recompiled, "Operator rows recompiled.");
  py::class_<SplitResult>(m, "SplitResult", "What splitting along one cut surface did.")
      .def_readonly("near_particles", &SplitResult::near_particles,
                    "Particles projecting onto the surface within the support.")
      .def_readonly("side_a", &SplitResult::side_a, "Of them, on the negative side.")
      .def_readonly("side_b", &SplitResult::side_b, "On the positive side (or the plane).")
      .def_readonly("edge_links", &SplitResult::edge_links, "Pairs severed by the edge pass.")
      .def_readonly("edit", &SplitResult::edit, "The EditResult.");
  py::class_<CuttingSession>(m, "CuttingSession", R"(A scalpel cutting a body while it is simulated.

Report each pose of the blade with move_to (after each step, as `sphcut run` does); while
the blade is inside the body the surfaces it sweeps cut the model, and the state is marked
for the topology change. finish() ends the motion.)")
      .def(py::init([](const Model& mo, const CuttingSettings& settings) {
             validate(settings);
             return CuttingSession(mo, settings);
           }),
           py::arg("model"), py::arg("settings"),
           "A session for `model` with the given CuttingSettings (raises ValueError for a bad "
           "blade).")
      .def("prepare", &CuttingSession::prepare, py::arg("model"),
           "The set-up a first cut needs, done now rather than in the first move_to: the "
           "room cuts write into (operator blocks and classes, rules) and the recompile's "
           "scratch, written once. Changes no result.")
      .def(
          "move_to",
          [](CuttingSession& c, Model& mo, State& s, const BladePose& pose) {
            check_matches(mo, s);
            unit(pose.edge, "pose.edge");
            return c.move_to(mo, s, pose);
          },
          py::arg("model"), py::arg("state"), py::arg("pose"),
          "The blade's next pose: cuts what it passed since the last one. Returns whether the "
          "model changed.")
      .def(
          "finish",
          [](CuttingSession& c, Model& mo, State& s) {
            check_matches(mo, s);
            return c.finish(mo, s);
          },
          py::arg("model"), py::arg("state"),
          "Ends the motion, completing a cut the blade has not left. Returns whether the model "
          "changed.")
      .def_property_readonly("surfaces", &CuttingSession::surfaces,
                             "The CutSurfaces applied so far (a list copy).")
      .def_property_readonly("statistics", &CuttingSession::statistics, "CutStatistics.")
      .def_property_readonly("settings", &CuttingSession::settings, "CuttingSettings.")
      .def_property_readonly("blade_in_body", &CuttingSession::blade_in_body,
                             "Whether the blade is inside the body.");

  m.def(
      "apply_cut",
      [](Model& mo, State& s, const CutSurface& surface, CutPositions positions) {
        check_matches(mo, s);
        const SplitResult r = split_along(mo, surface, separation_positions(mo, s, positions));
        if (r.edit.pairs_severed > 0) mark_topology_change(s);
        return r;
      },
      py::arg("model"), py::arg("state"), py::arg("surface"),
      py::arg("positions") = CutPositions::Reference,
      "Splits the model along one CutSurface (sides decided on the reference or current "
      "positions) and marks the state's topology change if a pair was severed, as a cutting "
      "session does for each surface. Returns the SplitResult.");
  m.def(
      "current_positions",
      [](const Model& mo, const State& s) {
        check_matches(mo, s);
        return vec3_copy(current_positions(mo, s));
      },
      py::arg("model"), py::arg("state"),
      "(particles, 3) COPY of xi + d (ghosts at their displayed value).");
}

}  // namespace sphcut::python
