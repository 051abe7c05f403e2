// A cantilever under its own weight, the classic bending check that no issue lists: a
// bar of length L = 20 and square section h = 2, clamped at x = 0, loaded by gravity
// rho g = 1e-5 along -z. Timoshenko beam theory gives the deflection at the particles
// of the free end, x = L - dx/2:
//   w(x) = q / (24 E I) x^2 (6 L^2 - 4 L x + x^2) + q (L x - x^2/2) / (kappa G A),
// with q = rho g A, I = h^4 / 12, kappa = 5/6. The static equilibrium K d + c = 0 of the
// compiled operator is solved directly (the bending mode is too slow to damp out in a
// test), so this checks the operator and its boundaries, not the integrator.
#include <gtest/gtest.h>

#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <cstdio>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

struct Deflection {
  double measured;
  double theory;
};

Deflection cantilever(OperatorKind op, StressFreeRule rule, double nu, int refinement) {
  ModelSpec s;
  s.body.counts = {40 * refinement, 4 * refinement, 4 * refinement};
  s.body.spacing = 0.5 / refinement;
  s.material = {1.0, nu, 0.0, 1.0};
  s.operator_kind = op;
  s.boundaries.stress_free_rule = rule;
  s.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  const double rho_g = 1e-5;
  s.gravity = Vec3(0, 0, -rho_g);
  const Model m = build_model(s);

  const Index n = m.op.row_count();
  std::vector<Index> column_of(m.particle_count(), -1);
  for (Index r = 0; r < n; ++r) column_of[m.op.rows[r]] = r;
  std::vector<Eigen::Triplet<double>> entries;
  Eigen::VectorXd rhs(3 * n);
  for (Index r = 0; r < n; ++r) {
    for (Index e = m.op.offsets[r]; e < m.op.offsets[r + 1]; ++e)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          entries.emplace_back(3 * r + i, 3 * column_of[m.op.columns[e]] + j,
                               -entry_block(m.op, r, e)(i, j));
    rhs.segment<3>(3 * r) = m.op.constant[r];
  }
  Eigen::SparseMatrix<double> k(3 * n, 3 * n);  // -K (not symmetric for the strong forms)
  k.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(k);
  EXPECT_EQ(lu.info(), Eigen::Success);
  const Eigen::VectorXd d = lu.solve(rhs);

  double sum = 0;
  int count = 0;
  for (Index r = 0; r < n; ++r)
    if (m.lattice.coord_of(m.op.rows[r])[0] == s.body.counts[0] - 1) {
      sum += d[3 * r + 2];
      ++count;
    }
  const double length = 20, h = 2, x = length - 0.5 * s.body.spacing, e = 1;
  const double inertia_per_area = h * h / 12, shear = e / (2 * (1 + nu));
  const double bending =
      rho_g / (24 * e * inertia_per_area) * x * x * (6 * length * length - 4 * length * x + x * x);
  const double timoshenko = bending + rho_g * (length * x - 0.5 * x * x) / (5.0 / 6 * shear);
  return {-sum / count, timoshenko};
}

// Measured: +15.3 % with 4 particles across the section, +3.4 % with 8 (nu = 0.3): the
// error falls 4.5x per halving of dx. Tolerances: 20 % and 5 %, and a fall of at least 3x.
TEST(Cantilever, VariationalOperatorConvergesToBeamTheory) {
  {
    const double nu = 0.3;
    const Deflection coarse =
        cantilever(OperatorKind::Variational, StressFreeRule::TractionFree, nu, 1);
    const Deflection fine =
        cantilever(OperatorKind::Variational, StressFreeRule::TractionFree, nu, 2);
    const double e1 = coarse.measured / coarse.theory - 1, e2 = fine.measured / fine.theory - 1;
    std::printf("nu %.1f: tip deflection %.5f / %.5f (%+.1f %%), fine %.5f / %.5f (%+.1f %%)\n", nu,
                coarse.measured, coarse.theory, 100 * e1, fine.measured, fine.theory, 100 * e2);
    EXPECT_LT(std::abs(e1), 0.20);
    EXPECT_LT(std::abs(e2), 0.05);
    EXPECT_GT(std::abs(e1) / std::abs(e2), 3.0);
  }
}

// Characterisation: the thesis copy rule enforces dd/dn = 0 on the free faces, which
// forbids the rotation of the cross-sections that bending needs: the beam is two orders
// of magnitude too stiff (measured 0.0052 instead of 0.596).
TEST(Cantilever, CopyRuleSuppressesBending) {
  const Deflection d = cantilever(OperatorKind::Corrected, StressFreeRule::Copy, 0.3, 1);
  std::printf("copy rule: tip deflection %.5f / %.5f\n", d.measured, d.theory);
  EXPECT_LT(d.measured, 0.02 * d.theory);
}

}  // namespace
}  // namespace sphcut
