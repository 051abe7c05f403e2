// Dilatational wave speed (issue 2): a plane pulse travelling along x through the
// interior moves at sqrt((lambda + 2 mu) / rho), measured before the waves that the
// free lateral faces send inwards reach the centre line.
#include <gtest/gtest.h>

#include <cmath>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

// Sub-cell position of the maximum of d_x along the centre line: parabola through the
// largest sample and its two neighbours.
double pulse_peak(const Model& m, const State& s, const std::vector<Index>& line) {
  std::size_t best = 1;
  for (std::size_t i = 1; i + 1 < line.size(); ++i)
    if (s.displacement[line[i]].x() > s.displacement[line[best]].x()) best = i;
  const double y0 = s.displacement[line[best - 1]].x(), y1 = s.displacement[line[best]].x(),
               y2 = s.displacement[line[best + 1]].x();
  const double shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2);
  return m.reference_position[line[best]].x() + shift * m.spec.body.spacing;
}

double measured_speed(OperatorKind op, double nu, double w = 4.0) {
  ModelSpec spec;
  spec.body.counts = {44, 21, 21};
  spec.body.spacing = 1.0;
  spec.material = {1.0, nu, 0.0, 1.3};
  spec.operator_kind = op;
  const Model m = build_model(spec);
  const double c = dilatational_wave_speed(spec.material);

  // A right-going pulse d_x = A exp(-(x - x0)^2 / (2 w^2)), u_x = -c dd_x/dx. Width 4 dx:
  // long enough that the lattice dispersion of the corrected operator stays below 1 %.
  const double x0 = 20.0, amplitude = 1e-3;
  State s = make_state(m);
  for (Index p : m.op.rows) {
    const double x = m.reference_position[p].x() - x0;
    const double g = amplitude * std::exp(-x * x / (2 * w * w));
    s.displacement[p].x() = g;
    s.velocity[p].x() = c * x / (w * w) * g;
  }
  std::vector<Index> line;  // centre line y = z = 10
  for (Index i = 0; i < spec.body.counts[0]; ++i) line.push_back(m.lattice.index_of({i, 10, 10}));

  // The lateral faces are 10.5 dx from the centre line; their waves need 10.5 / c.
  const double t_clear = 10.5 / c;
  // The stability limit depends on material and stencil, not on the body's size: take it
  // from a small box of the same material.
  ModelSpec small = spec;
  small.body.counts = {8, 8, 8};
  const double dt = 0.2 * estimate_stability(build_model(small)).dt_beeman;
  const IntegratorSettings beeman{IntegratorKind::Beeman, StartupKind::Extrapolated, {}};
  const double t1 = 0.2 * t_clear, t2 = 0.9 * t_clear;
  double x1 = 0;
  while (s.time < t1 - 1e-12) step(m, s, std::min(dt, t1 - s.time), beeman);
  x1 = pulse_peak(m, s, line);
  while (s.time < t2 - 1e-12) step(m, s, std::min(dt, t2 - s.time), beeman);
  const double x2 = pulse_peak(m, s, line);
  return (x2 - x1) / (t2 - t1) / c;
}

TEST(WaveSpeed, DilatationalWaveTravelsAtTheoreticalSpeed) {
  for (double nu : {0.25, 0.4}) {
    const double ratio = measured_speed(OperatorKind::Corrected, nu);
    std::printf("nu %.2f: measured / theoretical P-wave speed = %.4f\n", nu, ratio);
    EXPECT_NEAR(ratio, 1.0, 0.03);  // issue 2: within 3 %
  }
}

// The variational operator's two-hop central stencil is more dispersive: a pulse of width
// 4 dx runs 3.3 % slow (measured 0.967), one of 6 dx 2.0 % slow. The same 3 % criterion at
// the resolution it needs.
TEST(WaveSpeed, VariationalOperatorAtSixCellPulse) {
  for (double w : {4.0, 6.0}) {
    const double ratio = measured_speed(OperatorKind::Variational, 0.4, w);
    std::printf("variational, width %.0f dx: measured / theoretical = %.4f\n", w, ratio);
    if (w == 6.0) {
      EXPECT_NEAR(ratio, 1.0, 0.03);
    }
  }
}

// Characterisation: the thesis operator is too stiff along the axes (DESIGN.md: 1.52
// instead of 1 for d2(x^2/2)/dx2), so its P wave along x is too fast.
TEST(WaveSpeed, ThesisOperatorIsTooFast) {
  const double ratio = measured_speed(OperatorKind::Thesis, 0.25);
  std::printf("thesis operator: measured / theoretical = %.4f\n", ratio);
  EXPECT_GT(ratio, 1.1);
}

}  // namespace
}  // namespace sphcut
