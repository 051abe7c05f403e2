#include "sphcut/core/resources.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "sphcut/core/kernel.hpp"

namespace sphcut {
namespace {

// Lattice offsets within the kernel support: the neighbours of an interior particle.
std::size_t stencil_size(Real ratio, Index reach) {
  std::size_t count = 0;
  const Real support2 = (2.5 * ratio) * (2.5 * ratio);
  for (Index k = -reach; k <= reach; ++k)
    for (Index j = -reach; j <= reach; ++j)
      for (Index i = -reach; i <= reach; ++i)
        if ((i || j || k) && static_cast<Real>(i * i + j * j + k * k) < support2) ++count;
  return count;
}

}  // namespace

MemoryEstimate estimate_memory(const ModelSpec& spec) {
  const Index layers = ghost_layers_for(spec.smoothing_ratio);
  std::size_t total = 1, material = 1;
  for (Index c : spec.body.counts) {
    total *= static_cast<std::size_t>(c + 2 * layers);
    material *= static_cast<std::size_t>(c);
  }
  const std::size_t ghosts = total - material;
  const std::size_t stencil = stencil_size(spec.smoothing_ratio, layers);

  // A traction-free ghost rule references its 3x3x3 block plus the mirror particle.
  const std::size_t rule_bytes = 29 * sizeof(SourceTerm) + sizeof(Vec3) + sizeof(Index);
  // Compiled rows: the stencil plus the columns that ghost rules fold in (measured 30 of
  // 27 at 46^3); the variational operator spans two hops (measured 115 at 46^3).
  const bool variational = spec.operator_kind == OperatorKind::Variational;
  // Per pair: gradient weight, neighbour and rule indices, and the Navier block that only
  // the strong-form operators compile.
  const std::size_t pair_bytes =
      (variational ? 0 : sizeof(Mat3)) + sizeof(Vec3) + 2 * sizeof(Index);
  // Two hops reach twice the largest lattice offset of the stencil along each axis.
  const std::size_t reach = static_cast<std::size_t>(std::floor(2.5 * spec.smoothing_ratio));
  const std::size_t two_hop = (4 * reach + 1) * (4 * reach + 1) * (4 * reach + 1) - 1;
  const std::size_t row_entries = variational ? two_hop : stencil + 4;
  // The operator stores blocks only for the rows that are neither the stencil's nor a
  // class's (compiled_operator.hpp). A face's rows at one depth share a pattern, and so do an
  // edge's; the corners' rows remain (measured 56 rows of the corrected operator and 64 of
  // the variational one, from 12^3 to 46^3). A cut adds its own rows to these.
  const std::size_t corner = 2 * reach;
  const std::size_t stored_rows = std::min(material, 8 * corner * corner * corner);
  MemoryEstimate e;
  e.model_bytes = material * stencil * pair_bytes + ghosts * rule_bytes +
                  material * row_entries * sizeof(Index) +
                  stored_rows * row_entries * sizeof(Mat3) +
                  total * (sizeof(Vec3) + sizeof(ParticleKind) + 2 * sizeof(Index));
  // Seven Vec3 arrays and the fused step's planes of w (State).
  e.state_bytes = 8 * sizeof(Vec3) * total;
  // Set-up holds the neighbour lists, every row's blocks before the shared ones are
  // dropped and, for the variational operator, a dense accumulator of the two-hop rows as
  // large as the rows themselves.
  const std::size_t transient = material * stencil * sizeof(Index) +
                                material * row_entries * sizeof(Mat3) +
                                (variational ? material * row_entries * 80 : 0);
  e.peak_bytes = e.model_bytes + e.state_bytes + transient;
  return e;
}

std::optional<std::size_t> available_memory_bytes() {
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  std::size_t kib = 0;
  std::string unit;
  while (meminfo >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib * 1024;
  return std::nullopt;
}

void check_memory(const ModelSpec& spec, std::optional<std::size_t> available) {
  if (!available) return;
  const MemoryEstimate e = estimate_memory(spec);
  if (e.peak_bytes <= *available) return;
  const double gib = 1.0 / (1024.0 * 1024.0 * 1024.0);
  std::ostringstream m;
  m.precision(3);
  m << "body.particles " << spec.body.counts[0] << "x" << spec.body.counts[1] << "x"
    << spec.body.counts[2] << ": the model needs an estimated "
    << static_cast<double>(e.peak_bytes) * gib << " GiB (model "
    << static_cast<double>(e.model_bytes) * gib << " GiB, state "
    << static_cast<double>(e.state_bytes) * gib << " GiB, set-up peak included), more than the "
    << static_cast<double>(*available) * gib
    << " GiB this machine has available; use a coarser spacing or a smaller body";
  throw std::runtime_error(m.str());
}

}  // namespace sphcut
