#include "sphcut/io/mesh_files.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <locale>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "test_support.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

constexpr MeshFormat all_formats[] = {MeshFormat::Obj, MeshFormat::Ply, MeshFormat::Vtp};

using test_support::entries;
using test_support::read_file;
using test_support::shell_quote;
using test_support::TempDir;

// A closed latitude-longitude sphere (so indices run to several digits) with values of long
// binary expansions, and a few vertices replaced by values that expose any loss: -0, a
// subnormal, 0.1 + 0.2, the next double after 1, a huge and a tiny exponent.
TriangleMesh awkward_mesh() {
  constexpr Index rings = 9;
  constexpr Index segments = 14;
  TriangleMesh mesh;
  const double pi = std::acos(-1.0);
  for (Index r = 0; r <= rings; ++r)
    for (Index s = 0; s < segments; ++s) {
      const double theta = pi * r / rings;
      const double phi = 2 * pi * s / segments;
      const Vec3 normal(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                        std::cos(theta));
      mesh.normals.push_back(normal);
      mesh.vertices.push_back(Vec3(0.3, -1.0 / 7.0, 2.0 / 3.0) + 1.7 * normal);
    }
  // Quads between rings, split into two CCW triangles (the poles' degenerate ones too:
  // the writer does not judge geometry).
  for (Index r = 0; r < rings; ++r)
    for (Index s = 0; s < segments; ++s) {
      const Index a = r * segments + s;
      const Index b = r * segments + (s + 1) % segments;
      const Index c = a + segments;
      const Index d = b + segments;
      mesh.triangles.push_back({a, c, d});
      mesh.triangles.push_back({a, d, b});
    }
  mesh.vertices[0] = Vec3(-0.0, std::numeric_limits<double>::denorm_min(), 0.1 + 0.2);
  mesh.vertices[1] = Vec3(std::nextafter(1.0, 2.0), 6.02214076e23, -1.602176634e-19);
  mesh.vertices[2] = Vec3(1e300 * 1e-300 / 3.0, -123456789.123456789, 1e-300);
  mesh.normals[0] = Vec3(-0.0, 0.0, -1.0);
  mesh.normals[1] = Vec3(1.0, 1e-17, -1e-17).normalized();
  return mesh;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

bool same_bits(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
}

[[noreturn]] void malformed(const std::string& what) {
  throw std::runtime_error("malformed output: " + what);
}

std::vector<std::string_view> split(std::string_view text, char separator) {
  std::vector<std::string_view> parts;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = text.find(separator, begin);
    parts.push_back(text.substr(begin, end == std::string_view::npos ? end : end - begin));
    if (end == std::string_view::npos) return parts;
    begin = end + 1;
  }
}

std::vector<std::string_view> words(std::string_view text) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (std::isspace(static_cast<unsigned char>(text[i]))) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j]))) ++j;
    out.push_back(text.substr(i, j - i));
    i = j;
  }
  return out;
}

// from_chars: exact and locale-independent, and the whole token must be the number.
template <class Number>
Number parse(std::string_view token) {
  Number value{};
  const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
  if (result.ec != std::errc() || result.ptr != token.data() + token.size())
    malformed("'" + std::string(token) + "' is not a number");
  return value;
}

struct ParsedMesh {
  std::vector<std::string> comments;
  std::vector<Vec3> vertices;
  std::vector<Vec3> normals;
  std::vector<std::array<Index, 3>> triangles;
};

Vec3 parse_vec3(const std::vector<std::string_view>& w) {
  if (w.size() != 4) malformed("'" + std::string(w[0]) + "' line without 3 values");
  return {parse<double>(w[1]), parse<double>(w[2]), parse<double>(w[3])};
}

ParsedMesh parse_obj(std::string_view text) {
  if (text.empty() || text.back() != '\n') malformed("OBJ does not end with a newline");
  ParsedMesh mesh;
  auto lines = split(text.substr(0, text.size() - 1), '\n');
  for (const std::string_view line : lines) {
    if (line.starts_with('#')) {
      mesh.comments.emplace_back(line);
      continue;
    }
    const auto w = words(line);
    if (w.empty()) malformed("empty OBJ line");
    if (w[0] == "v") {
      mesh.vertices.push_back(parse_vec3(w));
    } else if (w[0] == "vn") {
      mesh.normals.push_back(parse_vec3(w));
    } else if (w[0] == "f") {
      if (w.size() != 4) malformed("face without 3 corners: " + std::string(line));
      std::array<Index, 3> triangle{};
      for (int k = 0; k < 3; ++k) {
        const auto parts = split(w[k + 1], '/');  // "a//a": vertex, no texture, normal
        if (parts.size() != 3 || !parts[1].empty()) malformed("corner " + std::string(w[k + 1]));
        const auto vertex = parse<Index>(parts[0]);
        const auto normal = parse<Index>(parts[2]);
        if (vertex != normal) malformed("corner with another normal: " + std::string(w[k + 1]));
        triangle[k] = vertex - 1;
      }
      mesh.triangles.push_back(triangle);
    } else {
      malformed("unexpected OBJ line: " + std::string(line));
    }
  }
  return mesh;
}

// Decoded from the bytes explicitly, so the test does not assume the host's byte order.
std::uint32_t le32(std::string_view bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (std::size_t k = 0; k < 4; ++k)
    value |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + k])) << (8 * k);
  return value;
}

struct ParsedPly {
  std::vector<std::array<float, 6>> vertices;  // x y z nx ny nz
  std::vector<std::array<Index, 3>> triangles;
};

ParsedPly parse_ply(std::string_view data, std::size_t vertices, std::size_t triangles) {
  constexpr std::string_view end_marker = "end_header\n";
  const std::size_t end = data.find(end_marker);
  if (end == std::string_view::npos) malformed("PLY without end_header");
  const std::string_view header = data.substr(0, end + end_marker.size());
  const std::string expected_header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment sphcut triangle mesh, counter-clockwise seen from outside\n"
      "element vertex " +
      std::to_string(vertices) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "element face " +
      std::to_string(triangles) + "\nproperty list uchar int vertex_indices\nend_header\n";
  if (header != expected_header) malformed("PLY header:\n" + std::string(header));
  const std::string_view body = data.substr(header.size());
  if (body.size() != vertices * 24 + triangles * 13)
    malformed("PLY body of " + std::to_string(body.size()) + " bytes");
  ParsedPly ply;
  std::size_t at = 0;
  for (std::size_t v = 0; v < vertices; ++v) {
    std::array<float, 6> values{};
    for (float& value : values) {
      value = std::bit_cast<float>(le32(body, at));
      at += 4;
    }
    ply.vertices.push_back(values);
  }
  for (std::size_t t = 0; t < triangles; ++t) {
    if (body[at++] != 3) malformed("face " + std::to_string(t) + " is not a triangle");
    std::array<Index, 3> triangle{};
    for (Index& i : triangle) {
      i = static_cast<Index>(le32(body, at));
      at += 4;
    }
    ply.triangles.push_back(triangle);
  }
  return ply;
}

// Value of the first `name="..."` attribute.
std::string attribute(std::string_view xml, std::string_view name) {
  const std::string key = std::string(name) + "=\"";
  const std::size_t begin = xml.find(key);
  if (begin == std::string_view::npos) malformed("no attribute " + std::string(name));
  const std::size_t value = begin + key.size();
  return std::string(xml.substr(value, xml.find('"', value) - value));
}

// Opening tag and text of the <DataArray Name="name">.
std::pair<std::string, std::string> data_array(std::string_view xml, std::string_view name) {
  const std::size_t tag = xml.find("Name=\"" + std::string(name) + "\"");
  if (tag == std::string_view::npos) malformed("no DataArray " + std::string(name));
  const std::size_t open = xml.rfind('<', tag);
  const std::size_t text = xml.find('>', tag) + 1;
  const std::size_t close = xml.find("</DataArray>", text);
  return {std::string(xml.substr(open, text - open)), std::string(xml.substr(text, close - text))};
}

template <class Number>
std::vector<Number> numbers(std::string_view text) {
  std::vector<Number> out;
  for (const auto word : words(text)) out.push_back(parse<Number>(word));
  return out;
}

std::vector<Vec3> tuples(const std::vector<double>& values) {
  if (values.size() % 3 != 0) malformed("array not of 3-tuples");
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < values.size(); i += 3)
    out.emplace_back(values[i], values[i + 1], values[i + 2]);
  return out;
}

ParsedMesh parse_vtp(std::string_view xml) {
  if (attribute(xml, "type") != "PolyData") malformed("not PolyData");
  if (xml.find("<PointData Normals=\"Normals\">") == std::string_view::npos)
    malformed("normals are not the active point normals");
  ParsedMesh mesh;
  const auto [normals_tag, normals] = data_array(xml, "Normals");
  const auto [points_tag, points] = data_array(xml, "Points");
  const auto [connectivity_tag, connectivity] = data_array(xml, "connectivity");
  const auto [offsets_tag, offsets] = data_array(xml, "offsets");
  for (const auto& tag : {normals_tag, points_tag}) {
    if (attribute(tag, "type") != "Float64" || attribute(tag, "NumberOfComponents") != "3")
      malformed("tuple array " + tag);
  }
  if (attribute(connectivity_tag, "type") != "Int32" || attribute(offsets_tag, "type") != "Int32")
    malformed("index arrays not Int32");
  mesh.vertices = tuples(numbers<double>(points));
  mesh.normals = tuples(numbers<double>(normals));
  const auto ids = numbers<Index>(connectivity);
  const auto ends = numbers<Index>(offsets);
  Index begin = 0;
  for (const Index end : ends) {
    if (end - begin != 3) malformed("polygon that is not a triangle");
    mesh.triangles.push_back({ids.at(static_cast<std::size_t>(begin)),
                              ids.at(static_cast<std::size_t>(begin) + 1),
                              ids.at(static_cast<std::size_t>(begin) + 2)});
    begin = end;
  }
  if (static_cast<std::size_t>(begin) != ids.size()) malformed("connectivity longer than offsets");
  if (attribute(xml, "NumberOfPoints") != std::to_string(mesh.vertices.size()) ||
      attribute(xml, "NumberOfPolys") != std::to_string(mesh.triangles.size()))
    malformed("Piece counts differ from the arrays");
  return mesh;
}

void expect_bit_exact(const std::vector<Vec3>& got, const std::vector<Vec3>& want,
                      const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < want.size(); ++i)
    for (int axis = 0; axis < 3; ++axis)
      ASSERT_TRUE(same_bits(got[i][axis], want[i][axis]))
          << what << " " << i << " axis " << axis << ": " << got[i][axis] << " vs "
          << want[i][axis];
}

void expect_same_mesh(const ParsedMesh& got, const TriangleMesh& want) {
  expect_bit_exact(got.vertices, want.vertices, "vertex");
  expect_bit_exact(got.normals, want.normals, "normal");
  EXPECT_EQ(got.triangles, want.triangles);
}

TEST(MeshFiles, ObjRoundTripIsBitExact) {
  const TriangleMesh mesh = awkward_mesh();
  const ParsedMesh parsed = parse_obj(mesh_file_contents(mesh, MeshFormat::Obj));
  ASSERT_EQ(parsed.comments.size(), 1u);
  EXPECT_TRUE(parsed.comments[0].starts_with("# sphcut triangle mesh")) << parsed.comments[0];
  expect_same_mesh(parsed, mesh);
}

TEST(MeshFiles, ObjLayout) {
  TriangleMesh mesh;
  mesh.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  mesh.normals = {Vec3(0, 0, 1), Vec3(0, 0, 1), Vec3(0, 0, 1)};
  mesh.triangles = {{0, 1, 2}};
  EXPECT_EQ(mesh_file_contents(mesh, MeshFormat::Obj),
            "# sphcut triangle mesh: 3 vertices, 1 triangles, counter-clockwise seen from "
            "outside\n"
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
            "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
            "f 1//1 2//2 3//3\n");
}

TEST(MeshFiles, PlyHoldsTheFloatCastValuesLittleEndian) {
  const TriangleMesh mesh = awkward_mesh();
  const ParsedPly ply = parse_ply(mesh_file_contents(mesh, MeshFormat::Ply), mesh.vertices.size(),
                                  mesh.triangles.size());
  ASSERT_EQ(ply.vertices.size(), mesh.vertices.size());
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    for (int axis = 0; axis < 3; ++axis) {
      const auto k = static_cast<std::size_t>(axis);
      ASSERT_TRUE(same_bits(ply.vertices[v][k], static_cast<float>(mesh.vertices[v][axis])))
          << "vertex " << v << " axis " << axis;
      ASSERT_TRUE(same_bits(ply.vertices[v][k + 3], static_cast<float>(mesh.normals[v][axis])))
          << "normal " << v << " axis " << axis;
    }
  EXPECT_EQ(ply.triangles, mesh.triangles);
}

TEST(MeshFiles, PlyBytesOfOneTriangle) {
  // Spelled out byte by byte: 1.0f is 0x3f800000, stored 00 00 80 3f.
  TriangleMesh mesh;
  mesh.vertices = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  mesh.normals = {Vec3(-2, 0, 0), Vec3(0, -2, 0), Vec3(0, 0, -2)};
  mesh.triangles = {{0, 1, 2}};
  const std::string ply = mesh_file_contents(mesh, MeshFormat::Ply);
  const std::string body = ply.substr(ply.find("end_header\n") + 11);
  const std::string one("\x00\x00\x80\x3f", 4);
  const std::string minus_two("\x00\x00\x00\xc0", 4);
  const std::string zero(4, '\0');
  const std::string expected = one + zero + zero + minus_two + zero + zero +  //
                               zero + one + zero + zero + minus_two + zero +  //
                               zero + zero + one + zero + zero + minus_two +  //
                               std::string("\x03", 1) + zero + std::string("\x01\0\0\0", 4) +
                               std::string("\x02\0\0\0", 4);
  EXPECT_EQ(body, expected);
}

TEST(MeshFiles, VtpRoundTripIsBitExact) {
  const TriangleMesh mesh = awkward_mesh();
  const std::string vtp = mesh_file_contents(mesh, MeshFormat::Vtp);
  expect_same_mesh(parse_vtp(vtp), mesh);
  EXPECT_NE(vtp.find("byte_order=\"LittleEndian\""), std::string::npos);
}

TEST(MeshFiles, EmptyMeshGivesValidEmptyFiles) {
  const TriangleMesh empty;
  const ParsedMesh obj = parse_obj(mesh_file_contents(empty, MeshFormat::Obj));
  EXPECT_EQ(obj.comments.size(), 1u);
  EXPECT_TRUE(obj.vertices.empty() && obj.normals.empty() && obj.triangles.empty());
  const ParsedPly ply = parse_ply(mesh_file_contents(empty, MeshFormat::Ply), 0, 0);
  EXPECT_TRUE(ply.vertices.empty() && ply.triangles.empty());
  const ParsedMesh vtp = parse_vtp(mesh_file_contents(empty, MeshFormat::Vtp));
  EXPECT_TRUE(vtp.vertices.empty() && vtp.normals.empty() && vtp.triangles.empty());
  TempDir dir;
  for (const MeshFormat format : all_formats) {
    const fs::path file = dir.path() / ("empty" + std::string(extension(format)));
    write_mesh_file(file, empty, format);
    EXPECT_EQ(read_file(file), mesh_file_contents(empty, format));
  }
}

TEST(MeshFiles, WritesTheContentsUnderTheExtension) {
  const TriangleMesh mesh = awkward_mesh();
  TempDir dir;
  for (const MeshFormat format : all_formats) {
    const fs::path file = dir.path() / ("surface" + std::string(extension(format)));
    write_mesh_file(file, mesh, format);
    EXPECT_EQ(read_file(file), mesh_file_contents(mesh, format));
    EXPECT_EQ(file.extension().string(), extension(format));
  }
  EXPECT_EQ(entries(dir.path()),
            (std::vector<std::string>{"surface.obj", "surface.ply", "surface.vtp"}));
}

// Thousands grouping and a decimal comma in the global C++ locale must change nothing.
struct CommaPunct : std::numpunct<char> {
  char do_decimal_point() const override { return ','; }
  char do_thousands_sep() const override { return '.'; }
  std::string do_grouping() const override { return "\3"; }
};

TEST(MeshFiles, OutputDoesNotDependOnTheGlobalLocale) {
  const TriangleMesh mesh = awkward_mesh();
  std::vector<std::string> classic;
  for (const MeshFormat format : all_formats) classic.push_back(mesh_file_contents(mesh, format));
  const std::locale previous =
      std::locale::global(std::locale(std::locale::classic(), new CommaPunct));
  std::vector<std::string> comma;
  for (const MeshFormat format : all_formats) comma.push_back(mesh_file_contents(mesh, format));
  std::locale::global(previous);
  EXPECT_EQ(comma, classic);
}

struct Refusal {
  const char* label;
  void (*spoil)(TriangleMesh&);
  std::vector<std::string> message_parts;
};

const std::vector<Refusal>& refusals() {
  static const std::vector<Refusal> cases = {
      {"index past the end",
       [](TriangleMesh& m) { m.triangles[7][1] = static_cast<Index>(m.vertices.size()); },
       {"triangle 7", "vertex index 140", "[0, 140)"}},
      {"negative index",
       [](TriangleMesh& m) { m.triangles[0][2] = -1; },
       {"triangle 0", "vertex index -1"}},
      {"missing normal",
       [](TriangleMesh& m) { m.normals.pop_back(); },
       {"140 vertices", "139 normals"}},
      {"NaN position",
       [](TriangleMesh& m) { m.vertices[5].y() = std::numeric_limits<double>::quiet_NaN(); },
       {"position of vertex 5", "y = nan"}},
      {"infinite normal",
       [](TriangleMesh& m) { m.normals[3].z() = -std::numeric_limits<double>::infinity(); },
       {"normal of vertex 3", "z = -inf"}},
  };
  return cases;
}

void expect_message(const std::string& message, const std::vector<std::string>& parts) {
  for (const auto& part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
}

TEST(MeshFiles, InvalidMeshesAreRefusedAndNothingIsWritten) {
  TempDir dir;
  for (const Refusal& refusal : refusals())
    for (const MeshFormat format : all_formats) {
      SCOPED_TRACE(std::string(refusal.label) + " " + std::string(extension(format)));
      TriangleMesh mesh = awkward_mesh();
      refusal.spoil(mesh);
      try {
        (void)mesh_file_contents(mesh, format);
        ADD_FAILURE() << "mesh_file_contents accepted it";
      } catch (const std::invalid_argument& e) {
        expect_message(e.what(), refusal.message_parts);
      }
      const fs::path file = dir.path() / ("bad" + std::string(extension(format)));
      try {
        write_mesh_file(file, mesh, format);
        ADD_FAILURE() << "write_mesh_file accepted it";
      } catch (const std::invalid_argument& e) {
        expect_message(e.what(), refusal.message_parts);
        expect_message(e.what(), {file.string()});
      }
      EXPECT_TRUE(entries(dir.path()).empty());  // no file, no temporary
    }
}

TEST(MeshFiles, RefusedMeshLeavesAnExistingFileUnchanged) {
  TempDir dir;
  const fs::path file = dir.path() / "surface.ply";
  write_mesh_file(file, awkward_mesh(), MeshFormat::Ply);
  const std::string before = read_file(file);
  TriangleMesh bad = awkward_mesh();
  bad.triangles.back()[0] = 1000;
  EXPECT_THROW(write_mesh_file(file, bad, MeshFormat::Ply), std::invalid_argument);
  EXPECT_EQ(read_file(file), before);
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"surface.ply"});
}

TEST(MeshFiles, PlyRefusesValuesBeyondFloatButTextFormatsKeepThem) {
  TriangleMesh mesh = awkward_mesh();
  mesh.vertices[4].x() = -1e300;
  try {
    (void)mesh_file_contents(mesh, MeshFormat::Ply);
    ADD_FAILURE() << "PLY accepted a value beyond the float range";
  } catch (const std::invalid_argument& e) {
    expect_message(e.what(), {"position of vertex 4", "x = -1e+300", "float"});
  }
  expect_same_mesh(parse_obj(mesh_file_contents(mesh, MeshFormat::Obj)), mesh);
  expect_same_mesh(parse_vtp(mesh_file_contents(mesh, MeshFormat::Vtp)), mesh);
  // The largest float itself still fits.
  mesh.vertices[4].x() = static_cast<double>(std::numeric_limits<float>::max());
  EXPECT_NO_THROW((void)mesh_file_contents(mesh, MeshFormat::Ply));
}

TEST(MeshFiles, MissingDirectoryThrowsNamingThePath) {
  TempDir dir;
  const fs::path file = dir.path() / "missing" / "surface.obj";
  for (const MeshFormat format : all_formats) {
    try {
      write_mesh_file(file, awkward_mesh(), format);
      ADD_FAILURE() << "expected std::runtime_error";
    } catch (const std::runtime_error& e) {
      expect_message(e.what(), {file.string(), "does not exist"});
    }
  }
  EXPECT_TRUE(entries(dir.path()).empty());
}

TEST(MeshFiles, ParseMeshFormat) {
  for (const MeshFormat format : all_formats) {
    const std::string_view ext = extension(format);
    ASSERT_EQ(ext.front(), '.');
    EXPECT_EQ(parse_mesh_format(ext.substr(1)), format);
  }
  EXPECT_EQ(parse_mesh_format("obj"), MeshFormat::Obj);
  EXPECT_EQ(parse_mesh_format("ply"), MeshFormat::Ply);
  EXPECT_EQ(parse_mesh_format("vtp"), MeshFormat::Vtp);
  for (const std::string bad : {"stl", "", "OBJ", ".obj", "obj ", "vtu"}) {
    try {
      (void)parse_mesh_format(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      expect_message(e.what(), {"'" + bad + "'", "obj, ply, vtp"});
    }
  }
}

// VTK's own readers (vtkXMLPolyDataReader, vtkPLYReader, vtkOBJReader) load the files, so
// that "ParaView can open it" is tested rather than assumed, as tests/io/read_vtk.py does
// for the particle output. Exits 0 when all matches, 1 on a mismatch, 3 if vtk is missing.
constexpr const char* vtk_check_script = R"PY(
import json, struct, sys
try:
    from vtkmodules.vtkCommonCore import vtkStringOutputWindow, vtkOutputWindow
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.vtkIOPLY import vtkPLYReader
    from vtkmodules.vtkIOGeometry import vtkOBJReader
except ImportError as error:
    print(f"cannot import vtk ({error}); install python3-vtk9", file=sys.stderr)
    sys.exit(3)

VTK_TRIANGLE, VTK_FLOAT, VTK_DOUBLE = 5, 10, 11
failures = []
def check(condition, message):
    if not condition:
        failures.append(message)
    return condition

# VTK reports parse problems through its output window instead of raising.
log = vtkStringOutputWindow()
vtkOutputWindow.SetInstance(log)
to_float = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]

for path, kind in zip(sys.argv[1::2], sys.argv[2::2]):
    with open(path + ".json") as f:
        want = json.load(f)
    reader = {"vtp": vtkXMLPolyDataReader, "ply": vtkPLYReader, "obj": vtkOBJReader}[kind]()
    if kind == "vtp":
        check(reader.CanReadFile(path), f"{path}: VTK cannot read it as a .vtp")
    seen = len(log.GetOutput())
    reader.SetFileName(path)
    reader.Update()
    messages = log.GetOutput()[seen:]
    check(not messages.strip(), f"{path}: VTK reported: {messages.strip()}")
    mesh = reader.GetOutput()
    n, m = len(want["points"]), len(want["triangles"])
    if not (check(mesh.GetNumberOfPoints() == n, f"{path}: {mesh.GetNumberOfPoints()} points, expected {n}")
            and check(mesh.GetNumberOfPolys() == m, f"{path}: {mesh.GetNumberOfPolys()} polys, expected {m}")):
        continue
    for c in range(mesh.GetNumberOfCells()):
        ids = [mesh.GetCell(c).GetPointId(k) for k in range(mesh.GetCell(c).GetNumberOfPoints())]
        if not check(mesh.GetCellType(c) == VTK_TRIANGLE and ids == want["triangles"][c],
                     f"{path}: cell {c} is {ids}, expected triangle {want['triangles'][c]}"):
            break
    if n == 0:
        continue  # vtkOBJReader makes no normals array for an empty file
    normals = mesh.GetPointData().GetNormals()
    if not check(normals is not None and normals.GetNumberOfTuples() == n
                 and normals.GetNumberOfComponents() == 3, f"{path}: no point normals"):
        continue
    # .vtp holds doubles exactly, .ply floats exactly; vtkOBJReader stores floats itself.
    if kind == "vtp":
        check(normals.GetDataType() == VTK_DOUBLE and mesh.GetPoints().GetDataType() == VTK_DOUBLE,
              f"{path}: arrays are not Float64")
        same = lambda got, x: got == x
    else:
        if kind == "ply":
            check(normals.GetDataType() == VTK_FLOAT, f"{path}: normals not float")
        same = lambda got, x: got == to_float(x)
    for i in range(n):
        for label, got, expected in (("point", mesh.GetPoint(i), want["points"][i]),
                                     ("normal", normals.GetTuple3(i), want["normals"][i])):
            if not check(all(same(g, x) for g, x in zip(got, expected)),
                         f"{path}: {label} {i} is {list(got)}, expected {expected}"):
                break
for message in failures[:30]:
    print("mesh check:", message, file=sys.stderr)
sys.exit(1 if failures else 0)
)PY";

nlohmann::json expected_json(const TriangleMesh& mesh) {
  auto to_json = [](const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json out = {{"points", nlohmann::json::array()},
                        {"normals", nlohmann::json::array()},
                        {"triangles", nlohmann::json::array()}};
  for (const Vec3& v : mesh.vertices) out["points"].push_back(to_json(v));
  for (const Vec3& n : mesh.normals) out["normals"].push_back(to_json(n));
  for (const auto& t : mesh.triangles) out["triangles"].push_back({t[0], t[1], t[2]});
  return out;
}

// Runs the script on (file, kind) pairs; returns the exit status.
int run_vtk_check(const fs::path& dir, const std::vector<std::pair<fs::path, std::string>>& files) {
  const fs::path script = dir / "check_mesh.py";
  std::ofstream(script) << vtk_check_script;
  // /usr/bin/python3 explicitly: the python3 first on PATH may lack the vtk module.
  std::string command = "/usr/bin/python3 " + shell_quote(script.string());
  // Appended piecewise: `" " + string` trips a false -Wrestrict in GCC 12 (PR 105329).
  for (const auto& [file, kind] : files) {
    command += ' ';
    command += shell_quote(file.string());
    command += ' ';
    command += kind;
  }
  const int status = std::system(command.c_str());
  EXPECT_TRUE(WIFEXITED(status)) << command;
  return WEXITSTATUS(status);
}

TEST(MeshFiles, VtkReadersLoadEveryFormat) {
  // The sphere without the subnormal and the huge values: vtkOBJReader parses into floats,
  // and what it makes of values beyond float precision is VTK's business, not ours.
  TriangleMesh mesh = awkward_mesh();
  mesh.vertices[0] = Vec3(-0.0, 0.1 + 0.2, 1.0 / 3.0);
  mesh.vertices[1] = Vec3(std::nextafter(1.0, 2.0), -2.5, 4.75);
  mesh.vertices[2] = Vec3(1e-3 / 7.0, -12.375, 0.0);
  TempDir dir;
  std::vector<std::pair<fs::path, std::string>> files;
  for (const MeshFormat format : all_formats) {
    const std::string kind(extension(format).substr(1));
    const fs::path file = dir.path() / ("surface" + std::string(extension(format)));
    write_mesh_file(file, mesh, format);
    std::ofstream(file.string() + ".json") << expected_json(mesh).dump();
    files.emplace_back(file, kind);
  }
  // The empty files too: a frame whose surface is empty must still open.
  for (const MeshFormat format : all_formats) {
    const fs::path empty = dir.path() / ("empty" + std::string(extension(format)));
    write_mesh_file(empty, TriangleMesh{}, format);
    std::ofstream(empty.string() + ".json") << expected_json(TriangleMesh{}).dump();
    files.emplace_back(empty, std::string(extension(format).substr(1)));
  }
  const int status = run_vtk_check(dir.path(), files);
  EXPECT_NE(status, 3) << "python3-vtk9 is not installed (scripts/setup.sh)";
  EXPECT_EQ(status, 0);
}

}  // namespace
}  // namespace sphcut
