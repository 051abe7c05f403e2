#include "sphcut/core/variational_operator.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "sphcut/core/ghost_rules.hpp"
#include "sphcut/core/kernel.hpp"
#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

using Mat93 = Eigen::Matrix<Real, 9, 3>;
using Mat9 = Eigen::Matrix<Real, 9, 9>;
using Mat39 = Eigen::Matrix<Real, 3, 9>;
using Vec9 = Eigen::Matrix<Real, 9, 1>;

// psi(G) = 1/2 vec(G)^T C vec(G), vec row-major (index 3 i + j).
Mat9 elasticity_matrix(const LameParameters& l) {
  Mat9 c = Mat9::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int m = 0; m < 3; ++m)
          c(3 * i + j, 3 * k + m) =
              l.lambda * (i == j) * (k == m) + l.mu * ((i == k) * (j == m) + (i == m) * (j == k));
  return c;
}

// G r as a 3 x 9 map of vec(G).
Mat39 apply_to(const Vec3& r) {
  Mat39 m = Mat39::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, 3 * i + j) = r[j];
  return m;
}

// Rows of the operator accumulated by lattice offset: the two-hop stencil of particle t
// lies within `reach` lattice steps along each axis.
class OffsetAccumulator {
 public:
  OffsetAccumulator(const Lattice& lattice, Index reach)
      : lattice_(lattice), reach_(reach), width_(2 * reach + 1) {}
  void start(Index rows) {
    blocks_.assign(static_cast<std::size_t>(rows) * width_ * width_ * width_, Mat3::Zero());
    used_.assign(blocks_.size(), 0);
  }
  void add(Index row_slot, const Int3& from, const Int3& to, const Mat3& block) {
    const std::size_t k = slot(row_slot, from, to);
    blocks_[k] += block;
    used_[k] = 1;
  }
  // Entries of one row, in increasing column order (lattice order is column order).
  template <class F>
  void for_each(Index row_slot, const Int3& from, F&& f) const {
    for (Index dz = -reach_; dz <= reach_; ++dz)
      for (Index dy = -reach_; dy <= reach_; ++dy)
        for (Index dx = -reach_; dx <= reach_; ++dx) {
          const Int3 to{from[0] + dx, from[1] + dy, from[2] + dz};
          const std::size_t k = slot(row_slot, from, to);
          if (used_[k]) f(lattice_.index_of(to), blocks_[k]);
        }
  }

 private:
  std::size_t slot(Index row_slot, const Int3& from, const Int3& to) const {
    Index local = 0;
    for (int a = 2; a >= 0; --a) {
      const Index d = to[a] - from[a];
      if (d < -reach_ || d > reach_)
        throw std::logic_error("variational operator: offset out of reach");
      local = local * width_ + (d + reach_);
    }
    return static_cast<std::size_t>(row_slot) * width_ * width_ * width_ + local;
  }
  const Lattice& lattice_;
  Index reach_, width_;
  std::vector<Mat3> blocks_;
  std::vector<std::uint8_t> used_;
};

// The odd image of a ghost beyond fixed faces: reflected across each of them in turn,
// w_g = 2 d(p) - w_image with p the foot point on the face, so that the face holds the
// prescribed displacement and every affine field meeting it is reproduced. Unlike Eq.
// 2.23 the rule does not involve the consulting particle, which keeps the clamp a
// condition on the ghosts alone. Empty when the ghost lies beyond a stress-free face
// too (then it is left out, like the stress-free ghosts).
struct OddImage {
  Index particle;
  Real sign;
  Vec3 constant;
};
std::optional<OddImage> odd_image(const Model& model, Index ghost) {
  const Lattice& lat = model.lattice;
  Int3 g = lat.coord_of(ghost);
  Real sign = 1;
  Vec3 constant = Vec3::Zero();
  for (int axis = 0; axis < 3; ++axis) {
    const Index n = lat.body.counts[axis];
    if (g[axis] >= 0 && g[axis] < n) continue;
    const int face = g[axis] < 0 ? 2 * axis : 2 * axis + 1;
    const FaceCondition& condition = model.spec.boundaries.faces[face];
    if (condition.type != FaceType::Fixed) return std::nullopt;
    Int3 image = g;
    image[axis] = g[axis] < 0 ? -1 - g[axis] : 2 * n - 1 - g[axis];
    const Vec3 foot = 0.5 * (lat.position_of(g) + lat.position_of(image));
    constant += sign * 2.0 * condition.displacement.at(foot);
    sign = -sign;
    g = image;
  }
  if (!lat.is_material(g)) return std::nullopt;  // a body too thin for the image
  return OddImage{lat.index_of(g), sign, constant};
}

}  // namespace

CompiledOperator compile_variational_operator(const Model& model) {
  const Lattice& lat = model.lattice;
  const M5Kernel kernel(model.smoothing_length);
  const Real volume = model.particle_volume;
  const Mat9 elasticity = elasticity_matrix(model.lame);
  const Real hourglass = variational_hourglass_stiffness * model.lame.mu;
  const Real scale = -1.0 / (model.spec.material.density * volume);  // a = -dE/dw / (rho V)

  const Index n = model.particle_count();
  std::vector<Index> slot_of(n, -1);
  Index rows = 0;
  for (Index p = 0; p < n; ++p)
    if (model.kind[p] == ParticleKind::Material) slot_of[p] = rows++;
  const Index one_hop = static_cast<Index>(std::floor(kernel.support_radius() / lat.body.spacing));
  OffsetAccumulator acc(lat, 2 * one_hop);
  acc.start(rows);
  std::vector<Vec3> constant(rows, Vec3::Zero());

  struct Involved {
    Index particle;
    Mat93 p;  // d vec(G) / d w_particle
  };
  struct StencilPair {
    Vec3 r;      // xi_b - xi_c
    Vec3 g;      // gradient weight
    Real gamma;  // hourglass stiffness
    Index pair;  // in model.pairs
  };
  std::vector<StencilPair> stencil;
  std::vector<Involved> involved;
  auto local_index = [&](Index particle) {
    for (std::size_t i = 0; i < involved.size(); ++i)
      if (involved[i].particle == particle) return i;
    involved.push_back({particle, Mat93::Zero()});
    return involved.size() - 1;
  };

  for (Index c = 0; c < n; ++c) {
    if (slot_of[c] < 0) continue;
    const Vec3& xc = model.reference_position[c];
    // Stencil: material neighbours and ghosts beyond fixed faces (through their Eq. 2.23
    // rules); stress-free ghosts are left out, the free face being the energy's natural
    // boundary.
    stencil.clear();
    Real kernel_sum = volume * kernel.value(0);
    Mat3 moment = Mat3::Zero();
    for (Index e = model.pairs.offsets[c]; e < model.pairs.offsets[c + 1]; ++e) {
      const Index b = model.pairs.neighbor[e];
      if (model.kind[b] != ParticleKind::Material && !odd_image(model, b)) continue;
      const Vec3 r = model.reference_position[b] - xc;
      const Vec3 k = volume * kernel.gradient(-r);
      moment += r * k.transpose();
      kernel_sum += volume * kernel.value(r.norm());
      stencil.push_back({r, k, volume * kernel.value(r.norm()), e});
    }
    const Eigen::FullPivLU<Mat3> lu(moment);
    if (lu.rank() < 3)
      throw std::runtime_error(
          "variational operator: a particle's stencil spans fewer than 3 dimensions");
    const Mat3 correction = lu.inverse().transpose();  // g = A^T k with sum r g^T = I
    for (StencilPair& s : stencil) {
      s.g = correction * s.g;
      s.gamma = hourglass * volume * (s.gamma / kernel_sum) / s.r.squaredNorm();
    }

    // Delta w_b = w_b|c - w_c = sum over unknowns D_bu w_u + pair constant, and
    // vec(G_c) = sum_u P_u w_u + q. The rules of fixed-face ghosts are multiples of the
    // identity (Eq. 2.23), so D_bu = s I.
    involved.clear();
    Vec9 q = Vec9::Zero();
    Mat9 w_matrix = volume * elasticity;
    std::vector<Vec3> pair_constant(stencil.size(), Vec3::Zero());
    std::vector<std::vector<std::pair<std::size_t, Real>>> d(stencil.size());  // D_bu = s I
    for (std::size_t si = 0; si < stencil.size(); ++si) {
      const StencilPair& s = stencil[si];
      d[si].push_back({local_index(c), -1.0});
      const Index b = model.pairs.neighbor[s.pair];
      if (model.kind[b] == ParticleKind::Material) {
        d[si].push_back({local_index(b), 1.0});
      } else {
        const OddImage image = *odd_image(model, b);
        d[si].push_back({local_index(image.particle), image.sign});
        pair_constant[si] = image.constant;
      }
      for (const auto& [u, sign] : d[si])
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) involved[u].p(3 * i + j, i) += sign * s.g[j];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) q(3 * i + j) += s.g[j] * pair_constant[si][i];
      const Mat39 r = apply_to(s.r);
      w_matrix += s.gamma * r.transpose() * r;
    }

    // E_c = 1/2 vec(G)^T V C vec(G) + 1/2 sum_b gamma |Delta w_b - R_b vec(G)|^2; blocks
    // (t, u) of its Hessian: P_t^T W P_u - P_t^T Y_u - Y_t^T P_u + Z_tu.
    const std::size_t m = involved.size();
    std::vector<Mat93> y(m, Mat93::Zero());                          // sum_b gamma R_b^T D_bu
    std::vector<std::vector<Real>> z(m, std::vector<Real>(m, 0.0));  // sum_b gamma D_bt D_bu
    std::vector<Vec3> z_constant(m, Vec3::Zero());                   // sum_b gamma D_bt^T e_b
    Vec9 y_constant = Vec9::Zero();                                  // sum_b gamma R_b^T e_b
    for (std::size_t si = 0; si < stencil.size(); ++si) {
      const StencilPair& s = stencil[si];
      const Mat39 r = apply_to(s.r);
      for (const auto& [u, su] : d[si]) {
        y[u] += s.gamma * su * r.transpose();
        z_constant[u] += s.gamma * su * pair_constant[si];
        for (const auto& [t, st] : d[si]) z[t][u] += s.gamma * st * su;
      }
      y_constant += s.gamma * r.transpose() * pair_constant[si];
    }
    // Constant part of dE/dw_t: P_t^T (W q - y_c) - Y_t^T q + z_t.
    const Vec9 wq = w_matrix * q - y_constant;
    std::vector<Mat93> wp(m);
    for (std::size_t u = 0; u < m; ++u) wp[u] = w_matrix * involved[u].p;
    for (std::size_t t = 0; t < m; ++t) {
      const Index row_particle = involved[t].particle;
      const Index row = slot_of[row_particle];
      const Int3 from = lat.coord_of(row_particle);
      const Mat93& pt = involved[t].p;
      for (std::size_t u = 0; u < m; ++u) {
        const Mat3 block = pt.transpose() * wp[u] - pt.transpose() * y[u] -
                           y[t].transpose() * involved[u].p + z[t][u] * Mat3::Identity();
        acc.add(row, from, lat.coord_of(involved[u].particle), scale * block);
      }
      constant[row] += scale * (pt.transpose() * wq - y[t].transpose() * q + z_constant[t]);
    }
  }

  CompiledOperator op;
  op.offsets.push_back(0);
  for (Index p = 0; p < n; ++p) {
    if (slot_of[p] < 0) continue;
    op.rows.push_back(p);
    acc.for_each(slot_of[p], lat.coord_of(p), [&](Index column, const Mat3& block) {
      op.columns.push_back(column);
      op.blocks.push_back(block);
    });
    op.offsets.push_back(static_cast<Index>(op.columns.size()));
    op.constant.push_back(constant[slot_of[p]] + model.spec.gravity);
  }
  return op;
}

}  // namespace sphcut
