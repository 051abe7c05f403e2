#include "sphcut/core/ghost_rules.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <limits>
#include <stdexcept>
#include <tuple>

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
                          const Int3& ghost, const Int3& consultant, std::vector<SourceTerm>& terms,
                          Vec3& constant) {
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

// Mirror image of a ghost across the faces it lies beyond (lattice coordinates), or the
// linked particle when the body is too thin for the image to be material.
Int3 mirror_coord(const Lattice& lat, const Int3& ghost) {
  Int3 m = ghost;
  for (int a = 0; a < 3; ++a) {
    if (ghost[a] < 0) m[a] = -1 - ghost[a];
    if (ghost[a] >= lat.body.counts[a]) m[a] = 2 * lat.body.counts[a] - 1 - ghost[a];
  }
  return lat.is_material(m) ? m : nearest_material_coord(lat, ghost);
}

// The traction-free rule for a ghost beyond stress-free faces only. The ghost sees its
// mirror image m plus a normal gradient step, w_g = w_m + G (xi_g - xi_m): the even
// reflection of the copy rule (exact for fields that do not vary along the normal)
// corrected so that sigma(G) n = 0. G, at the linked particle s, in three stages:
//  1. tangential derivatives from the particles of s's own layer (central differences
//     where the layer extends both ways);
//  2. normal derivatives from sigma(G) n = 0 on every face the ghost lies beyond;
//  3. what 1 and 2 leave open (the rotation about an edge, all rotations at a corner) by
//     least squares over the 3x3x3 block around s.
// Every stage is linear in the material values, so the result is an affine source rule,
// computed once per ghost; it is exact for every affine field with sigma n = 0.
void traction_free_fit(const GhostRuleContext& c, const std::vector<OutsideFace>& faces,
                       const Int3& ghost, std::vector<SourceTerm>& terms) {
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
  const int n = static_cast<int>(block.size());
  Eigen::MatrixXd all_rows = Eigen::MatrixXd::Zero(3 * n, unknowns);
  Eigen::MatrixXd layer_rows = Eigen::MatrixXd::Zero(3 * n, unknowns);
  for (int j = 0; j < n; ++j) {
    const Vec3 offset = (lat.position_of(block[j]) - xs) / dx;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) all_rows(3 * j + i, 3 * i + k) = offset[k];
    if (in_layer[j]) layer_rows.middleRows(3 * j, 3) = all_rows.middleRows(3 * j, 3);
  }

  // sigma(G) e_axis = 0: (lambda tr(G) delta_i,axis + mu (G_i,axis + G_axis,i)) / (lambda + 2 mu)
  const int m = 3 * static_cast<int>(faces.size());
  Eigen::MatrixXd conditions = Eigen::MatrixXd::Zero(m, unknowns);
  const Real modulus = c.lame.lambda + 2 * c.lame.mu;  // scales the rows to O(1)
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const int axis = face_axis(faces[f].face);
    for (int i = 0; i < 3; ++i) {
      const int r = 3 * static_cast<int>(f) + i;
      if (i == axis)
        for (int k = 0; k < 3; ++k) conditions(r, 4 * k) += c.lame.lambda / modulus;
      conditions(r, 3 * i + axis) += c.lame.mu / modulus;
      conditions(r, 3 * axis + i) += c.lame.mu / modulus;
    }
  }

  // Stages 1-2: min |layer_rows theta - r|^2 subject to conditions theta = 0, through the
  // KKT system (pseudo-inverse: at edges the shear conditions of two faces coincide).
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(unknowns + m, unknowns + m);
  kkt.topLeftCorner(unknowns, unknowns) = layer_rows.transpose() * layer_rows;
  kkt.topRightCorner(unknowns, m) = conditions.transpose();
  kkt.bottomLeftCorner(m, unknowns) = conditions;
  const Eigen::MatrixXd kkt_inverse = kkt.completeOrthogonalDecomposition().pseudoInverse();
  Eigen::MatrixXd from_data =
      kkt_inverse.topLeftCorner(unknowns, unknowns) * layer_rows.transpose();

  // Stage 3: the directions neither layer nor conditions fix, fitted to the whole block.
  Eigen::MatrixXd stacked(3 * n + m, unknowns);
  stacked << layer_rows, conditions;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(stacked);
  if (lu.dimensionOfKernel() > 0) {
    const Eigen::MatrixXd null_space = lu.kernel();
    const Eigen::MatrixXd fit =
        null_space * (all_rows * null_space).completeOrthogonalDecomposition().pseudoInverse();
    from_data = (Eigen::MatrixXd::Identity(unknowns, unknowns) - fit * all_rows) * from_data + fit;
  }

  // w_g = w_m + E theta, E evaluating G at the offset from the mirror image to the ghost.
  const Int3 mirror = mirror_coord(lat, ghost);
  const Vec3 step = (lat.position_of(ghost) - lat.position_of(mirror)) / dx;
  Eigen::Matrix<Real, 3, unknowns> evaluate = Eigen::Matrix<Real, 3, unknowns>::Zero();
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) evaluate(i, 3 * i + k) = step[k];
  const Eigen::MatrixXd per_data = evaluate * from_data;  // 3 x 3n, acts on w_j - w_s
  Mat3 at_s = Mat3::Zero();
  for (int j = 0; j < n; ++j) {
    const Mat3 cj = per_data.block(0, 3 * j, 3, 3);
    at_s -= cj;
    terms.push_back({lat.index_of(block[j]), cj});
  }
  terms.push_back({lat.index_of(s), at_s});
  terms.push_back({lat.index_of(mirror), Mat3::Identity()});
}

// sigma(G) n = 0 as 3 rows acting on vec(G) (row-major), scaled by 1 / (lambda + 2 mu).
Eigen::Matrix<Real, 3, 9> traction_rows(const LameParameters& lame, const Vec3& n) {
  Eigen::Matrix<Real, 3, 9> rows = Eigen::Matrix<Real, 3, 9>::Zero();
  const Real modulus = lame.lambda + 2 * lame.mu;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      // sigma_ij n_j = lambda tr(G) n_i + mu (G_ij + G_ji) n_j
      rows(i, 4 * j) += lame.lambda * n[i] / modulus;
      rows(i, 3 * i + j) += lame.mu * n[j] / modulus;
      rows(i, 3 * j + i) += lame.mu * n[j] / modulus;
    }
  return rows;
}

// Ghosts of a shaped body, copy rule (thesis Eq. 2.24 with linkGhost's averaging): the mean
// of the nearest material particles.
void shaped_copy(const Lattice& lat, const std::vector<Int3>& nearest,
                 std::vector<SourceTerm>& terms) {
  const Real share = 1.0 / static_cast<Real>(nearest.size());
  for (const Int3& s : nearest) terms.push_back({lat.index_of(s), share * Mat3::Identity()});
}

}  // namespace

std::vector<Int3> nearest_material_coords(const Lattice& lat, const Int3& ghost) {
  std::vector<Int3> nearest;
  if (!lat.shaped()) {
    nearest.push_back(nearest_material_coord(lat, ghost));
    return nearest;
  }
  if (lat.is_material(ghost)) return {ghost};
  Index best = std::numeric_limits<Index>::max();  // squared distance in lattice steps
  for (Index ring = 1; ring <= lat.layers; ++ring) {
    // A point on ring r is at least r steps away: stop once r^2 exceeds the best.
    if (ring * ring > best) break;
    for (Index k = -ring; k <= ring; ++k)
      for (Index j = -ring; j <= ring; ++j)
        for (Index i = -ring; i <= ring; ++i) {
          if (std::max({std::abs(i), std::abs(j), std::abs(k)}) != ring) continue;
          const Int3 q{ghost[0] + i, ghost[1] + j, ghost[2] + k};
          if (!lat.is_material(q)) continue;
          const Index d2 = i * i + j * j + k * k;
          if (d2 < best) {
            best = d2;
            nearest.clear();
          }
          if (d2 == best) nearest.push_back(q);
        }
  }
  // Lattice order (z slowest), whatever order the rings visited them in.
  std::sort(nearest.begin(), nearest.end(), [](const Int3& a, const Int3& b) {
    return std::tie(a[2], a[1], a[0]) < std::tie(b[2], b[1], b[0]);
  });
  return nearest;
}

Int3 nearest_material_coord(const Lattice& lattice, const Int3& ghost) {
  if (lattice.shaped()) {
    const std::vector<Int3> nearest = nearest_material_coords(lattice, ghost);
    return nearest.empty() ? ghost : nearest.front();
  }
  Int3 s;
  for (int axis = 0; axis < 3; ++axis)
    s[axis] = std::clamp<Index>(ghost[axis], 0, lattice.body.counts[axis] - 1);
  return s;
}

Vec3 lattice_normal(const Lattice& lat, const Int3& ghost) {
  Vec3 towards = Vec3::Zero();
  for (Index k = -2; k <= 2; ++k)
    for (Index j = -2; j <= 2; ++j)
      for (Index i = -2; i <= 2; ++i) {
        const Int3 q{ghost[0] + i, ghost[1] + j, ghost[2] + k};
        if ((i || j || k) && lat.is_material(q)) towards += Vec3(i, j, k).normalized();
      }
  const Real length = towards.norm();
  return length > 0 ? Vec3(-towards / length) : Vec3::Zero();
}

namespace {

// The point of triangle abc nearest to p (Ericson, Real-Time Collision Detection, 5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const Real d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const Real d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const Real vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const Real d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const Real vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const Real va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const Real denominator = 1 / (va + vb + vc);
  return a + ab * (vb * denominator) + ac * (vc * denominator);
}

}  // namespace

Vec3 mesh_normal(const std::vector<std::array<Vec3, 3>>& triangles, const Vec3& x) {
  Real best = std::numeric_limits<Real>::infinity();
  Vec3 normal = Vec3::Zero();
  for (const auto& t : triangles) {
    const Real d = (closest_on_triangle(x, t[0], t[1], t[2]) - x).squaredNorm();
    if (!(d < best)) continue;  // strict: ties keep the lowest index
    const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
    if (!(n.squaredNorm() > 0)) continue;  // a degenerate triangle has no normal
    best = d;
    normal = n.normalized();
  }
  return normal;
}

void traction_free_rule_along(const GhostRuleContext& c, const Int3& ghost, const Vec3& normal,
                              const std::vector<Int3>& nearest, std::vector<SourceTerm>& terms) {
  const Lattice& lat = c.lattice;
  const Real dx = lat.body.spacing;
  const Eigen::Matrix<Real, 3, 9> conditions = traction_rows(c.lame, normal);
  const Real share = 1.0 / static_cast<Real>(nearest.size());
  for (const Int3& s : nearest) {
    const Vec3 xs = lat.position_of(s);
    std::vector<Int3> block;
    for (Index k = -1; k <= 1; ++k)
      for (Index j = -1; j <= 1; ++j)
        for (Index i = -1; i <= 1; ++i) {
          const Int3 q{s[0] + i, s[1] + j, s[2] + k};
          if ((i || j || k) && lat.is_material(q)) block.push_back(q);
        }
    // min |rows theta - (w_j - w_s)|^2 subject to sigma(G) n = 0 (theta = vec(G) dx), by
    // the KKT system; the pseudo-inverse covers blocks that do not span three dimensions.
    const int n = static_cast<int>(block.size());
    Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(3 * n, 9);
    for (int q = 0; q < n; ++q) {
      const Vec3 offset = (lat.position_of(block[static_cast<std::size_t>(q)]) - xs) / dx;
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) rows(3 * q + i, 3 * i + k) = offset[k];
    }
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(12, 12);
    kkt.topLeftCorner(9, 9) = rows.transpose() * rows;
    kkt.topRightCorner(9, 3) = conditions.transpose();
    kkt.bottomLeftCorner(3, 9) = conditions;
    const Eigen::MatrixXd from_data =
        kkt.completeOrthogonalDecomposition().pseudoInverse().topLeftCorner(9, 9) *
        rows.transpose();  // 9 x 3n
    const Vec3 step = (lat.position_of(ghost) - xs) / dx;
    Eigen::Matrix<Real, 3, 9> evaluate = Eigen::Matrix<Real, 3, 9>::Zero();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) evaluate(i, 3 * i + k) = step[k];
    const Eigen::MatrixXd per_data = evaluate * from_data;  // 3 x 3n, acts on w_j - w_s
    Mat3 at_s = Mat3::Identity();
    for (int q = 0; q < n; ++q) {
      const Mat3 cq = per_data.block(0, 3 * q, 3, 3);
      at_s -= cq;
      terms.push_back({lat.index_of(block[static_cast<std::size_t>(q)]), share * cq});
    }
    terms.push_back({lat.index_of(s), share * at_s});
  }
}

bool rule_depends_on_consultant(const GhostRuleContext& c, const Int3& ghost) {
  if (c.lattice.shaped()) return false;
  // Ghosts beyond any fixed face extrapolate linearly (Eq. 2.23), also where they lie
  // beyond a stress-free face too: at such edges the clamp dominates. (Fitting both
  // conditions there was tried: growing modes from nu = 0.3 on.)
  const std::vector<OutsideFace> faces = faces_beyond(c.lattice, ghost);
  return std::any_of(faces.begin(), faces.end(),
                     [&](const OutsideFace& f) { return is_fixed(c, f); });
}

void ghost_rule(const GhostRuleContext& c, const Int3& ghost, const Int3& consultant,
                std::vector<SourceTerm>& terms, Vec3& constant) {
  terms.clear();
  constant = Vec3::Zero();
  if (c.lattice.shaped()) {
    // A shaped body has no box faces: every ghost is stress-free (validate() refuses fixed
    // faces), linked to its nearest material particles.
    const std::vector<Int3> nearest = nearest_material_coords(c.lattice, ghost);
    if (nearest.empty())
      throw std::logic_error("ghost_rule: a ghost beyond the ghost layers was consulted");
    if (c.boundaries.stress_free_rule == StressFreeRule::Copy)
      shaped_copy(c.lattice, nearest, terms);
    else
      // The surface normal: the mesh's where the body came from one (its nearest
      // triangle's), else the lattice estimate.
      traction_free_rule_along(
          c, ghost,
          c.lattice.body.surface.empty()
              ? lattice_normal(c.lattice, ghost)
              : mesh_normal(c.lattice.body.surface, c.lattice.position_of(ghost)),
          nearest, terms);
    return;
  }
  const std::vector<OutsideFace> faces = faces_beyond(c.lattice, ghost);
  if (rule_depends_on_consultant(c, ghost)) {
    linear_extrapolation(c, faces, ghost, consultant, terms, constant);
  } else if (c.boundaries.stress_free_rule == StressFreeRule::Copy) {
    // Eq. 2.24. In a box the nearest boundary particle is unique (edges and corners link
    // to the edge or corner particle).
    terms.push_back(
        {c.lattice.index_of(nearest_material_coord(c.lattice, ghost)), Mat3::Identity()});
  } else {
    traction_free_fit(c, faces, ghost, terms);
  }
}

}  // namespace sphcut
