// Shaped bodies (lattice points inside a shape) and their ghosts: body.hpp's `inside` flags
// and ghost_rules.hpp's linkGhost, lattice normal and traction-free rule along a normal.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "../shape/test_meshes.hpp"
#include "sphcut/core/ghost_rules.hpp"
#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/core/model_edit.hpp"
#include "sphcut/shape/mesh_body.hpp"

namespace sphcut {
namespace {

// A ball of `per_diameter` lattice points across, centred in its box.
BoxBody ball(Index per_diameter, Real spacing) {
  BoxBody b;
  b.counts = {per_diameter, per_diameter, per_diameter};
  b.spacing = spacing;
  const Real r = 0.5 * per_diameter * spacing;
  const Vec3 centre = Vec3::Constant(r);
  for (Index k = 0; k < per_diameter; ++k)
    for (Index j = 0; j < per_diameter; ++j)
      for (Index i = 0; i < per_diameter; ++i)
        b.inside.push_back((spacing * Vec3(i + 0.5, j + 0.5, k + 0.5) - centre).norm() <= r);
  return b;
}

TEST(ShapedBody, InsideFlagsSelectTheMaterialAndShapedBodiesRefuseFixedFaces) {
  ModelSpec s;
  s.body = ball(8, 0.1);
  const Model m = build_model(s);
  Index material = 0;
  for (std::uint8_t f : s.body.inside) material += f;
  EXPECT_EQ(m.count(ParticleKind::Material), material);
  EXPECT_EQ(m.particle_count(), 12 * 12 * 12);  // the box and its two ghost layers
  s.boundaries.faces[0].type = FaceType::Fixed;
  EXPECT_THROW(build_model(s), std::invalid_argument);
  s.boundaries.faces[0].type = FaceType::StressFree;
  s.body.inside.pop_back();
  EXPECT_THROW(build_model(s), std::invalid_argument);
}

TEST(ShapedBody, LinkGhostFindsEveryEquallyNearMaterialParticle) {
  Lattice lat{BoxBody{}, 2};
  lat.body.counts = {3, 3, 3};
  lat.body.inside.assign(27, 0);
  lat.body.inside[0] = 1;  // (0,0,0)
  lat.body.inside[2] = 1;  // (2,0,0)
  lat.body.inside[1 + 9] = 0;
  // (1,0,0) is one step from both.
  const std::vector<Int3> both = nearest_material_coords(lat, {1, 0, 0});
  ASSERT_EQ(both.size(), 2u);
  EXPECT_EQ(both[0], (Int3{0, 0, 0}));
  EXPECT_EQ(both[1], (Int3{2, 0, 0}));
  EXPECT_EQ(nearest_material_coords(lat, {-1, -1, 0}), (std::vector<Int3>{{0, 0, 0}}));
  EXPECT_TRUE(nearest_material_coords(lat, {-2, 4, 4}).empty());  // beyond two layers
}

TEST(ShapedBody, LatticeNormalIsTheFaceNormalBeyondABoxFace) {
  Lattice lat{BoxBody{}, 2};
  lat.body.counts = {6, 6, 6};
  EXPECT_NEAR((lattice_normal(lat, {2, 6, 3}) - Vec3(0, 1, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((lattice_normal(lat, {-1, 2, 3}) - Vec3(-1, 0, 0)).norm(), 0, 1e-15);
  // At an edge the two face normals average.
  EXPECT_NEAR((lattice_normal(lat, {6, 6, 3}) - Vec3(1, 1, 0).normalized()).norm(), 0, 1e-15);
}

// On a box face the general rule (nearest particle plus a gradient step along the lattice
// normal) and the box's own rule (mirror image plus a gradient step) both reproduce every
// affine field that is traction-free on the face: compared on uniaxial stress along x.
// (Box bodies keep their own rule; this checks that the general one reduces to it.)
TEST(ShapedBody, TractionFreeRuleAlongTheNormalAgreesWithTheBoxRuleOnAFace) {
  BoxBody body;
  body.counts = {6, 6, 6};
  body.spacing = 0.2;
  body.origin = Vec3(0.1, -0.3, 0.2);
  const Lattice lat{body, 2};
  BoxBoundaries boundaries;
  const Material material{2.0, 0.3, 0.1, 1.0};
  const GhostRuleContext context{lat, boundaries, lame_parameters(material)};
  AffineField f;
  f.gradient(0, 0) = 0.1;
  f.gradient(1, 1) = f.gradient(2, 2) = -0.03;  // nu = 0.3: sigma_yy = sigma_zz = 0
  f.gradient(1, 2) = 0.02;                      // plus a rotation about x
  f.gradient(2, 1) = -0.02;
  f.offset = Vec3(0.01, 0.02, -0.03);
  std::vector<Vec3> w(static_cast<std::size_t>(lat.particle_count()), Vec3::Zero());
  for (Index p = 0; p < lat.particle_count(); ++p)
    if (lat.is_material(lat.coord_of(p))) w[p] = f.at(lat.position_of(lat.coord_of(p)));
  auto value = [&](const std::vector<SourceTerm>& terms) {
    Vec3 v = Vec3::Zero();
    for (const SourceTerm& t : terms) v += t.coefficient * w[t.particle];
    return v;
  };
  // Ghosts at least two steps from the other faces: there the lattice normal is the face
  // normal exactly (nearer an edge it tilts, and the general rule is exact only for fields
  // traction-free along the tilted normal).
  for (const Int3 ghost : {Int3{2, 6, 3}, Int3{3, -1, 2}, Int3{2, 3, 7}, Int3{3, 2, -2}}) {
    std::vector<SourceTerm> box_terms, general_terms;
    Vec3 constant;
    ghost_rule(context, ghost, nearest_material_coord(lat, ghost), box_terms, constant);
    traction_free_rule_along(context, ghost, lattice_normal(lat, ghost),
                             nearest_material_coords(lat, ghost), general_terms);
    const Vec3 exact = f.at(lat.position_of(ghost));
    // Round-off of the 12x12 KKT pseudo-inverses: 1e-13 on values of 0.1.
    EXPECT_NEAR((value(box_terms) - exact).norm(), 0, 1e-13);
    EXPECT_NEAR((value(general_terms) - exact).norm(), 0, 1e-13);
  }
}

// The strong-form operators on a ball: every ghost a kernel reaches has a rule, the copy rule
// keeps rigid translations force-free, the traction-free rule rigid motions too.
TEST(ShapedBody, StrongFormGhostsOfABallKeepRigidMotionsForceFree) {
  for (StressFreeRule rule : {StressFreeRule::Copy, StressFreeRule::TractionFree}) {
    ModelSpec s;
    s.body = ball(10, 0.1);
    s.operator_kind = OperatorKind::Corrected;
    s.boundaries.stress_free_rule = rule;
    const Model m = build_model(s);
    AffineField f;
    f.offset = Vec3(0.1, -0.2, 0.3);
    if (rule == StressFreeRule::TractionFree) {
      f.gradient(0, 1) = 0.05;  // a small rotation about z
      f.gradient(1, 0) = -0.05;
    }
    std::vector<Vec3> d(m.particle_count(), Vec3::Zero()), u = d, work = d, a = d;
    for (Index p : m.op.rows) d[p] = f.at(m.reference_position[p]);
    evaluate_acceleration(m, d, u, work, a);
    Real largest = 0;
    for (Index p : m.op.rows) largest = std::max(largest, a[p].norm());
    // Forces of order E |G| / dx = 2 * 0.05 / 0.1 = 1 cancel to round-off.
    EXPECT_LT(largest, 1e-11) << (rule == StressFreeRule::Copy ? "copy" : "traction_free");
  }
}

// Converting (thesis 3.2) works on a shaped body as on a box: the converted particles become
// ghosts linked to their neighbours, and the ghosts no kernel reaches are left without rule.
TEST(ShapedBody, ConvertingParticlesOfABallRelinksOnlyReachableGhosts) {
  ModelSpec s;
  s.body = ball(10, 0.1);
  Model m = build_model(s);
  std::vector<Index> far;
  for (Index p = 0; p < m.particle_count(); ++p)
    if (m.kind[p] == ParticleKind::Ghost && m.display_rule[p] < 0) far.push_back(p);
  ASSERT_FALSE(far.empty());
  // The column through the ball's centre along z.
  std::vector<Index> column;
  for (Index p : m.op.rows) {
    const Vec3 x = m.reference_position[p];
    if (std::abs(x.x() - 0.45) < 1e-9 && std::abs(x.y() - 0.45) < 1e-9) column.push_back(p);
  }
  const EditResult r = convert_to_ghosts(m, column);
  EXPECT_EQ(r.particles_converted, static_cast<Index>(column.size()));
  for (Index p : column) EXPECT_GE(m.display_rule[p], 0);
  for (Index p : far) EXPECT_LT(m.display_rule[p], 0);
  for (const Mat3& b : entry_blocks(m.op)) ASSERT_TRUE(b.allFinite());
}

// The ghosts of a ball sampled from a sphere mesh (radius 0.5, 10 particles per diameter)
// take their surface normal from the mesh's nearest triangle: much nearer the true
// (radial) normal than the lattice estimate, which sees the staircase of the lattice.
TEST(ShapedBody, MeshNormalsOfABallsGhostsAreNearerTheTrueNormalThanTheLatticeEstimate) {
  const TriangleMesh sphere = test_meshes::uv_sphere(0.5, Vec3::Zero());
  const BoxBody body = sample_mesh_body(sphere, 0.1, "sphere");
  ASSERT_EQ(body.surface.size(), sphere.triangles.size());
  const Lattice lat{body, 2};
  const auto angle = [](const Vec3& a, const Vec3& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / 3.14159265358979323846;
  };
  Real lattice_sum = 0, mesh_sum = 0, lattice_max = 0, mesh_max = 0;
  Index ghosts = 0;
  for (Index k = -2; k < body.counts[2] + 2; ++k)
    for (Index j = -2; j < body.counts[1] + 2; ++j)
      for (Index i = -2; i < body.counts[0] + 2; ++i) {
        const Int3 g{i, j, k};
        if (lat.is_material(g) || nearest_material_coords(lat, g).empty()) continue;
        const Vec3 x = lat.position_of(g);
        const Vec3 radial = x.normalized();
        const Real e_lattice = angle(lattice_normal(lat, g), radial);
        const Real e_mesh = angle(mesh_normal(body.surface, x), radial);
        lattice_sum += e_lattice;
        mesh_sum += e_mesh;
        lattice_max = std::max(lattice_max, e_lattice);
        mesh_max = std::max(mesh_max, e_mesh);
        ++ghosts;
      }
  ASSERT_GT(ghosts, 0);
  std::printf(
      "%lld ghosts: normal error (degrees) lattice mean %.3f max %.3f, mesh mean %.3f "
      "max %.3f\n",
      static_cast<long long>(ghosts), lattice_sum / ghosts, lattice_max, mesh_sum / ghosts,
      mesh_max);
  // The mesh's facets are 7.5 degrees wide (48 x 24 segments), so the nearest facet's
  // normal is within about half that of the radial direction, wherever the ghost is.
  EXPECT_LT(mesh_max, 6.0);
  EXPECT_LT(mesh_sum / ghosts, 0.5 * lattice_sum / ghosts);
}

}  // namespace
}  // namespace sphcut
