#include "sphcut/core/ghost_rules.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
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

// The traction-free rule. The ghost sees w_s + G (xi_g - xi_s): the value of its linked
// particle s plus a gradient G, found in three stages so that the rule is exact for every
// affine field meeting the face conditions and, like the copy rule, for every field that
// does not vary along the normal:
//  1. tangential derivatives from the particles of s's own layer (central differences
//     where the layer extends both ways: exact for quadratics along the face);
//  2. normal derivatives from the face conditions, exactly: sigma(G) n = 0 on each
//     stress-free face the ghost lies beyond, w(p) = d(p) on each
//     fixed one (p the foot point of s on that face);
//  3. what 1 and 2 leave open (the rotation about an edge, all rotations at a corner) by
//     least squares over the 3x3x3 block around s.
// All stages are linear in the material values, so the result is an affine source rule,
// computed once per ghost.
void traction_free_fit(const GhostRuleContext& c, const std::vector<OutsideFace>& faces,
                       const Int3& ghost, std::vector<SourceTerm>& terms, Vec3& constant) {
  const Lattice& lat = c.lattice;
  const Real dx = lat.body.spacing;
  const Int3 s = nearest_material_coord(lat, ghost);
  const Vec3 xs = lat.position_of(s);
  std::array<bool, 3> normal_axis{false, false, false};
  for (const OutsideFace& f : faces) normal_axis[face_axis(f.face)] = true;

  // Block neighbours of s; the layer is the part that differs from s only tangentially.
  std::vector<Int3> block;
  std::vector<bool> in_layer;
  for (Index k = -1; k <= 1; ++k)
    for (Index j = -1; j <= 1; ++j)
      for (Index i = -1; i <= 1; ++i) {
        const Int3 q{s[0] + i, s[1] + j, s[2] + k};
        if ((i || j || k) && lat.is_material(q)) {
          block.push_back(q);
          const Int3 off{i, j, k};
          bool layer = true;
          for (int a = 0; a < 3; ++a) layer = layer && !(normal_axis[a] && off[a] != 0);
          in_layer.push_back(layer);
        }
      }

  // Unknowns theta: G row-major, in units of the spacing. Data rows: G offset_j = w_j - w_s.
  constexpr int unknowns = 9;
  using Row = Eigen::Matrix<Real, 1, unknowns>;
  const int n = static_cast<int>(block.size());
  Eigen::MatrixXd all_rows = Eigen::MatrixXd::Zero(3 * n, unknowns);
  for (int j = 0; j < n; ++j) {
    const Vec3 offset = (lat.position_of(block[j]) - xs) / dx;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) all_rows(3 * j + i, 3 * i + k) = offset[k];
  }
  // Selects the layer's rows of the data.
  Eigen::MatrixXd layer_select = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (int j = 0; j < n; ++j)
    if (in_layer[j]) layer_select.block(3 * j, 3 * j, 3, 3).setIdentity();
  const Eigen::MatrixXd layer_rows = layer_select * all_rows;

  // Face conditions C theta = c0 + D w_s (D: the w_s dependence of fixed-face rows).
  std::vector<Row> rows;
  std::vector<Vec3> d_ws;  // coefficient row of w_s, per condition (as a 3-vector selector)
  std::vector<Real> values;
  const Real modulus = c.lame.lambda + 2 * c.lame.mu;  // scales traction rows to O(1)
  const Vec3 xg = lat.position_of(ghost);
  for (const OutsideFace& f : faces) {
    const int axis = face_axis(f.face);
    if (is_fixed(c, f)) {
      // The foot point of s, not of the ghost: then the condition fixes only the normal
      // derivative (as Eq. 2.23 does along the normal), while a foot point displaced
      // tangentially would couple it to the tangential derivatives and amplify them
      // (measured: growing modes at fixed/free edges).
      Vec3 foot = xs;
      foot[axis] = f.plane;
      const Vec3 offset = (foot - xs) / dx;
      const Vec3 prescribed = c.boundaries.faces[f.face].displacement.at(foot);
      for (int i = 0; i < 3; ++i) {
        Row row = Row::Zero();
        for (int k = 0; k < 3; ++k) row(3 * i + k) = offset[k];
        rows.push_back(row);
        d_ws.push_back(-Vec3::Unit(i));  // G offset = d(p) - w_s
        values.push_back(prescribed[i]);
      }
    } else {
      // (sigma e_axis)_i = lambda tr(G) delta_i,axis + mu (G_i,axis + G_axis,i) = 0
      for (int i = 0; i < 3; ++i) {
        Row row = Row::Zero();
        if (i == axis)
          for (int k = 0; k < 3; ++k) row(4 * k) += c.lame.lambda / modulus;
        row(3 * i + axis) += c.lame.mu / modulus;
        row(3 * axis + i) += c.lame.mu / modulus;
        rows.push_back(row);
        d_ws.push_back(Vec3::Zero());
        values.push_back(0);
      }
    }
  }
  const int m = static_cast<int>(rows.size());
  Eigen::MatrixXd conditions(m, unknowns);
  for (int r = 0; r < m; ++r) conditions.row(r) = rows[r];

  // Stages 1-2: min |layer_rows theta - r|^2 subject to conditions theta = rhs, through the
  // KKT system (pseudo-inverse: at edges the shear conditions of two faces coincide).
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(unknowns + m, unknowns + m);
  kkt.topLeftCorner(unknowns, unknowns) = layer_rows.transpose() * layer_rows;
  kkt.topRightCorner(unknowns, m) = conditions.transpose();
  kkt.bottomLeftCorner(m, unknowns) = conditions;
  const Eigen::MatrixXd kkt_inverse = kkt.completeOrthogonalDecomposition().pseudoInverse();
  // theta1 = from_data r + from_conditions rhs
  Eigen::MatrixXd from_data =
      kkt_inverse.topLeftCorner(unknowns, unknowns) * layer_rows.transpose();
  Eigen::MatrixXd from_conditions = kkt_inverse.topRightCorner(unknowns, m);

  // Stage 3: the directions neither layer nor conditions fix, fitted to the whole block.
  Eigen::MatrixXd stacked(layer_rows.rows() + m, unknowns);
  stacked << layer_rows, conditions;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(stacked);
  if (lu.dimensionOfKernel() > 0) {
    const Eigen::MatrixXd null_space = lu.kernel();
    const Eigen::MatrixXd fit =
        null_space * (all_rows * null_space).completeOrthogonalDecomposition().pseudoInverse();
    const Eigen::MatrixXd keep = Eigen::MatrixXd::Identity(unknowns, unknowns) - fit * all_rows;
    from_data = keep * from_data + fit;
    from_conditions = keep * from_conditions;
  }

  // w_g = w_s + E theta, E evaluating G at the ghost's offset.
  Eigen::Matrix<Real, 3, unknowns> evaluate = Eigen::Matrix<Real, 3, unknowns>::Zero();
  const Vec3 offset_g = (xg - xs) / dx;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) evaluate(i, 3 * i + k) = offset_g[k];
  const Eigen::MatrixXd per_data = evaluate * from_data;            // 3 x 3n, acts on w_j - w_s
  const Eigen::MatrixXd per_condition = evaluate * from_conditions;  // 3 x m
  Mat3 self = Mat3::Identity();
  for (int j = 0; j < n; ++j) {
    const Mat3 cj = per_data.block(0, 3 * j, 3, 3);
    self -= cj;
    terms.push_back({lat.index_of(block[j]), cj});
  }
  constant = Vec3::Zero();
  for (int r = 0; r < m; ++r) {
    constant += per_condition.col(r) * values[r];
    self += per_condition.col(r) * d_ws[r].transpose();
  }
  terms.push_back({lat.index_of(s), self});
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
