#include "sphcut/core/material.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace sphcut {
namespace {

[[noreturn]] void reject(const char* field, Real value, const char* requirement) {
  std::ostringstream message;
  message << field << " = " << value << ": " << requirement;
  throw std::invalid_argument(message.str());
}

}  // namespace

void validate(const Material& m) {
  if (!std::isfinite(m.youngs_modulus) || m.youngs_modulus <= 0)
    reject("youngs_modulus", m.youngs_modulus, "Young's modulus E must be > 0");
  if (!std::isfinite(m.poisson_ratio) || m.poisson_ratio >= 0.5)
    reject("poisson_ratio", m.poisson_ratio,
           "Poisson's ratio must be < 0.5 (0.5 is incompressible: lambda would be infinite)");
  if (m.poisson_ratio <= -1)
    reject("poisson_ratio", m.poisson_ratio, "Poisson's ratio must be > -1");
  if (!std::isfinite(m.relaxation_time) || m.relaxation_time < 0)
    reject("relaxation_time", m.relaxation_time, "relaxation time T must be >= 0");
  if (!std::isfinite(m.density) || m.density <= 0)
    reject("density", m.density, "density must be > 0");
}

const char* material_model_name(MaterialModel model) {
  switch (model) {
    case MaterialModel::Linear:
      return "linear";
    case MaterialModel::Corotational:
      return "corotational";
    case MaterialModel::NeoHookean:
      return "neo_hookean";
  }
  return "unknown";
}

LameParameters lame_parameters(const Material& m) {
  const Real e = m.youngs_modulus, nu = m.poisson_ratio;
  return {nu * e / ((1 - 2 * nu) * (1 + nu)), e / (2 * (1 + nu))};
}

Real dilatational_wave_speed(const Material& m) {
  const LameParameters l = lame_parameters(m);
  return std::sqrt((l.lambda + 2 * l.mu) / m.density);
}

}  // namespace sphcut
