#pragma once
// Cut surfaces inferred from the scalpel's motion (thesis 3.3.1, Figs. 3-5 and 3-6).
//
// A cut surface is a planar rectangle: the points x1 + s a + t b with s in [0, |a|] and
// t in [0, |b|], where a runs along the cutting edge and b along its motion. Here a and b
// are stored as unit vectors (`edge`, `sweep`) with their extents (`edge_length`,
// `sweep_length`) beside them. The surfaces live in the frame the blade poses are given
// in (world coordinates, i.e. the body's current configuration); whether particles are
// then tested at their current positions x or their reference positions xi is the
// splitting step's choice (the thesis splits on xi).
#include <Eigen/Geometry>  // cross products of the edge and sweep directions
#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include "sphcut/core/types.hpp"
#include "sphcut/cutting/scalpel.hpp"

namespace sphcut {

struct CutSurface {
  Vec3 origin = Vec3::Zero();  // x1, a corner of the rectangle
  Vec3 edge = Vec3::UnitX();   // a / |a|: unit, along the cutting edge
  Vec3 sweep = Vec3::UnitY();  // b / |b|: unit, orthogonal to `edge`, along the motion
  Real edge_length = 0;        // |a| (the blade length)
  Real sweep_length = 0;       // |b| > 0
};

// Unit normal edge x sweep. Its sign fixes which side signed_distance calls positive.
Vec3 normal(const CutSurface& s);

// (x - x1) . n: the distance of x from the surface's plane, positive on the normal's side.
Real signed_distance(const CutSurface& s, const Vec3& x);

// Whether x projects onto the rectangle (thesis 3.3.1): (x - x1).a in
// [-tolerance, |a| + tolerance] and (x - x1).b in [-tolerance, |b| + tolerance]. Ignores
// the distance from the plane; a negative tolerance shrinks the rectangle.
bool projects_inside(const CutSurface& s, const Vec3& x, Real tolerance);

// Whether the segment pq passes through the rectangle while strictly changing side: p and
// q lie strictly on opposite sides of the plane and the point where pq meets the plane
// projects inside the closed rectangle (tolerance 0). An endpoint on the plane, or a
// segment parallel to it (in the plane or not), never crosses.
bool segment_crosses(const CutSurface& s, const Vec3& p, const Vec3& q);

// The corners x1, x1 + a, x1 + a + b, x1 + b: counter-clockwise seen from the normal's
// side, so that a VTK polygon made of them has the normal of normal(s).
std::array<Vec3, 4> corners(const CutSurface& s);

// The largest displacement of any point of the cutting edge between two poses. The
// displacement of the edge point at arc length s is affine in s, so its norm is convex
// and the largest one is at the tip or at the far end.
Real edge_displacement(const BladePose& from, const BladePose& to, const Blade& blade);

// The mid-point of the cutting edge, the point whose motion defines the sweep.
Vec3 edge_midpoint(const BladePose& pose, const Blade& blade);

// The rectangle that approximates the surface the edge sweeps from pose `from` to pose
// `to` (Eq. 3.4):
//   a  = the unit bisector of from.edge and to.edge (to.edge if they are opposite),
//   m1, m2 = the edge mid-points at the two poses,
//   b  = (m2 - m1) - (a . (m2 - m1)) a,   x1 = m1 - (|a| / 2) a,   |a| = blade.length.
// Under translation this is exactly the thesis's rectangle: x1 the tip at `from` and
// b = x2a - x1. The mid-point, not the tip, carries the motion because its motion is the
// mean motion of the edge's points, so a rotation about the tip, which leaves the tip
// where it is, still sweeps. When the blade rotates, the rectangle takes the edge
// direction halfway between the poses; for a rotation by theta about the tip that is the
// newer edge orthogonalised against b (the mid-point's chord), and the rectangle is
// centred on the fan it stands for: it misses (L/2) sin(theta/2) of the fan on either
// side at the far end and reaches as far beyond the fan next to the tip, so the error a
// rectangle cannot avoid is split evenly. Returns nothing when |b| <= min_sweep (motion
// along the edge only, or none).
std::optional<CutSurface> sweep_rectangle(const BladePose& from, const BladePose& to,
                                          const Blade& blade, Real min_sweep);

// The pose half-way between two poses: mid-point of the tips, edge slerped half-way (the
// newer edge if the two are opposite).
BladePose halfway(const BladePose& a, const BladePose& b);

// Issues the cut surfaces of a blade moving through a body, following thesis 3.3.1:
// - Outside the body nothing is issued. The first pose reported inside is the entry pose,
//   the start of the first surface (its tip is x1).
// - Inside, a surface is issued each time the edge has moved by more than dx sqrt 3 since
//   the last issue (or the entry): edge_displacement(last issued pose, pose) > dx sqrt 3.
//   The displacement is that of the edge point that moved most, so a blade rotating about
//   its tip issues once its far end has moved that far, and a pose whose every edge point
//   moved less issues nothing. One update issues at most one surface: a sample step larger
//   than the threshold gives one larger rectangle, so sample finer than dx sqrt 3 for
//   rectangles that follow a curved or rotating path closely.
// - Each surface is sweep_rectangle(start pose, pose). Successive surfaces overlap: the
//   next one starts half of the previous sweep back, from halfway(start pose, issue pose)
//   of the surface just issued. The thesis writes the second surface as
//   b = x3 - x1 + 1/2 (x2 - x1); a surface reaching behind x1 would cut where the blade
//   never was, so we read it as b = x3 - x2 + 1/2 (x2 - x1), i.e. from x1 + 1/2 (x2 - x1)
//   to x3, and apply the same rule to every later surface. On a straight path with the
//   motion m per issue the sweep lengths are m, 3m/2, 7m/4, ... -> 2m: each surface
//   overlaps the previous one by half of that one's sweep, which the thesis found to
//   improve the detection of diagonal edges (pairs of particles straddling the seam
//   between two surfaces). Starting from a half-way pose rather than a point half a sweep
//   back keeps this true for a rotating blade: each rectangle is then centred on the part
//   of the fan between its two poses, instead of swinging behind the pivot. For a blade
//   turning about its tip the rectangles under-cut the fan at the far end and over-cut it
//   next to the pivot by at most half the widest sweep, below dx sqrt 3 / 2 (the test
//   measures 0.63 dx and 0.68 dx for a blade 4 dx long turning 90 degrees).
// - Leaving the body (update with blade_in_body = false after true) issues a final surface
//   from the start pose to that first pose outside, if the edge moved at all since the
//   last issue, so that a cut ending at the body's surface reaches through it. finish()
//   does the same for a path that ends inside the body, with the last pose seen.
// - Motion purely along the edge sweeps no area: nothing is issued and the last issue is
//   kept, so the next sideways motion is measured from there. The same holds for a
//   rotation about the edge's mid-point, whose two halves sweep opposite ways so that the
//   mean motion is zero; scalpels pivot about the tip or the handle, which both move it.
// The generator keeps no list: the caller queues the surfaces for the splitting step.
class CutSurfaceGenerator {
 public:
  // spacing: the lattice spacing dx, finite and > 0; blade.length finite and > 0.
  CutSurfaceGenerator(Real spacing, const Blade& blade);

  // Reports the blade at its next sample; returns the surface issued there, if any.
  // pose.edge must be unit (pose_at's are).
  std::optional<CutSurface> update(const BladePose& pose, bool blade_in_body);
  // Reports a corner of the blade's path (a keyframe: the motion may turn or reverse
  // there): as update, but inside the body it issues the surface up to this pose whatever
  // the distance moved since the last issue. Without it, a reversal between two issues
  // would lose the stretch up to the turning point, so that the cut's depth would depend
  // on where the samples fall (on the time step).
  std::optional<CutSurface> corner(const BladePose& pose, bool blade_in_body);
  // Ends the cut at the last pose reported (end of a path while inside the body): the
  // final surface for the movement since the last issue, if any. The generator is then
  // outside again and may be reused.
  std::optional<CutSurface> finish();

  bool cutting() const { return cutting_; }                // whether the blade is inside the body
  Real issue_distance() const { return issue_distance_; }  // dx sqrt 3

  // Everything update() and finish() continue from: a generator restored from another's
  // progress issues the same surfaces from then on (checkpoints).
  struct Progress {
    bool cutting = false;
    BladePose last_issue;  // pose at the entry or at the last issued surface
    BladePose last_pose;   // latest pose reported inside the body
    BladePose start;       // pose where the next surface begins
  };
  Progress progress() const { return {cutting_, last_issue_, last_pose_, start_}; }
  void restore(const Progress& progress);

 private:
  std::optional<CutSurface> issue(const BladePose& pose);

  Blade blade_;
  Real issue_distance_;
  Real min_sweep_;  // sweeps at most this long are degenerate (see the constructor)
  bool cutting_ = false;
  BladePose last_issue_;  // pose at the entry or at the last issued surface
  BladePose last_pose_;   // latest pose reported inside the body
  BladePose start_;       // pose where the next surface begins
};

// Whether the blade at a pose is inside the body (e.g. BodyProximity::touches).
using BladeInside = std::function<bool(const BladePose&)>;

// Samples `path` at t0, t0 + dt, ..., and t1 (the last step may be shorter), runs a
// CutSurfaceGenerator(dx, blade) with inside(pose) at every sample, and finishes it at t1.
// Returns the surfaces in the order issued. Throws std::invalid_argument for an invalid
// path or blade, t0 or t1 not finite, t1 < t0, sample_dt not finite and > 0, more than
// 1e9 samples, or dx not finite and > 0.
std::vector<CutSurface> surfaces_along(const ScalpelPath& path, const Blade& blade, Real dx,
                                       Real t0, Real t1, Real sample_dt, const BladeInside& inside);

}  // namespace sphcut
