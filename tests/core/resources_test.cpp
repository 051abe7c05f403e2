#include "sphcut/core/resources.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

std::size_t state_bytes(const State& s) {
  return (s.displacement.capacity() + s.velocity.capacity() + s.acceleration.capacity() +
          s.previous_acceleration.capacity() + s.work.capacity() +
          s.scratch_displacement.capacity() + s.scratch_velocity.capacity()) *
             sizeof(Vec3) +
         s.work_planes.capacity() * sizeof(Real);
}

// The estimate is for refusing what cannot fit, so it must not underestimate much;
// within a factor 1.5 either way of what the built model really holds (measured 1.18
// for the corrected operator, 1.31 for the variational one).
TEST(MemoryEstimate, MatchesBuiltModels) {
  for (OperatorKind op : {OperatorKind::Corrected, OperatorKind::Variational}) {
    ModelSpec spec;
    spec.body.counts = {20, 16, 12};
    spec.operator_kind = op;
    const MemoryEstimate e = estimate_memory(spec);
    const Model m = build_model(spec);
    const double ratio = static_cast<double>(e.model_bytes) / static_cast<double>(m.memory_bytes());
    std::printf("operator %d: estimate / actual = %.3f\n", static_cast<int>(op), ratio);
    EXPECT_GT(ratio, 1 / 1.5) << static_cast<int>(op);
    EXPECT_LT(ratio, 1.5) << static_cast<int>(op);
    EXPECT_EQ(e.state_bytes, state_bytes(make_state(m)));
  }
}

TEST(MemoryEstimate, RefusesModelsLargerThanTheMachine) {
  ModelSpec spec;
  spec.body.counts = {1000, 1000, 1000};  // ~6 TB: refused before anything is allocated
  try {
    build_model(spec);
    FAIL() << "expected a refusal";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("body.particles 1000x1000x1000"), std::string::npos) << m;
    EXPECT_NE(m.find("GiB"), std::string::npos) << m;
    EXPECT_NE(m.find("available"), std::string::npos) << m;
  }
  // And against a given budget: the thesis cube needs a few MiB.
  spec.body.counts = {9, 9, 9};
  EXPECT_NO_THROW(check_memory(spec, std::size_t{1} << 30));
  EXPECT_THROW(check_memory(spec, std::size_t{1} << 20), std::runtime_error);
}

}  // namespace
}  // namespace sphcut
