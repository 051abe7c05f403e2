// The organ surface end to end: density field, marching cubes and face offset on bodies
// whose volume and topology are known, and the incremental modes against a full
// recomputation over a cutting run.
#include "sphcut/surface/organ_surface.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <tuple>

#include "sphcut/core/integrator.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/io/scene.hpp"
#include "sphcut/surface/mesh_analysis.hpp"

namespace sphcut {
namespace {

constexpr Real pi = 3.14159265358979323846;

// Lattice points (cell centres, spacing dx) of a body given by an inside test.
template <class Inside>
std::vector<Vec3> lattice_points(Index n, Real dx, Inside inside) {
  std::vector<Vec3> x;
  for (Index k = 0; k < n; ++k)
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < n; ++i) {
        const Vec3 p = dx * Vec3(i + 0.5, j + 0.5, k + 0.5);
        if (inside(p)) x.push_back(p);
      }
  return x;
}

MeshAnalysis surface_of(const std::vector<Vec3>& x, const SurfaceSettings& settings, Real dx) {
  OrganSurface surface(settings, dx);
  return analyse_mesh(surface.update(x, std::vector<std::uint8_t>(x.size(), 1)));
}

TEST(OrganSurface, ThesisCubeIsAClosedSurfaceEnclosingItsMaterialVolume) {
  // The thesis cube: 9^3 particles, dx = 0.25, default settings (cone, R = 1.5 dx, iso 0.8,
  // 20 cells across the body).
  const Real dx = 0.25;
  const std::vector<Vec3> x = lattice_points(9, dx, [](const Vec3&) { return true; });
  const MeshAnalysis a = surface_of(x, SurfaceSettings{}, dx);
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_EQ(a.euler_characteristic, 2);
  const Real material = static_cast<Real>(x.size()) * dx * dx * dx;
  // Within 10 % (the bound): the faces sit on the material faces, and what is lost
  // is the rounding of the 12 edges and 8 corners over about one support radius.
  EXPECT_NEAR(a.volume / material, 1.0, 0.10) << a.volume << " vs " << material;
  EXPECT_LT(a.volume, material);  // rounding only removes volume
}

TEST(OrganSurface, WithoutTheFaceOffsetTheIsoSurfaceLiesInsideTheMaterial) {
  const Real dx = 0.25;
  const std::vector<Vec3> x = lattice_points(9, dx, [](const Vec3&) { return true; });
  SurfaceSettings plain;
  plain.face_offset = false;
  const Real material = static_cast<Real>(x.size()) * dx * dx * dx;
  const MeshAnalysis a = surface_of(x, plain, dx);
  const MeshAnalysis b = surface_of(x, SurfaceSettings{}, dx);
  EXPECT_TRUE(a.closed_manifold);
  // At iso 0.8 the planar faces lie planar_face_offset inside: for a 9-spacing cube that is
  // a (1 - 2 offset / 2.25)^3 volume, about 0.7; the offset brings it back.
  const Real offset = planar_face_offset(DisplayKernelKind::Cone, 1.5, dx, 0.8);
  EXPECT_GT(offset, 0.3 * dx);
  EXPECT_LT(a.volume / material, 0.8);
  EXPECT_GT(b.volume, a.volume + 0.5 * offset * 6 * 2.25 * 2.25);
}

TEST(OrganSurface, SphereLikeBodyIsOneClosedSurfaceOfItsVolume) {
  // Lattice points within radius 7 dx of the centre of a 16^3 block: a sphere of about
  // 1400 particles.
  const Real dx = 0.1, radius = 0.7;
  const Vec3 centre = Vec3::Constant(0.8);
  const std::vector<Vec3> x =
      lattice_points(16, dx, [&](const Vec3& p) { return (p - centre).norm() <= radius; });
  SurfaceSettings settings;
  settings.density.resolution = 32;
  OrganSurface surface(settings, dx);
  const TriangleMesh& mesh = surface.update(x, std::vector<std::uint8_t>(x.size(), 1));
  const MeshAnalysis a = analyse_mesh(mesh);
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_TRUE(a.consistently_oriented);
  ASSERT_EQ(a.components.size(), 1u);
  EXPECT_EQ(a.euler_characteristic, 2);
  const Real material = static_cast<Real>(x.size()) * dx * dx * dx;
  // Within 10 % (the bound) of the particles' volume, and of the ball they sample.
  EXPECT_NEAR(a.volume / material, 1.0, 0.10);
  EXPECT_NEAR(a.volume / (4.0 / 3.0 * pi * std::pow(radius, 3)), 1.0, 0.10);
  // Outward normals: along x - c, within the faceting of a lattice sphere.
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    EXPECT_GT(mesh.normals[v].dot((mesh.vertices[v] - centre).normalized()), 0.7) << v;
}

TEST(OrganSurface, GhostsNeverContribute) {
  const Real dx = 0.25;
  const std::vector<Vec3> x = lattice_points(9, dx, [](const Vec3&) { return true; });
  // The outer layer flagged as ghosts: the surface is that of the inner 7^3 cube.
  std::vector<std::uint8_t> inner(x.size());
  for (std::size_t p = 0; p < x.size(); ++p)
    inner[p] = (x[p].array() > dx).all() && (x[p].array() < 8 * dx).all();
  OrganSurface surface(SurfaceSettings{}, dx);
  const MeshAnalysis a = analyse_mesh(surface.update(x, inner));
  const Real inner_volume = 343 * dx * dx * dx;
  EXPECT_TRUE(a.closed_manifold);
  EXPECT_NEAR(a.volume / inner_volume, 1.0, 0.12);  // a 7^3 cube rounds a little more
}

TEST(OrganSurface, ModelUpdatesAreBitIdenticalOnOneAndTwoThreads) {
  // 17^3 material (9261 particles with ghosts, above parallel_threshold), displaced at
  // random by up to 0.2 dx, then moved again near the mid-plane (a cut's neighbourhood),
  // in both fields: the meshes of the two updates on 1 and 2 threads must be equal.
  ModelSpec spec;
  spec.body.counts = {17, 17, 17};
  const Model model = build_model(spec);
  for (const SurfaceField field : {SurfaceField::Density, SurfaceField::VolumeFraction}) {
    std::vector<TriangleMesh> meshes;
    for (int threads : {1, 2}) {
      omp_set_num_threads(threads);
      State state = make_state(model);
      std::mt19937 rng(3);
      std::uniform_real_distribution<Real> jitter(-0.2, 0.2);
      for (const Index p : model.op.rows)
        state.displacement[p] = Vec3(jitter(rng), jitter(rng), jitter(rng));
      SurfaceSettings settings;
      settings.field = field;
      settings.density.mode = DensityUpdateMode::MovedParticles;
      OrganSurface surface(settings, model.lattice.body.spacing);
      surface.update(model, state);
      for (const Index p : model.op.rows)
        if (std::abs(model.reference_position[p].x() - 8.5) < 1.5) state.displacement[p].z() += 0.3;
      meshes.push_back(surface.update(model, state));
    }
    omp_set_num_threads(2);
    EXPECT_GT(meshes[0].triangles.size(), 1000u);
    EXPECT_EQ(meshes[0].vertices, meshes[1].vertices);
    EXPECT_EQ(meshes[0].normals, meshes[1].normals);
    EXPECT_EQ(meshes[0].triangles, meshes[1].triangles);
  }
}

TEST(OrganSurface, DegenerateInputsGiveAnEmptyMeshOrAClearError) {
  const Real dx = 0.25;
  OrganSurface surface(SurfaceSettings{}, dx);
  // No particle, or none contributing: an empty surface.
  using Positions = std::vector<Vec3>;
  using Mask = std::vector<std::uint8_t>;
  EXPECT_TRUE(surface.update(Positions{}, Mask{}).triangles.empty());
  EXPECT_TRUE(surface.update(Positions{Vec3::Zero(), Vec3::Ones()}, Mask{0, 0}).triangles.empty());
  // All particles at one point: one closed blob.
  const std::vector<Vec3> same(50, Vec3(1, 2, 3));
  const MeshAnalysis blob = analyse_mesh(surface.update(same, std::vector<std::uint8_t>(50, 1)));
  EXPECT_TRUE(blob.closed_manifold);
  EXPECT_EQ(blob.components.size(), 1u);
  // A grid of one cell across the body.
  SurfaceSettings coarse;
  coarse.density.resolution = 1;
  OrganSurface one(coarse, dx);
  const std::vector<Vec3> x = lattice_points(9, dx, [](const Vec3&) { return true; });
  EXPECT_TRUE(analyse_mesh(one.update(x, std::vector<std::uint8_t>(x.size(), 1))).closed_manifold);
  // Bad input: named.
  EXPECT_THROW(surface.update(Positions{Vec3(NAN, 0, 0)}, Mask{1}), std::invalid_argument);
  EXPECT_THROW(surface.update(Positions{Vec3::Zero()}, Mask{1, 1}), std::invalid_argument);
  SurfaceSettings bad;
  bad.update_every = -1;
  EXPECT_THROW(OrganSurface(bad, dx), std::invalid_argument);
  bad = SurfaceSettings{};
  bad.formats.clear();
  EXPECT_THROW(OrganSurface(bad, dx), std::invalid_argument);
  EXPECT_THROW(OrganSurface(SurfaceSettings{}, 0.0), std::invalid_argument);
}

TEST(OrganSurface, VolumeFractionKeepsAStretchedBodyWhole) {
  // The thesis cube stretched by 20 % along x: rest masses thin the density to about
  // 1 / 1.2 = 0.83, so at iso 0.8 the faces sink in and the volume falls short; weighted by
  // their current volume the particles fill the stretched body.
  ModelSpec spec;
  spec.body.counts = {9, 9, 9};
  spec.body.spacing = 0.25;
  const Model model = build_model(spec);
  State state = make_state(model);
  for (Index p : model.op.rows)
    state.displacement[p] = Vec3(0.2 * model.reference_position[p].x(), 0, 0);
  const Real stretched = 1.2 * 729 * std::pow(0.25, 3);
  SurfaceSettings density, fraction;
  fraction.field = SurfaceField::VolumeFraction;
  OrganSurface a(density, 0.25), b(fraction, 0.25);
  const MeshAnalysis ma = analyse_mesh(a.update(model, state));
  const MeshAnalysis mb = analyse_mesh(b.update(model, state));
  EXPECT_TRUE(mb.closed_manifold);
  EXPECT_EQ(mb.components.size(), 1u);
  // Within 10 % (the bound for the uncut cube), as undeformed; the density field
  // loses a further 15 % or more.
  EXPECT_NEAR(mb.volume / stretched, 1.0, 0.10);
  EXPECT_LT(ma.volume, mb.volume - 0.1 * stretched);
}

// Vertices of a mesh extracted without the face offset lie on grid edges: keyed by the
// edge (start point and axis), two meshes of the same grid can be compared vertex by vertex.
using EdgeKey = std::tuple<long, long, long, int>;
std::map<EdgeKey, Vec3> vertices_by_edge(const TriangleMesh& mesh, const GridGeometry& grid) {
  std::map<EdgeKey, Vec3> by_edge;
  for (const Vec3& v : mesh.vertices) {
    const Vec3 c = (v - grid.origin) / grid.spacing;
    int axis = -1;
    for (int a = 0; a < 3; ++a)
      if (std::abs(c[a] - std::round(c[a])) > 1e-9) axis = a;
    if (axis < 0) continue;  // on a grid point: its edge is ambiguous
    Vec3 start = c.array().round();
    start[axis] = std::floor(c[axis]);
    by_edge[{std::lround(start[0]), std::lround(start[1]), std::lround(start[2]), axis}] = v;
  }
  return by_edge;
}

struct MeshDifference {
  Real max_deviation = 0;  // over vertices on the same grid edge, in grid spacings
  Index unmatched = 0;     // vertices on an edge the other mesh does not cross
  Index vertices = 0;
};

MeshDifference difference(const TriangleMesh& a, const TriangleMesh& b, const GridGeometry& grid) {
  const auto ea = vertices_by_edge(a, grid), eb = vertices_by_edge(b, grid);
  MeshDifference d;
  d.vertices = static_cast<Index>(ea.size());
  for (const auto& [key, v] : ea) {
    const auto it = eb.find(key);
    if (it == eb.end()) {
      ++d.unmatched;
      continue;
    }
    d.max_deviation = std::max(d.max_deviation, (v - it->second).norm() / grid.spacing);
  }
  for (const auto& item : eb) d.unmatched += ea.count(item.first) ? 0 : 1;
  return d;
}

// The largest distance from a vertex of `a` to the nearest vertex of `b` (brute force: the
// meshes here have about 1500 vertices).
Real nearest_vertex_distance(const TriangleMesh& a, const TriangleMesh& b) {
  Real worst = 0;
  for (const Vec3& v : a.vertices) {
    Real nearest = std::numeric_limits<Real>::infinity();
    for (const Vec3& w : b.vertices) nearest = std::min(nearest, (v - w).squaredNorm());
    worst = std::max(worst, nearest);
  }
  return std::sqrt(worst);
}

bool same_grid(const GridGeometry& a, const GridGeometry& b) {
  return a.origin == b.origin && a.spacing == b.spacing && a.points == b.points;
}

TEST(OrganSurface, IncrementalModesAgreeWithFullRecomputationThroughACut) {
  // The default scene (the thesis vertical cut), its blade crossing the body between
  // t = 0.2 and 1.1, stepped 160 times with four surfaces updated side by side.
  const Scene scene = default_scene();
  Model model = build_model(scene.model);
  State state = initial_state(model, scene);
  CuttingSession cutter(model, scene.cutting->settings);

  SurfaceSettings full;
  full.face_offset = false;  // vertices on grid edges, see vertices_by_edge
  SurfaceSettings moved = full, near_iso = full, every = full;
  moved.density.mode = DensityUpdateMode::MovedParticles;
  near_iso.density.mode = DensityUpdateMode::NearIso;
  every.update_every = 5;  // thesis mode (a), run by the caller: here, every 5th step
  const Real dx = model.lattice.body.spacing;
  OrganSurface s_full(full, dx), s_moved(moved, dx), s_near(near_iso, dx), s_every(every, dx);

  Real worst_moved = 0, worst_near = 0;
  Index unmatched_moved = 0, unmatched_near = 0, compared = 0;
  Real max_speed = 0;  // largest particle speed seen, for the bound of mode (a)
  for (int n = 0; n <= 160; ++n) {
    if (n > 0) {
      step(model, state, scene.dt, scene.integrator);
      cutter.move_to(model, state, pose_at(scene.cutting->path, state.time));
    }
    for (Index p : model.op.rows) max_speed = std::max(max_speed, state.velocity[p].norm());
    const TriangleMesh& f = s_full.update(model, state);
    const GridGeometry& grid = s_full.field().grid().geometry;
    const TriangleMesh& m = s_moved.update(model, state);
    const TriangleMesh& c = s_near.update(model, state);
    if (n % every.update_every == 0) {
      // Mode (a) on its update steps is a full recomputation: the same up to round-off
      // (its cell list, rebuilt at other steps, sums the particles in another order), unless
      // its grid was refitted at other steps (then within a spacing).
      const TriangleMesh& e = s_every.update(model, state);
      if (same_grid(s_every.field().grid().geometry, grid)) {
        const MeshDifference d = difference(e, f, grid);
        EXPECT_LT(d.max_deviation, 1e-9) << "step " << n;
        EXPECT_EQ(d.unmatched, 0) << "step " << n;
      } else {
        EXPECT_LE(nearest_vertex_distance(e, f), grid.spacing) << "step " << n;
      }
    } else {
      // In between it shows the surface of up to 4 steps ago: no vertex is farther from
      // the current surface than the particles moved meanwhile, plus a spacing (vertices
      // sample the surface once per grid edge).
      EXPECT_LE(nearest_vertex_distance(s_every.mesh(), f), 4 * scene.dt * max_speed + grid.spacing)
          << "step " << n;
    }
    ASSERT_TRUE(same_grid(s_moved.field().grid().geometry, grid)) << "step " << n;
    ASSERT_TRUE(same_grid(s_near.field().grid().geometry, grid)) << "step " << n;
    const MeshDifference dm = difference(m, f, grid), dc = difference(c, f, grid);
    worst_moved = std::max(worst_moved, dm.max_deviation);
    worst_near = std::max(worst_near, dc.max_deviation);
    unmatched_moved += dm.unmatched;
    unmatched_near += dc.unmatched;
    compared += dm.vertices;
  }
  EXPECT_GT(cutter.statistics().surfaces, 3);  // the blade did cut
  EXPECT_GT(model.count(ParticleKind::Hybrid), 0);
  // Mode (b): every value is the density of particles displaced by at most move_tolerance
  // (0.001 dx), so a vertex moves by about that over the field's slope: far below 1 %.
  EXPECT_LT(worst_moved, 0.01);
  EXPECT_LE(unmatched_moved, compared / 1000);
  // Mode (c): points outside iso +- 0.19 may be up to 9 steps stale. A vertex's edge has one
  // end in the band; a stale value at the other end, at least 0.19 from the iso-value,
  // moves the vertex by at most (staleness / 0.19) of a spacing: below 0.25 spacing for a
  // staleness below 0.05 of the rest density (the pieces move slowly after the cut).
  EXPECT_LT(worst_near, 0.25);
  EXPECT_LE(unmatched_near, compared / 100);
  RecordProperty("worst_moved_spacings", std::to_string(worst_moved));
  RecordProperty("worst_near_iso_spacings", std::to_string(worst_near));
}

}  // namespace
}  // namespace sphcut
