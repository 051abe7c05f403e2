// Kelvin-Voigt free decay of a bar's fundamental mode (issue 2). A bar clamped at both
// ends with nu = 0 has the exact longitudinal mode d_x = A sin(pi x / L) (with nu = 0 the
// free lateral faces carry no traction in it), stiffness k = (pi / L)^2 E / rho. Since
// the damping acts on w = d + T u, the mode obeys q'' + T k q' + k q = 0: it decays at
// rate T k / 2 and oscillates at sqrt(k - (T k / 2)^2).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {
namespace {

struct Decay {
  double frequency;
  double decay_rate;
};

// Fits log|q| at successive extrema (decay) and the spacing of zero crossings (frequency).
Decay measure(StressFreeRule rule, OperatorKind op, double relaxation_time) {
  ModelSpec spec;
  spec.body.counts = {24, 4, 4};
  spec.body.spacing = 1.0;
  spec.material = {1.0, 0.0, relaxation_time, 1.0};
  spec.boundaries.stress_free_rule = rule;
  spec.operator_kind = op;
  spec.boundaries.faces[static_cast<int>(Face::MinusX)].type = FaceType::Fixed;
  spec.boundaries.faces[static_cast<int>(Face::PlusX)].type = FaceType::Fixed;
  const Model m = build_model(spec);
  const double length = spec.body.extent().x();
  State s = make_state(m);
  for (Index p : m.op.rows)
    s.displacement[p].x() =
        0.01 * std::sin(std::numbers::pi * m.reference_position[p].x() / length);
  const Index probe = m.lattice.index_of({12, 2, 2});

  const double dt = 0.5 * estimate_stability(m).dt_beeman;
  const IntegratorSettings beeman{IntegratorKind::Beeman, StartupKind::Extrapolated, {}};
  std::vector<double> crossings, extremum_times, extremum_values;
  double q_prev = s.displacement[probe].x(), q_prev2 = q_prev;
  const int steps = static_cast<int>(160.0 / dt);  // about three periods
  for (int i = 0; i < steps; ++i) {
    step(m, s, dt, beeman);
    const double q = s.displacement[probe].x();
    if ((q_prev > 0) != (q > 0)) crossings.push_back(s.time - dt * q / (q - q_prev));
    if (i > 1 && std::abs(q_prev) > std::abs(q) && std::abs(q_prev) > std::abs(q_prev2)) {
      // Parabola through the three samples around the extremum.
      const double denom = q_prev2 - 2 * q_prev + q;
      const double shift = 0.5 * (q_prev2 - q) / denom;
      extremum_times.push_back(s.time - dt + shift * dt);
      extremum_values.push_back(std::log(std::abs(q_prev - 0.25 * (q_prev2 - q) * shift)));
    }
    q_prev2 = q_prev;
    q_prev = q;
  }
  const std::size_t nc = crossings.size();
  const double half_period = (crossings[nc - 1] - crossings[0]) / static_cast<double>(nc - 1);
  // Least-squares slope of log|extremum| against time.
  double st = 0, sv = 0, stt = 0, stv = 0;
  const double ne = static_cast<double>(extremum_times.size());
  for (std::size_t i = 0; i < extremum_times.size(); ++i) {
    st += extremum_times[i];
    sv += extremum_values[i];
    stt += extremum_times[i] * extremum_times[i];
    stv += extremum_times[i] * extremum_values[i];
  }
  return {std::numbers::pi / half_period, -(ne * stv - st * sv) / (ne * stt - st * st)};
}

TEST(KelvinVoigtDecay, FundamentalModeFrequencyAndDecayMatchTheory) {
  const std::pair<StressFreeRule, OperatorKind> cases[] = {
      {StressFreeRule::TractionFree, OperatorKind::Corrected},
      {StressFreeRule::Copy, OperatorKind::Corrected},
      {StressFreeRule::TractionFree, OperatorKind::Variational}};
  for (const auto& [rule, op] : cases) {
    const double t = 2.0, length = 24.0;
    const double k = std::pow(std::numbers::pi / length, 2);  // E / rho = 1
    const double rate = 0.5 * t * k, frequency = std::sqrt(k - rate * rate);
    const Decay d = measure(rule, op, t);
    std::printf("frequency %.5f (theory %.5f), decay rate %.5f (theory %.5f)\n", d.frequency,
                frequency, d.decay_rate, rate);
    EXPECT_NEAR(d.frequency / frequency, 1.0, 0.05);  // issue 2: within 5 %
    EXPECT_NEAR(d.decay_rate / rate, 1.0, 0.05);
  }
}

}  // namespace
}  // namespace sphcut
