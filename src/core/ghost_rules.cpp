#include "sphcut/core/ghost_rules.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <limits>

namespace sphcut {
namespace {

struct OutsideFace {
  int face;
  Real plane;  // coordinate of the face along its axis
};

std::vector<OutsideFace> faces_beyond(const Lattice& lattice, const Int3& ghost) {
  std::vector<OutsideFace> out;
  const Vec3 lo = lattice.body.origin, hi = lo + lattice.body.extent();
  for (int axis = 0; axis < 3; ++axis) {
    if (ghost[axis] < 0) out.push_back({2 * axis, lo[axis]});
    if (ghost[axis] >= lattice.body.counts[axis]) out.push_back({2 * axis + 1, hi[axis]});
  }
  return out;
}

bool is_fixed(const GhostRuleContext& c, const OutsideFace& f) {
  return c.boundaries.faces[f.face].type == FaceType::Fixed;
}

// Eq. 2.23 along the line from the consultant a to the ghost g: with p the point where it
// first crosses a fixed face, at parameter t in (0, 1], w_g = w_a + (d(p) - w_a) / t.
// Exact for any affine field that matches the prescribed displacement.
void linear_extrapolation(const GhostRuleContext& c, const std::vector<OutsideFace>& faces,
                          const Int3& ghost, const Int3& consultant,
                          std::vector<SourceTerm>& terms, Vec3& constant) {
  const Vec3 xg = c.lattice.position_of(ghost), xa = c.lattice.position_of(consultant);
  Real t_first = std::numeric_limits<Real>::infinity();
  int face_first = -1;
  for (const OutsideFace& f : faces) {
    if (!is_fixed(c, f)) continue;
    const int axis = face_axis(f.face);
    const Real t = (f.plane - xa[axis]) / (xg[axis] - xa[axis]);
    if (t < t_first) {
      t_first = t;
      face_first = f.face;
    }
  }
  const Vec3 p = xa + t_first * (xg - xa);
  const Vec3 prescribed = c.boundaries.faces[face_first].displacement.at(p);
  terms.push_back({c.lattice.index_of(consultant), (1.0 - 1.0 / t_first) * Mat3::Identity()});
  constant = prescribed / t_first;
}

// The traction-free rule: an affine field w(xi) = w0 + G (xi - xi_s) fitted by least squares
// to the material particles of the 3x3x3 block around the linked particle s, subject to
// sigma(G) n = 0 on every stress-free face the ghost lies beyond and w(p) = d(p) on every
// fixed one (p the ghost's foot point). The ghost sees w(xi_g): an affine combination of
// the block's values, exact whenever the material's field is affine and satisfies the
// conditions. Solved once per ghost through the KKT system (pseudo-inverse, because at
// edges the shear conditions of two faces coincide).
void traction_free_fit(const GhostRuleContext& c, const std::vector<OutsideFace>& faces,
                       const Int3& ghost, std::vector<SourceTerm>& terms, Vec3& constant) {
  const Lattice& lat = c.lattice;
  const Real dx = lat.body.spacing;
  const Int3 s = nearest_material_coord(lat, ghost);
  const Vec3 xs = lat.position_of(s);

  std::vector<Int3> data;
  for (Index k = -1; k <= 1; ++k)
    for (Index j = -1; j <= 1; ++j)
      for (Index i = -1; i <= 1; ++i) {
        const Int3 q{s[0] + i, s[1] + j, s[2] + k};
        if (lat.is_material(q)) data.push_back(q);
      }

  // Unknowns theta = (w0, G row-major) with G in units of the spacing.
  constexpr int unknowns = 12;
  const int n = static_cast<int>(data.size());
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3 * n, unknowns);
  for (int j = 0; j < n; ++j) {
    const Vec3 offset = (lat.position_of(data[j]) - xs) / dx;
    for (int i = 0; i < 3; ++i) {
      a(3 * j + i, i) = 1;
      for (int k = 0; k < 3; ++k) a(3 * j + i, 3 + 3 * i + k) = offset[k];
    }
  }

  std::vector<Eigen::Matrix<Real, 1, unknowns>> rows;
  std::vector<Real> values;
  const Real modulus = c.lame.lambda + 2 * c.lame.mu;  // scales the traction rows to O(1)
  const Vec3 xg = lat.position_of(ghost);
  for (const OutsideFace& f : faces) {
    const int axis = face_axis(f.face);
    if (is_fixed(c, f)) {
      Vec3 foot = xg;
      foot[axis] = f.plane;
      const Vec3 offset = (foot - xs) / dx;
      const Vec3 prescribed = c.boundaries.faces[f.face].displacement.at(foot);
      for (int i = 0; i < 3; ++i) {
        Eigen::Matrix<Real, 1, unknowns> row = Eigen::Matrix<Real, 1, unknowns>::Zero();
        row(i) = 1;
        for (int k = 0; k < 3; ++k) row(3 + 3 * i + k) = offset[k];
        rows.push_back(row);
        values.push_back(prescribed[i]);
      }
    } else {
      // (sigma e_axis)_i = lambda tr(G) delta_i,axis + mu (G_i,axis + G_axis,i) = 0
      for (int i = 0; i < 3; ++i) {
        Eigen::Matrix<Real, 1, unknowns> row = Eigen::Matrix<Real, 1, unknowns>::Zero();
        if (i == axis)
          for (int k = 0; k < 3; ++k) row(3 + 4 * k) += c.lame.lambda / modulus;
        row(3 + 3 * i + axis) += c.lame.mu / modulus;
        row(3 + 3 * axis + i) += c.lame.mu / modulus;
        rows.push_back(row);
        values.push_back(0);
      }
    }
  }

  const int m = static_cast<int>(rows.size());
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(unknowns + m, unknowns + m);
  kkt.topLeftCorner(unknowns, unknowns) = 2 * a.transpose() * a;
  for (int r = 0; r < m; ++r) {
    kkt.block(unknowns + r, 0, 1, unknowns) = rows[r];
    kkt.block(0, unknowns + r, unknowns, 1) = rows[r].transpose();
  }
  const Eigen::MatrixXd inverse = kkt.completeOrthogonalDecomposition().pseudoInverse();

  // w_g = E theta, E evaluating the affine field at the ghost.
  Eigen::Matrix<Real, 3, unknowns> evaluate = Eigen::Matrix<Real, 3, unknowns>::Zero();
  const Vec3 offset_g = (xg - xs) / dx;
  for (int i = 0; i < 3; ++i) {
    evaluate(i, i) = 1;
    for (int k = 0; k < 3; ++k) evaluate(i, 3 + 3 * i + k) = offset_g[k];
  }
  const Eigen::MatrixXd from_data =
      evaluate * inverse.topLeftCorner(unknowns, unknowns) * 2 * a.transpose();
  Eigen::VectorXd rhs_constraints(m);
  for (int r = 0; r < m; ++r) rhs_constraints[r] = values[r];
  constant = evaluate * inverse.topRightCorner(unknowns, m) * rhs_constraints;
  for (int j = 0; j < n; ++j)
    terms.push_back({lat.index_of(data[j]), from_data.block(0, 3 * j, 3, 3)});
}

}  // namespace

Int3 nearest_material_coord(const Lattice& lattice, const Int3& ghost) {
  Int3 s;
  for (int axis = 0; axis < 3; ++axis)
    s[axis] = std::clamp<Index>(ghost[axis], 0, lattice.body.counts[axis] - 1);
  return s;
}

bool rule_depends_on_consultant(const GhostRuleContext& c, const Int3& ghost) {
  const std::vector<OutsideFace> faces = faces_beyond(c.lattice, ghost);
  const bool any_fixed = std::any_of(faces.begin(), faces.end(),
                                     [&](const OutsideFace& f) { return is_fixed(c, f); });
  const bool all_fixed = std::all_of(faces.begin(), faces.end(),
                                     [&](const OutsideFace& f) { return is_fixed(c, f); });
  if (c.boundaries.stress_free_rule == StressFreeRule::Copy) return any_fixed;
  return all_fixed;
}

void ghost_rule(const GhostRuleContext& c, const Int3& ghost, const Int3& consultant,
                std::vector<SourceTerm>& terms, Vec3& constant) {
  terms.clear();
  constant = Vec3::Zero();
  const std::vector<OutsideFace> faces = faces_beyond(c.lattice, ghost);
  if (rule_depends_on_consultant(c, ghost)) {
    linear_extrapolation(c, faces, ghost, consultant, terms, constant);
  } else if (c.boundaries.stress_free_rule == StressFreeRule::Copy) {
    // Eq. 2.24. In a box the nearest boundary particle is unique (edges and corners link
    // to the edge or corner particle).
    terms.push_back({c.lattice.index_of(nearest_material_coord(c.lattice, ghost)),
                     Mat3::Identity()});
  } else {
    traction_free_fit(c, faces, ghost, terms, constant);
  }
}

}  // namespace sphcut
