#include "sphcut/io/mesh_import.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "../../fuzz/mesh_reader_check.hpp"
#include "../shape/test_meshes.hpp"
#include "sphcut/io/mesh_files.hpp"

namespace sphcut {
namespace {

using test_meshes::uv_sphere;

// Same triangles (as corner positions) in the same order.
void expect_same_triangles(const TriangleMesh& a, const TriangleMesh& b, Real tolerance) {
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t t = 0; t < a.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c)
      EXPECT_LE((a.vertices[static_cast<std::size_t>(a.triangles[t][c])] -
                 b.vertices[static_cast<std::size_t>(b.triangles[t][c])])
                    .norm(),
                tolerance)
          << "triangle " << t << " corner " << c;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(MeshImport, AsciiStlMergesSharedCornersExactly) {
  const TriangleMesh sphere = uv_sphere(0.5, Vec3(1, 2, 3), 12, 6);
  const TriangleMesh read = parse_stl(test_meshes::ascii_stl(sphere));
  // %.17g round-trips doubles, so every shared corner is merged again.
  EXPECT_EQ(read.vertices.size(), sphere.vertices.size());
  expect_same_triangles(read, sphere, 0);
  EXPECT_EQ(read.normals.size(), read.vertices.size());
}

TEST(MeshImport, BinaryStlStartingWithSolidIsReadAsBinary) {
  const TriangleMesh sphere = uv_sphere(0.5, Vec3(1, 2, 3), 12, 6);
  const TriangleMesh read = parse_stl(test_meshes::binary_stl(sphere));
  EXPECT_EQ(read.vertices.size(), sphere.vertices.size());
  // float storage: the coordinates (about 3) round to within 3 * 2^-24.
  expect_same_triangles(read, sphere, 1e-6);
}

TEST(MeshImport, PlyBinaryAndObjAsWrittenBySphcutReadBack) {
  const TriangleMesh sphere = uv_sphere(0.5, Vec3(1, 2, 3), 12, 6);
  const TriangleMesh ply = parse_ply(mesh_file_contents(sphere, MeshFormat::Ply));
  expect_same_triangles(ply, sphere, 1e-6);  // PLY floats, as above
  const TriangleMesh obj = parse_obj(mesh_file_contents(sphere, MeshFormat::Obj));
  // OBJ text is exact, but tinyobjloader's number parser may round the last bit.
  expect_same_triangles(obj, sphere, 1e-15);
}

TEST(MeshImport, AsciiAndBigEndianPlyWithQuadsAndExtraProperties) {
  // A unit cube of six quads (fans of two triangles each), with an extra vertex property and
  // an extra element, in ASCII.
  const std::string ascii =
      "ply\nformat ascii 1.0\ncomment a cube\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar red\nelement face 6\n"
      "property list uchar int vertex_indices\nelement edge 1\nproperty int vertex1\n"
      "property int vertex2\nend_header\n"
      "0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n0 0 1 1\n1 0 1 1\n1 1 1 1\n0 1 1 1\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n0 1\n";
  const TriangleMesh cube = parse_ply(ascii);
  ASSERT_EQ(cube.vertices.size(), 8u);
  ASSERT_EQ(cube.triangles.size(), 12u);
  // The same in big-endian binary, double coordinates and ushort count.
  std::string big =
      "ply\nformat binary_big_endian 1.0\nelement vertex 8\nproperty double x\n"
      "property double y\nproperty double z\nelement face 6\n"
      "property list ushort uint vertex_indices\nend_header\n";
  auto put = [&big](const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    for (std::size_t i = 0; i < n; ++i) big += c[n - 1 - i];  // little-endian host
  };
  for (const Vec3& v : cube.vertices)
    for (int a = 0; a < 3; ++a) put(&v[a], 8);
  const unsigned quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : quads) {
    const std::uint16_t four = 4;
    put(&four, 2);
    for (unsigned v : q) put(&v, 4);
  }
  expect_same_triangles(parse_ply(big), cube, 0);
}

TEST(MeshImport, ObjQuadsAreTriangulated) {
  const std::string obj =
      "# cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "mtllib none.mtl\nf 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
  const TriangleMesh cube = parse_obj(obj);
  EXPECT_EQ(cube.vertices.size(), 8u);
  EXPECT_EQ(cube.triangles.size(), 12u);
}

TEST(MeshImport, MalformedFilesGiveMessagesSayingWhatAndWhere) {
  const TriangleMesh sphere = uv_sphere(0.5, Vec3::Zero(), 8, 4);
  std::string binary = test_meshes::binary_stl(sphere);
  binary.resize(binary.size() - 10);
  binary.replace(0, 5, "xxxxx");
  EXPECT_NE(message_of([&] { parse_stl(binary, "a.stl"); }).find("a.stl: binary STL header says"),
            std::string::npos);
  EXPECT_NE(message_of([] {
              parse_stl("solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 zero\n", "b.stl");
            }).find("b.stl: line 4: vertex coordinate \"zero\" is not a finite number"),
            std::string::npos);
  EXPECT_NE(message_of([] {
              parse_ply(
                  "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n3 0 0 7\n",
                  "c.ply");
            }).find("c.ply: element face 0: vertex index 7"),
            std::string::npos);
  EXPECT_NE(message_of([] {
              parse_ply(
                  "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float "
                  "x\nproperty float y\nproperty float z\nend_header\n\x01\x02",
                  "d.ply");
            }).find("d.ply: element vertex 0: the file ends early"),
            std::string::npos);
  EXPECT_NE(message_of([] { parse_obj("v 0 0 0\nf 1 2 3\n", "e.obj"); }).find("e.obj: "),
            std::string::npos);
  EXPECT_NE(message_of([] { mesh_file_format("f.stlx"); }).find("unknown mesh extension"),
            std::string::npos);
}

TEST(MeshImport, ReadsFilesByExtensionAndPlacesThem) {
  const TriangleMesh sphere = uv_sphere(0.5, Vec3::Zero(), 12, 6);
  const auto dir = std::filesystem::temp_directory_path() / "sphcut_mesh_import_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.STL", std::ios::binary) << test_meshes::ascii_stl(sphere);
  const TriangleMesh read = read_mesh_file(dir / "s.STL");
  EXPECT_EQ(read.triangles.size(), sphere.triangles.size());
  EXPECT_THROW(read_mesh_file(dir / "missing.obj"), std::runtime_error);
  std::filesystem::remove_all(dir);

  MeshPlacement p;
  p.scale = 2;
  p.rotate_degrees = Vec3(0, 0, 90);
  p.translate = Vec3(1, 0, 0);
  TriangleMesh one;
  one.vertices = {Vec3(1, 0, 0)};
  one.normals = {Vec3(1, 0, 0)};
  const TriangleMesh placed = place_mesh(one, p);
  // (1,0,0) scaled to (2,0,0), turned 90 degrees about z to (0,2,0), moved to (1,2,0).
  EXPECT_NEAR((placed.vertices[0] - Vec3(1, 2, 0)).norm(), 0, 1e-15);
  EXPECT_NEAR((placed.normals[0] - Vec3(0, 1, 0)).norm(), 0, 1e-15);
  p.scale = 0;
  EXPECT_THROW(place_mesh(one, p), std::invalid_argument);
}

// The seed corpora of the mesh reader fuzz targets (fuzz/corpus/*_reader/) through the fuzz
// targets' own check: each is read into a consistent mesh or refused with a message.
TEST(MeshImport, FuzzSeedCorporaPassTheFuzzCheck) {
  const std::filesystem::path fuzz = std::filesystem::path(SPHCUT_SOURCE_DIR) / "fuzz" / "corpus";
  const std::pair<const char*, MeshFileFormat> targets[] = {{"stl_reader", MeshFileFormat::Stl},
                                                            {"obj_reader", MeshFileFormat::Obj},
                                                            {"ply_reader", MeshFileFormat::Ply}};
  for (const auto& [name, format] : targets) {
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(fuzz / name)) {
      std::ifstream in(e.path(), std::ios::binary);
      std::ostringstream bytes;
      bytes << in.rdbuf();
      SCOPED_TRACE(e.path().string());
      fuzz::check_mesh_input(bytes.str(), format);  // aborts on a finding
      ++files;
    }
    EXPECT_GT(files, 0) << name;
  }
  // The shipped seeds that are meshes read as the tetrahedron they are.
  EXPECT_EQ(
      read_mesh_file(fuzz / "ply_reader" / "tetrahedron_binary_big_endian.ply").triangles.size(),
      4u);
}

}  // namespace
}  // namespace sphcut
