#include "sphcut/instruments/instrument.hpp"

#include <gtest/gtest.h>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/cutting/scalpel.hpp"

namespace sphcut {
namespace {

InstrumentPath straight(Real t0, const Vec3& from, Real t1, const Vec3& to) {
  InstrumentPath p;
  p.affine = {{t0, {}}, {t1, {}}};
  p.affine[0].field.offset = from;
  p.affine[1].field.offset = to;
  return p;
}

// A 6 x 6 x 4 block of spacing 0.1 on a clamped bed (its lowest layer).
struct Block {
  Model model;
  Clamp bed;
  Real dt;
};
Block block(Index nx) {
  ModelSpec s;
  s.body.counts = {nx, 6, 4};
  s.body.spacing = 0.1;
  s.material = {1.0, 0.3, 0.5, 1.0};
  Block b{build_model(s), {}, 0};
  for (Index p : b.model.op.rows)
    if (b.model.reference_position[p].z() < 0.1) b.bed.particles.push_back(p);
  b.dt = 0.9 * estimate_stability(b.model).dt_beeman;
  return b;
}

// The probe pushed slowly into the top of the block: no force before contact, then a force
// into the block that grows with the depth (quasi-static: the push takes 10 time units, the
// block's slowest mode about 1).
TEST(Probe, ReactionIsZeroOutOfContactAndGrowsWithIndentation) {
  Block b = block(6);
  // A sphere of radius 0.15 right above the particle (0.25, 0.25, 0.35) of the top layer,
  // its lowest point 0.01 above it, lowered by 0.1 over t = 0 .. 10 (contact from t = 1).
  const Capsule ball{Vec3(0.25, 0.25, 0.51), Vec3(0.25, 0.25, 0.51), 0.15};
  BluntProbe probe(ball, straight(0, Vec3::Zero(), 10, Vec3(0, 0, -0.1)));
  State state = make_state(b.model);
  ClampWorkspace ws;
  std::vector<std::pair<Real, Real>> depth_force;  // (depth of the sphere's bottom, force z)
  for (Real t_mark : {0.9, 4.0, 7.0, 10.0}) {
    while (state.time < t_mark) {
      probe.update(b.model, state, state.time + b.dt);
      if (probe.changed()) ws.valid = false;
      step_with_clamps(b.model, {b.bed, probe.held()}, state, b.dt, {}, ws);
      probe.after_step(b.model, state);
      if (probe.changed()) ws.valid = false;
    }
    const Real bottom = 0.36 - 0.01 * state.time;  // the sphere's lowest point
    depth_force.push_back({0.35 - bottom, probe.reaction(b.model, state).z()});
    std::printf("t %.1f: depth %.4f, held %zu, force z %.5g\n", state.time, 0.35 - bottom,
                probe.held().particles.size(), depth_force.back().second);
  }
  // t = 0.9: the sphere has not reached the top layer.
  EXPECT_EQ(depth_force[0].second, 0.0);
  EXPECT_TRUE(probe.held().particles.size() > 0);
  // In contact the tissue pushes the probe up, more the deeper it goes.
  EXPECT_GT(depth_force[1].second, 0.0);
  EXPECT_GT(depth_force[2].second, depth_force[1].second);
  EXPECT_GT(depth_force[3].second, depth_force[2].second);
}

// A full cut separates the block into two pieces; the grasper closes on the free piece and
// lifts it (no gravity: the piece moves as the grasper does).
TEST(Grasper, LiftsAPieceThatACutHasSeparated) {
  Block b = block(8);
  // The bed holds only the -x half: after the cut at x = 0.4 the +x piece rests on nothing.
  Clamp bed;
  for (Index p : b.bed.particles)
    if (b.model.reference_position[p].x() < 0.4) bed.particles.push_back(p);
  State state = make_state(b.model);
  CuttingSettings cut;
  cut.blade.length = 1.0;
  CuttingSession session(b.model, cut);
  ScalpelPath path;
  path.keyframes = {{0, Vec3(0.4, -0.2, -0.3), Vec3::UnitZ()},
                    {1, Vec3(0.4, 0.8, -0.3), Vec3::UnitZ()}};
  for (Real t = 0; t <= 1.0; t += 0.02) session.move_to(b.model, state, pose_at(path, t));
  session.finish(b.model, state);
  mark_topology_change(state);
  // Jaws around the free piece's centre; closes at t = 0, lifts by 0.1 between t = 1 and 3.
  const Capsule jaws{Vec3(0.6, 0.2, 0.2), Vec3(0.6, 0.4, 0.2), 0.12};
  Grasper grasper(jaws, straight(1, Vec3::Zero(), 3, Vec3(0, 0, 0.1)), 0, 100);
  ClampWorkspace ws;
  while (state.time < 8.0) {
    grasper.update(b.model, state, state.time + b.dt);
    if (grasper.changed()) ws.valid = false;
    step_with_clamps(b.model, {bed, grasper.held()}, state, b.dt, {}, ws);
  }
  Real free_lift = 0, bed_lift = 0;
  Index free_count = 0, bed_count = 0;
  for (Index p : b.model.op.rows) {
    const bool free = b.model.reference_position[p].x() > 0.4;
    (free ? free_lift : bed_lift) += state.displacement[p].z();
    ++(free ? free_count : bed_count);
  }
  free_lift /= free_count;
  bed_lift /= bed_count;
  std::printf("grasped %zu particles; mean lift: free piece %.4f, bedded piece %.4f\n",
              grasper.held().particles.size(), free_lift, bed_lift);
  // The whole free piece follows the grasper up by 0.1 (within 10 %: it hangs a little
  // below the jaws); the bedded piece, no longer joined to it, stays within 1 % of that.
  EXPECT_NEAR(free_lift, 0.1, 0.01);
  EXPECT_LT(std::abs(bed_lift), 0.001);
}

}  // namespace
}  // namespace sphcut
