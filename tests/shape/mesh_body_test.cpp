#include "sphcut/shape/mesh_body.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <numeric>

#include "test_meshes.hpp"

namespace sphcut {
namespace {

Real material_volume(const BoxBody& body) {
  const auto n = std::count(body.inside.begin(), body.inside.end(), std::uint8_t{1});
  return static_cast<Real>(n) * body.spacing * body.spacing * body.spacing;
}

std::string message_of(const TriangleMesh& mesh, Real spacing) {
  try {
    sample_mesh_body(mesh, spacing, "organ.stl");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(MeshBody, SphereVolumeWithinTwoPercentAtTwentyParticlesPerDiameter) {
  const Real r = 0.05;  // a 10 cm sphere, SI
  // 96 x 48 facets: the polyhedron's volume is 0.2 % below the sphere's.
  const TriangleMesh sphere = test_meshes::uv_sphere(r, Vec3(0.3, -0.1, 0.2), 96, 48);
  const BoxBody body = sample_mesh_body(sphere, 2 * r / 20, "sphere");
  const Real exact = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const Real error = material_volume(body) / exact - 1;
  std::printf("sphere, 20 per diameter: %d x %d x %d lattice, volume error %+.3f %%\n",
              body.counts[0], body.counts[1], body.counts[2], 100 * error);
  EXPECT_LT(std::abs(error), 0.02);  // the bound
  EXPECT_EQ(body.counts, (Int3{20, 20, 20}));
}

TEST(MeshBody, InwardWoundAndSlightlyHoledMeshesAreAccepted) {
  TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3::Zero(), 48, 24);
  const BoxBody reference = sample_mesh_body(sphere, 0.1, "sphere");
  TriangleMesh inward = sphere;
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  EXPECT_EQ(sample_mesh_body(inward, 0.1, "inward").inside, reference.inside);
  TriangleMesh holed = sphere;
  holed.triangles.erase(holed.triangles.begin() + 500, holed.triangles.begin() + 504);
  const BoxBody body = sample_mesh_body(holed, 0.1, "holed");
  // The four missing facets blur w only within about a facet of the hole: at most a few
  // lattice points change.
  const auto changed = std::inner_product(body.inside.begin(), body.inside.end(),
                                          reference.inside.begin(), std::size_t{0}, std::plus<>(),
                                          [](auto a, auto b) { return std::size_t(a != b); });
  EXPECT_LE(changed, 4u);
}

TEST(MeshBody, BrokenMeshesAreRefusedSayingWhatIsWrong) {
  EXPECT_EQ(message_of(TriangleMesh{}, 0.1), "organ.stl: the mesh is empty (no triangles)");

  // Open: the upper half of the sphere removed.
  TriangleMesh sphere = test_meshes::uv_sphere(1.0, Vec3::Zero(), 24, 12);
  TriangleMesh open = sphere;
  open.triangles.resize(open.triangles.size() / 2);
  const std::string open_message = message_of(open, 0.1);
  EXPECT_NE(open_message.find("organ.stl: inside is undefined at"), std::string::npos)
      << open_message;
  EXPECT_NE(open_message.find("open or self-intersecting"), std::string::npos);
  EXPECT_NE(open_message.find("24 boundary edges"), std::string::npos) << open_message;

  // Self-intersecting: a smaller sphere overlapping the first, wound the other way, so that
  // w = 0 where both overlap and w = -1 in the part of the small one outside the large one.
  TriangleMesh twisted = sphere;
  const Index offset = static_cast<Index>(sphere.vertices.size());
  for (const Vec3& v : sphere.vertices) twisted.vertices.push_back(0.5 * v + Vec3(0.8, 0, 0));
  for (auto t : sphere.triangles)
    twisted.triangles.push_back({t[0] + offset, t[2] + offset, t[1] + offset});
  const std::string twisted_message = message_of(twisted, 0.1);
  EXPECT_NE(twisted_message.find("inside is undefined"), std::string::npos) << twisted_message;

  // Flat: all vertices in one plane.
  TriangleMesh flat = sphere;
  for (Vec3& v : flat.vertices) v.z() = 0;
  EXPECT_NE(message_of(flat, 0.1).find("encloses no volume"), std::string::npos);

  TriangleMesh bad_index = sphere;
  bad_index.triangles[3][1] = 9999;
  EXPECT_NE(message_of(bad_index, 0.1).find("triangle 3 has vertex index 9999"), std::string::npos);
  // Spacing 1.5: the 2 x 2 x 2 points lie 1.3 from the centre of the unit sphere.
  EXPECT_NE(message_of(sphere, 1.5).find("thinner than the spacing"), std::string::npos);
  EXPECT_NE(message_of(sphere, -1).find("spacing = -1"), std::string::npos);
}

}  // namespace
}  // namespace sphcut
