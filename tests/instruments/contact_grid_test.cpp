#include "sphcut/instruments/contact_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sphcut/core/clamp.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/instruments/instrument.hpp"

namespace sphcut {
namespace {

// A 12 x 10 x 8 block of spacing 0.1, bent and sheared (a smooth displacement up to about
// 1.5 spacings) so that current positions are off the lattice, and one particle flung far
// (it makes the grid's bounding box huge, so the cells grow: the search must stay exact).
struct Deformed {
  Model model;
  State state;
};
Deformed deformed() {
  ModelSpec s;
  s.body.counts = {12, 10, 8};
  s.body.spacing = 0.1;
  Deformed d{build_model(s), {}};
  d.state = make_state(d.model);
  for (Index p : d.model.op.rows) {
    const Vec3& xi = d.model.reference_position[p];
    d.state.displacement[p] = Vec3(0.15 * std::sin(3 * xi.z() + xi.y()), 0.1 * xi.x() * xi.z(),
                                   -0.12 * std::cos(2 * xi.x()) * xi.y());
  }
  d.state.displacement[d.model.op.rows[7]] = Vec3(1e4, -3e3, 5e3);
  return d;
}

// The brute-force set of particles whose position lies in the box [lo, hi].
std::vector<Index> inside_box(const Deformed& d, const Vec3& lo, const Vec3& hi) {
  std::vector<Index> out;
  for (Index p : d.model.op.rows) {
    const Vec3 x = d.model.reference_position[p] + d.state.displacement[p];
    if ((x.array() >= lo.array()).all() && (x.array() <= hi.array()).all()) out.push_back(p);
  }
  return out;
}

// Candidates are a superset of the box's particles, in increasing order, for boxes inside,
// across and outside the body, at the lattice's cell and at a coarser one.
TEST(ContactGrid, CandidatesContainEveryParticleOfTheBoxInIncreasingOrder) {
  const Deformed d = deformed();
  for (const Real cell : {0.0, 0.25}) {
    ContactGrid grid;
    grid.build(d.model, d.state, cell);
    EXPECT_GT(grid.cell_count(), 0);
    EXPECT_LE(grid.cell_count(), 8 * d.model.op.row_count() + 1);  // the flung particle
    std::vector<Index> candidates;
    for (const auto& [lo, hi] : std::vector<std::pair<Vec3, Vec3>>{
             {Vec3(0.3, 0.3, 0.3), Vec3(0.5, 0.45, 0.6)},
             {Vec3(-1, -1, -1), Vec3(0.2, 2, 0.1)},
             {Vec3(-5, -5, -5), Vec3(-4, -4, -4)},
             {Vec3(9e3, -4e3, 4e3), Vec3(1.1e4, -2e3, 6e3)},  // the flung particle alone
             {Vec3(-1e5, -1e5, -1e5), Vec3(1e5, 1e5, 1e5)}}) {
      grid.candidates(lo, hi, candidates);
      EXPECT_TRUE(std::is_sorted(candidates.begin(), candidates.end()));
      for (Index p : inside_box(d, lo, hi))
        EXPECT_TRUE(std::binary_search(candidates.begin(), candidates.end(), p))
            << "particle " << p << " missed in [" << lo.transpose() << "], [" << hi.transpose()
            << "]";
    }
  }
}

// The probe's search through the grid finds exactly the brute-force contacts, the same
// offsets bit for bit and the same indentation, and the step that follows gives the same
// reaction bit for bit, for spheres and capsules inside, across and outside the body.
TEST(ContactGrid, ProbeSearchFindsExactlyTheBruteForceContacts) {
  const Deformed d = deformed();
  ContactGrid grid;
  grid.build(d.model, d.state);
  int compared = 0;
  for (const Capsule& shape : {Capsule{Vec3(0.6, 0.5, 0.8), Vec3(0.6, 0.5, 0.8), 0.2},
                               Capsule{Vec3(-0.2, 0.3, 0.4), Vec3(1.4, 0.6, 0.3), 0.12},
                               Capsule{Vec3(0.1, -0.3, 0.0), Vec3(0.1, 1.3, 0.9), 0.05},
                               Capsule{Vec3(5, 5, 5), Vec3(6, 5, 5), 0.3}}) {
    InstrumentPath path;
    path.affine = {AffineKeyframe{0, {}}, AffineKeyframe{1, {}}};
    path.affine[1].field.offset = Vec3(0.05, -0.02, -0.1);
    BluntProbe brute(shape, path), fast(shape, path);
    brute.update(d.model, d.state, 0.5);
    fast.update(d.model, d.state, 0.5, grid);
    EXPECT_EQ(fast.held().particles, brute.held().particles);
    ASSERT_EQ(fast.held().offset.size(), brute.held().offset.size());
    for (std::size_t k = 0; k < brute.held().offset.size(); ++k)
      EXPECT_TRUE((fast.held().offset[k].array() == brute.held().offset[k].array()).all());
    EXPECT_EQ(fast.indentation(), brute.indentation());
    EXPECT_EQ(fast.changed(), brute.changed());
    if (brute.held().particles.empty()) continue;
    ++compared;
    // A second search holds on to the first's contacts and adds the same new ones.
    brute.update(d.model, d.state, 0.7);
    fast.update(d.model, d.state, 0.7, grid);
    EXPECT_EQ(fast.held().particles, brute.held().particles);
  }
  EXPECT_EQ(compared, 3);  // the fourth capsule is outside the body

  // The same forces: a step of the (unflung) block with each probe.
  Deformed a = deformed(), b = deformed();
  a.state.displacement[a.model.op.rows[7]] = b.state.displacement[b.model.op.rows[7]] =
      Vec3::Zero();
  InstrumentPath still;
  const Capsule ball{Vec3(0.6, 0.5, 0.8), Vec3(0.6, 0.5, 0.8), 0.2};
  BluntProbe brute(ball, still), fast(ball, still);
  ContactGrid g;
  g.build(b.model, b.state);
  brute.update(a.model, a.state, 0.01);
  fast.update(b.model, b.state, 0.01, g);
  ClampWorkspace wa, wb;
  step_with_clamps(a.model, {brute.held()}, a.state, 0.001, {}, wa);
  step_with_clamps(b.model, {fast.held()}, b.state, 0.001, {}, wb);
  const Vec3 fa = brute.reaction(a.model, a.state), fb = fast.reaction(b.model, b.state);
  EXPECT_NE(fa.norm(), 0.0);
  EXPECT_TRUE((fa.array() == fb.array()).all()) << fa.transpose() << " vs " << fb.transpose();
  EXPECT_EQ(a.state.displacement, b.state.displacement);
}

// A grid kept with a skin (refresh) while the particles move less than the skin finds the
// same contacts as the brute force on the moved positions; a particle moved past the skin,
// or a topology change, makes refresh build it again.
TEST(ContactGrid, GridKeptWithinItsSkinFindsExactlyTheBruteForceContacts) {
  Deformed d = deformed();
  d.state.acceleration_valid = true;  // stepped already: no topology change pending
  ContactGrid grid;
  const Real skin = 0.05;
  EXPECT_TRUE(grid.refresh(d.model, d.state, 0, skin));  // the first time: builds
  EXPECT_FALSE(grid.refresh(d.model, d.state, 0, skin));
  // Every particle moved by up to 0.045 per coordinate (a deterministic pattern), inside
  // the skin of 0.05.
  for (Index p : d.model.op.rows) {
    const Real k = static_cast<Real>(p);
    d.state.displacement[p] +=
        0.045 * Vec3(std::sin(1.3 * k), std::cos(0.7 * k), std::sin(2.1 * k));
  }
  EXPECT_FALSE(grid.refresh(d.model, d.state));
  EXPECT_EQ(grid.builds(), 1);
  InstrumentPath still;
  for (const Capsule& shape : {Capsule{Vec3(0.6, 0.5, 0.8), Vec3(0.6, 0.5, 0.8), 0.2},
                               Capsule{Vec3(-0.2, 0.3, 0.4), Vec3(1.4, 0.6, 0.3), 0.12}}) {
    BluntProbe brute(shape, still), fast(shape, still);
    brute.update(d.model, d.state, 0);
    fast.update(d.model, d.state, 0, grid);
    EXPECT_FALSE(brute.held().particles.empty());
    EXPECT_EQ(fast.held().particles, brute.held().particles);
    EXPECT_EQ(fast.indentation(), brute.indentation());
  }
  d.state.displacement[d.model.op.rows[100]].x() += 0.06;  // past the skin
  EXPECT_TRUE(grid.refresh(d.model, d.state));
  EXPECT_FALSE(grid.refresh(d.model, d.state));
  d.state.acceleration_valid = false;  // as after a cut
  EXPECT_TRUE(grid.refresh(d.model, d.state));
  EXPECT_EQ(grid.builds(), 3);
  EXPECT_EQ(grid.skin(), skin);
}

TEST(ContactGrid, NegativeCellIsRefused) {
  const Deformed d = deformed();
  ContactGrid grid;
  EXPECT_THROW(grid.build(d.model, d.state, -1), std::invalid_argument);
  EXPECT_THROW(grid.build(d.model, d.state, 0, -0.1), std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
