#include "sphcut/instruments/penetrating_scalpel.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <limits>

#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"

namespace sphcut {
namespace {

// A 6 x 6 x 4 block of spacing 0.1 (particles at 0.05 ... 0.55 in x and y, 0.05 ... 0.35
// in z) on a clamped bed (its lowest layer); E = 1, nu = 0.3, T = 0.5, rho = 1.
struct Block {
  Model model;
  Clamp bed;
  Real dt = 0;
};
Block block() {
  ModelSpec s;
  s.body.counts = {6, 6, 4};
  s.body.spacing = 0.1;
  s.material = {1.0, 0.3, 0.5, 1.0};
  Block b{build_model(s), {}, 0};
  for (Index p : b.model.op.rows)
    if (b.model.reference_position[p].z() < 0.1) b.bed.particles.push_back(p);
  b.dt = 0.9 * estimate_stability(b.model).dt_beeman;
  return b;
}

// A blade along +y (length 1, longer than the block is wide) whose sharp edge faces -z.
ScalpelPath straight(Real t1, const Vec3& from, const Vec3& to) {
  ScalpelPath p;
  p.keyframes = {{0, from, Vec3::UnitY()}, {t1, to, Vec3::UnitY()}};
  return p;
}
PenetrationSettings facing_down(Real threshold) {
  PenetrationSettings s;
  s.cutting_direction = Vec3(0, 0, -1);
  s.force_threshold = threshold;
  return s;
}

// Steps the block with the scalpel up to `until`; calls `at` after every step.
template <typename At>
void run(Block& b, State& state, PenetratingScalpel& scalpel, CuttingSession& session, Real until,
         const At& at) {
  ClampWorkspace ws;
  while (state.time < until) {
    scalpel.before_step(b.model, state, state.time + b.dt);
    if (scalpel.changed()) ws.valid = false;
    step_with_clamps(b.model, {b.bed, scalpel.held()}, state, b.dt, {}, ws);
    scalpel.after_step(b.model, state, session);
    if (scalpel.changed()) ws.valid = false;
    at();
  }
}

// Pressed flat-on into the block's -x face (moving along +x, across its cutting direction
// -z), the blade pushes: the tissue pushes back along -x, more the deeper it goes, and
// nothing is cut. Its edge (radius-0.05 contact) reaches the face's particles at x = 0.05 at
// t = 5 and goes 0.02 per time unit deeper; slow against the block's slowest mode (about 1
// time unit), so the push is quasi-static.
TEST(PenetratingScalpel, PressedFlatOnIndentsWithoutCuttingAndTheReactionGrows) {
  Block b = block();
  State state = make_state(b.model);
  CuttingSettings cut;
  CuttingSession session(b.model, cut);
  const ScalpelPath path = straight(15, Vec3(-0.1, -0.2, 0.22), Vec3(0.2, -0.2, 0.22));
  PenetratingScalpel scalpel(b.model, facing_down(std::numeric_limits<Real>::max()), path,
                             cut.blade);
  std::vector<Real> force_x;
  for (Real t_mark : {4.9, 6.5, 8.0, 10.0}) {
    run(b, state, scalpel, session, t_mark, [] {});
    force_x.push_back(scalpel.reaction(b.model, state).x());
    std::printf("t %.2f: depth %.3f, held %zu, force x %.5g\n", state.time,
                std::max(0.0, 0.02 * (state.time - 5)), scalpel.held().particles.size(),
                force_x.back());
  }
  EXPECT_EQ(force_x[0], 0.0);  // not in contact yet: exactly no force
  EXPECT_LT(force_x[1], 0.0);  // the tissue pushes the blade back (-x)
  EXPECT_LT(force_x[2], force_x[1]);
  EXPECT_LT(force_x[3], force_x[2]);
  EXPECT_TRUE(scalpel.pushed());
  EXPECT_FALSE(scalpel.cutting());
  EXPECT_EQ(session.statistics().surfaces, 0);
  EXPECT_EQ(session.statistics().pairs_severed, 0);
  EXPECT_EQ(b.model.count(ParticleKind::Hybrid), 0);
}

// The same flat-on push with a threshold far below the force it reaches: the force is on
// the blade's flat (along -x), not against its sharp edge (which faces -z), so it does not
// cut however hard it presses (docs/shapes.md#scalpel-penetration: the threshold is on the
// component against the cutting direction).
TEST(PenetratingScalpel, ForceOnTheFlatPastTheThresholdDoesNotCut) {
  const Real threshold = 0.01;
  Block b = block();
  State state = make_state(b.model);
  CuttingSettings cut;
  CuttingSession session(b.model, cut);
  const ScalpelPath path = straight(15, Vec3(-0.1, -0.2, 0.22), Vec3(0.2, -0.2, 0.22));
  const PenetrationSettings settings = facing_down(threshold);
  PenetratingScalpel scalpel(b.model, settings, path, cut.blade);
  Real against = -std::numeric_limits<Real>::infinity();
  run(b, state, scalpel, session, 10, [&] {
    against = std::max(against, force_against_edge(settings, pose_at(path, state.time),
                                                   scalpel.reaction(b.model, state)));
  });
  std::printf("peak |force| %.5g, largest component against the edge %.5g\n", scalpel.peak_force(),
              against);
  EXPECT_GT(scalpel.peak_force(), 3 * threshold);  // pressed hard: 0.035 at depth 0.1
  EXPECT_LE(against, threshold);
  EXPECT_TRUE(scalpel.pushed());
  EXPECT_FALSE(scalpel.cutting());
  EXPECT_FALSE(scalpel.held().particles.empty());
  EXPECT_EQ(session.statistics().pairs_severed, 0);
}

// The edge turned to face half down, half along the motion (cutting direction (1, 0, -1),
// 45 degrees from the motion: not edge-first): the same push now presses the tissue against
// the edge with about |force| / sqrt 2, and the blade pushes until that component exceeds the
// threshold, then lets go and cuts (the rest of the path sweeps a horizontal cut surface at
// z = 0.22 into the block).
TEST(PenetratingScalpel, PressedAgainstItsEdgePastTheThresholdItCuts) {
  // The flat-on push meets the face with about 0.013 (6 particles taken up at once), eases to
  // 0.0104 at depth 0.03 (t = 6.5) and reaches 0.021 at depth 0.06 (t = 8): against the
  // edge about 0.009, 0.0074 and 0.015. A threshold of 0.012 is crossed inside the push,
  // after it has pushed a while.
  const Real threshold = 0.012;
  Block b = block();
  State state = make_state(b.model);
  CuttingSettings cut;
  CuttingSession session(b.model, cut);
  const ScalpelPath path = straight(15, Vec3(-0.1, -0.2, 0.22), Vec3(0.2, -0.2, 0.22));
  PenetrationSettings settings = facing_down(threshold);
  settings.cutting_direction = Vec3(1, 0, -1);
  PenetratingScalpel scalpel(b.model, settings, path, cut.blade);
  Real started = -1;
  Real against_before = 0, force_before = 0;
  run(b, state, scalpel, session, 15, [&] {
    if (started < 0 && scalpel.cutting()) started = state.time;
    if (started >= 0) return;
    const Vec3 f = scalpel.reaction(b.model, state);
    against_before = force_against_edge(settings, pose_at(path, state.time), f);
    force_before = f.norm();
  });
  session.finish(b.model, state);
  std::printf(
      "cutting from t %.3f, last force before %.5g (against the edge %.5g), peak %.5g; %lld "
      "surfaces, %lld pairs severed\n",
      started, force_before, against_before, scalpel.peak_force(),
      static_cast<long long>(session.statistics().surfaces),
      static_cast<long long>(session.statistics().pairs_severed));
  EXPECT_TRUE(scalpel.pushed());
  EXPECT_GT(started, 6.5);  // it pushed first: contact starts at t = 5.5
  EXPECT_LE(against_before, threshold);
  EXPECT_GT(force_before, threshold);  // |force| alone would have cut earlier
  EXPECT_GT(scalpel.peak_force(), threshold);
  EXPECT_TRUE(scalpel.held().particles.empty());  // let go when it started to cut
  EXPECT_GT(session.statistics().pairs_severed, 0);
}

// Moving edge-first (down, along its cutting direction) the blade cuts at once, exactly as
// a plain scripted scalpel: the same cuts and bit-identical states, and it never pushes.
TEST(PenetratingScalpel, MovingEdgeFirstCutsAtOnceAsAPlainScalpel) {
  const ScalpelPath path = straight(6, Vec3(0.3, -0.2, 0.5), Vec3(0.3, -0.2, -0.1));
  CuttingSettings cut;
  Block plain = block(), pen = block();
  State plain_state = make_state(plain.model), pen_state = make_state(pen.model);
  CuttingSession plain_session(plain.model, cut), pen_session(pen.model, cut);
  PenetratingScalpel scalpel(pen.model, facing_down(1e-12), path, cut.blade);
  ClampWorkspace ws;
  while (plain_state.time < 6) {
    step_with_clamps(plain.model, {plain.bed}, plain_state, plain.dt, {}, ws);
    plain_session.move_to(plain.model, plain_state, pose_at(path, plain_state.time));
  }
  run(pen, pen_state, scalpel, pen_session, 6, [] {});
  EXPECT_FALSE(scalpel.pushed());
  EXPECT_GT(plain_session.statistics().pairs_severed, 0);
  EXPECT_EQ(pen_session.statistics().surfaces, plain_session.statistics().surfaces);
  EXPECT_EQ(pen_session.statistics().pairs_severed, plain_session.statistics().pairs_severed);
  EXPECT_EQ(pen_state.displacement, plain_state.displacement);
}

// The reaction spikes of a pressing scalpel moving on inside its cut (100 to 400 against
// pushes of 0.01 to 0.04) were not the contact's: they were a blow-up of the cut block. The
// first cut surface (24 hybrid particles, the cut front between the x = 0.15 and 0.25
// columns) lowers the block's stable Beeman step from 0.00205 to 0.00164 (kappa_max rises to
// 666), below the step of 0.9 x the uncut limit (0.00184) that the tests above use; the
// push's residual motion (1e-9) then grows by 1.12 per step, the blade loses contact with
// the tissue flying off, pushes again, and meets particles at accelerations of 1e5. (A plain
// scalpel on the same path blows up no block only because nothing has moved when it cuts.)
// With a step stable for the cut block too, the same low threshold (the variant that showed
// the spikes) gives a reaction that stays at what the push's indentation explains: below
// 0.05, the flat-on push's 0.035 at its deepest (depth 0.1, the first test) plus 40 % for the
// first touch's overshoot, and the block stays bounded. Every step whose force against the
// edge exceeds the threshold ends cutting, with nothing held.
TEST(PenetratingScalpel, PressedPastALowThresholdCutsWithoutReactionSpikes) {
  const Real threshold = 0.008;
  Block b = block();
  b.dt = 0.7 * estimate_stability(b.model).dt_beeman;  // 0.00143: below the cut block's limit
  State state = make_state(b.model);
  CuttingSettings cut;
  CuttingSession session(b.model, cut);
  const ScalpelPath path = straight(15, Vec3(-0.1, -0.2, 0.22), Vec3(0.2, -0.2, 0.22));
  PenetrationSettings settings = facing_down(threshold);
  settings.cutting_direction = Vec3(1, 0, -1);
  PenetratingScalpel scalpel(b.model, settings, path, cut.blade);
  ClampWorkspace ws;
  Real peak = 0, largest_d = 0;
  int over_threshold = 0;
  while (state.time < 15) {
    scalpel.before_step(b.model, state, state.time + b.dt);
    if (scalpel.changed()) ws.valid = false;
    step_with_clamps(b.model, {b.bed, scalpel.held()}, state, b.dt, {}, ws);
    const Vec3 f = scalpel.reaction(b.model, state);  // before the scalpel decides
    peak = std::max(peak, f.norm());
    const bool over = force_against_edge(settings, pose_at(path, state.time), f) > threshold;
    scalpel.after_step(b.model, state, session);
    if (scalpel.changed()) ws.valid = false;
    if (over) {
      ++over_threshold;
      EXPECT_TRUE(scalpel.cutting()) << "t " << state.time;
      EXPECT_TRUE(scalpel.held().particles.empty()) << "t " << state.time;
    }
    for (Index p : b.model.op.rows) largest_d = std::max(largest_d, state.displacement[p].norm());
  }
  std::printf(
      "peak %.5g (scalpel's %.5g), %d steps over the threshold, largest |d| %.3g, %lld "
      "hybrids, %lld surfaces\n",
      peak, scalpel.peak_force(), over_threshold, largest_d,
      static_cast<long long>(b.model.count(ParticleKind::Hybrid)),
      static_cast<long long>(session.statistics().surfaces));
  EXPECT_GT(session.statistics().surfaces, 0);  // it did cut, and went on inside the cut
  EXPECT_GT(b.model.count(ParticleKind::Hybrid), 0);
  EXPECT_GE(over_threshold, 1);
  EXPECT_LT(peak, 0.05);
  EXPECT_EQ(scalpel.peak_force(), peak);
  EXPECT_LT(largest_d, 0.05);  // half a spacing: no blow-up (the push moves the face 0.03)
}

TEST(PenetratingScalpel, BadSettingsNameTheField) {
  PenetrationSettings s = facing_down(1);
  s.force_threshold = 0;
  EXPECT_THROW(
      {
        try {
          validate(s);
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(), "penetration.force_threshold = 0: must be > 0");
          throw;
        }
      },
      std::invalid_argument);
  s = facing_down(1);
  s.max_angle_degrees = 90;
  EXPECT_THROW(validate(s), std::invalid_argument);
  s = facing_down(1);
  s.cutting_direction = Vec3(0, 2, 0);  // along the edge
  EXPECT_THROW(cutting_direction_at(s, BladePose{Vec3::Zero(), Vec3::UnitY()}),
               std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
