#include "sphcut/core/particle_order.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/operator_test_support.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/core/shared_stencil.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

ModelSpec cube(int n, OperatorKind op) { return test_support::cuttable_cube(n, op); }

bool bitwise_equal(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

TEST(ParticleOrder, MortonOrderFillsEachOctantBeforeTheNext) {
  ModelSpec spec;
  spec.body.counts = {4, 4, 4};  // 8^3 with the two ghost layers
  const Lattice lattice = build_model(spec).lattice;
  const ParticleOrder order = morton_order(lattice);
  const Index n = lattice.particle_count();
  ASSERT_EQ(order.new_of_old.size(), static_cast<std::size_t>(n));
  for (Index p = 0; p < n; ++p) {
    ASSERT_EQ(order.old_of_new[order.new_of_old[p]], p);
  }
  // Z-order of a 2^k cube: the first 8^m indices are the cube of edge 2^m at the origin,
  // and within the first 8 x varies fastest, then y, then z.
  const Int3 dims = lattice.dims();
  for (const Index edge : {1, 2, 4, 8})
    for (Index q = 0; q < edge * edge * edge; ++q) {
      const Index p = order.old_of_new[q];
      const Index x = p % dims[0], y = (p / dims[0]) % dims[1], z = p / (dims[0] * dims[1]);
      EXPECT_LT(std::max({x, y, z}), edge) << q;
    }
  for (Index q = 0; q < 8; ++q) {
    const Index p = order.old_of_new[q];
    EXPECT_EQ(p, (q & 1) + dims[0] * ((q >> 1 & 1) + dims[1] * (q >> 2 & 1))) << q;
  }
}

// The reordered system against the reference path: the model with its stencil cleared,
// so that every row is applied by its own blocks in the order of its entries, as the
// reordered operator's rows are. Bound 0: each row's products and sums are the same
// expressions in the same order, only the particles' memory locations differ; the same
// holds for the float copy (one rounding per block either way). Through a split (the
// operator spliced in place, explicit zeros included) at step 8 and a conversion of
// particles to ghosts at step 16, after which the system is reordered again, on one and
// two threads (17^3 = 4913 rows: above parallel_threshold, so two threads split them).
TEST(ParticleOrder, MortonStepIsBitwiseTheReferencePathThroughCuts) {
  const CutSurface plane = test_support::plane_x_at(8.3, 40, 40);
  for (OperatorKind kind : {OperatorKind::Corrected, OperatorKind::Variational})
    for (bool float_blocks : {false, true})
      for (int threads : {1, 2}) {
        omp_set_num_threads(threads);
        const std::string what =
            std::string(kind == OperatorKind::Corrected ? "corrected" : "variational") +
            (float_blocks ? ", float" : ", double") + ", " + std::to_string(threads) + " thread(s)";
        Model model = build_model(cube(17, kind));
        const ParticleOrder order = morton_order(model.lattice);
        drop_stencil(model.op);
        ReorderedSystem system = reorder_system(model, order);
        State reference = make_state(model);
        const Vec3 centre = 0.5 * model.lattice.body.extent();
        for (Index p : model.op.rows)
          reference.displacement[p] = 0.01 * (model.reference_position[p] - centre);
        State reordered = to_new_order(reference, order);
        IntegratorSettings settings;
        settings.float_blocks = float_blocks;
        for (int k = 0; k < 24; ++k) {
          if (k == 8 || k == 16) {
            if (k == 8) {
              ASSERT_GT(split_along(model, plane, model.reference_position).edit.pairs_severed, 0);
            } else {
              std::vector<Index> doomed;
              for (Index p : model.op.rows)
                if (std::abs(model.reference_position[p].x() - 8.5) < 0.1 &&
                    model.reference_position[p].y() < 8)
                  doomed.push_back(p);
              ASSERT_GT(convert_to_ghosts(model, doomed).particles_converted, 0);
            }
            drop_stencil(model.op);
            system = reorder_system(model, order);
            mark_topology_change(reference);
            mark_topology_change(reordered);
          }
          step(model, reference, 0.01, settings);
          step(system, reordered, 0.01, settings);
        }
        const State back = to_old_order(reordered, order);
        EXPECT_TRUE(bitwise_equal(back.displacement, reference.displacement)) << what;
        EXPECT_TRUE(bitwise_equal(back.velocity, reference.velocity)) << what;
        EXPECT_TRUE(bitwise_equal(back.acceleration, reference.acceleration)) << what;
        EXPECT_EQ(back.step, reference.step) << what;
        double largest = 0;
        for (const Vec3& d : reference.displacement) largest = std::max(largest, d.norm());
        EXPECT_GT(largest, 0.01) << what;  // the body really moved
      }
  omp_set_num_threads(2);
}

TEST(ParticleOrder, MovingAStateThereAndBackChangesNothing) {
  const Model model = build_model(cube(5, OperatorKind::Corrected));
  State state = make_state(model);
  for (std::size_t p = 0; p < state.displacement.size(); ++p) {
    const auto x = static_cast<double>(p);
    state.displacement[p] = Vec3(x, 2.0 * x, -1.0 * x);
    state.velocity[p] = Vec3(1, x, 0.5);
  }
  state.time = 1.5;
  state.step = 7;
  state.history = 2;
  state.acceleration_valid = true;
  const ParticleOrder order = morton_order(model.lattice);
  const State there = to_new_order(state, order);
  EXPECT_FALSE(bitwise_equal(there.displacement, state.displacement));
  const State back = to_old_order(there, order);
  EXPECT_TRUE(bitwise_equal(back.displacement, state.displacement));
  EXPECT_TRUE(bitwise_equal(back.velocity, state.velocity));
  EXPECT_EQ(back.time, 1.5);
  EXPECT_EQ(back.step, 7);
  EXPECT_EQ(back.history, 2);
  EXPECT_TRUE(back.acceleration_valid);
}

TEST(ParticleOrder, RejectsANonlinearModelAndAnOrderThatIsNotAPermutation) {
  ModelSpec spec = cube(4, OperatorKind::Corrected);
  const Model linear = build_model(spec);
  ParticleOrder bad = lattice_order(linear.particle_count());
  bad.new_of_old[3] = 4;
  try {
    reorder_system(linear, bad);
    FAIL() << "accepted a repeated index";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("new_of_old[3] = 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(reorder_system(linear, lattice_order(linear.particle_count() - 1)),
               std::invalid_argument);
  ModelSpec nonlinear_spec;
  nonlinear_spec.body.counts = {4, 4, 4};
  nonlinear_spec.material.model = MaterialModel::Corotational;
  const Model nonlinear = build_model(nonlinear_spec);
  try {
    reorder_system(nonlinear, lattice_order(nonlinear.particle_count()));
    FAIL() << "accepted a nonlinear model";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("material.model"), std::string::npos) << e.what();
  }
  try {
    to_new_order(std::vector<Vec3>(3, Vec3::Zero()), lattice_order(linear.particle_count()));
    FAIL() << "accepted values of the wrong size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("values has 3 entries"), std::string::npos) << e.what();
  }
  IntegratorSettings implicit;
  implicit.kind = IntegratorKind::BackwardEuler;
  const ReorderedSystem system = reorder_system(linear, morton_order(linear.lattice));
  State state = to_new_order(make_state(linear), system.order);
  EXPECT_THROW(step(system, state, 0.01, implicit), std::invalid_argument);
}

}  // namespace
}  // namespace sphcut
