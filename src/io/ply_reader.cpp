// PLY, ASCII and binary of either byte order (no Debian package reads it; the format is
// small). Reads element "vertex" (x, y, z of any scalar type) and element "face" (list
// "vertex_indices" or "vertex_index"); every other element and property is skipped.
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "mesh_reading.hpp"
#include "number_text.hpp"
#include "sphcut/io/mesh_import.hpp"

namespace sphcut {
namespace {

using mesh_reading::fail;

enum class Scalar : std::uint8_t { I8, U8, I16, U16, I32, U32, F32, F64 };

bool scalar_of(std::string_view word, Scalar& s) {
  struct Name {
    std::string_view a, b;
    Scalar s;
  };
  static constexpr Name names[] = {
      {"char", "int8", Scalar::I8},      {"uchar", "uint8", Scalar::U8},
      {"short", "int16", Scalar::I16},   {"ushort", "uint16", Scalar::U16},
      {"int", "int32", Scalar::I32},     {"uint", "uint32", Scalar::U32},
      {"float", "float32", Scalar::F32}, {"double", "float64", Scalar::F64}};
  for (const Name& n : names)
    if (word == n.a || word == n.b) {
      s = n.s;
      return true;
    }
  return false;
}

std::size_t size_of(Scalar s) {
  switch (s) {
    case Scalar::I8:
    case Scalar::U8:
      return 1;
    case Scalar::I16:
    case Scalar::U16:
      return 2;
    case Scalar::I32:
    case Scalar::U32:
    case Scalar::F32:
      return 4;
    case Scalar::F64:
      return 8;
  }
  return 1;
}

bool is_integer(Scalar s) { return s != Scalar::F32 && s != Scalar::F64; }

struct Property {
  std::string name;
  bool list = false;
  Scalar count{};  // list only
  Scalar value{};
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

enum class Encoding { Ascii, Little, Big };

// Values of the body, read one at a time.
class Body {
 public:
  Body(std::string_view data, Encoding encoding, const std::string& name)
      : data_(data), encoding_(encoding), name_(name), tokens_(data) {}

  double read(Scalar s, const std::string& what) {
    if (encoding_ == Encoding::Ascii) {
      const std::string_view t = tokens_.next();
      double v = 0;
      if (t.empty()) fail(name_, what + ": the file ends early");
      if (!number_text::parse(t, v))
        fail(name_, what + ": \"" + std::string(t.substr(0, 40)) + "\" is not a number");
      return v;
    }
    const std::size_t n = size_of(s);
    if (data_.size() - pos_ < n)
      fail(name_, what + ": the file ends early (byte " + std::to_string(pos_) + ")");
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool reverse = (encoding_ == Encoding::Big) != (std::endian::native == std::endian::big);
    if (reverse)
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    switch (s) {
      case Scalar::I8: {
        std::int8_t v;
        std::memcpy(&v, b, 1);
        return v;
      }
      case Scalar::U8:
        return b[0];
      case Scalar::I16: {
        std::int16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case Scalar::U16: {
        std::uint16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case Scalar::I32: {
        std::int32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case Scalar::U32: {
        std::uint32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case Scalar::F32: {
        float v;
        std::memcpy(&v, b, 4);
        return static_cast<double>(v);
      }
      case Scalar::F64: {
        double v;
        std::memcpy(&v, b, 8);
        return v;
      }
    }
    return 0;
  }

 private:
  std::string_view data_;
  Encoding encoding_;
  const std::string& name_;
  mesh_reading::Tokens tokens_;
  std::size_t pos_ = 0;
};

}  // namespace

TriangleMesh parse_ply(std::string_view bytes, const std::string& name) {
  // Header: lines up to "end_header".
  const std::size_t header_end = bytes.find("end_header");
  if (bytes.substr(0, 3) != "ply") fail(name, "does not start with \"ply\"");
  if (header_end == std::string_view::npos) fail(name, "no \"end_header\" line");
  std::size_t body_start = bytes.find('\n', header_end);
  body_start = body_start == std::string_view::npos ? bytes.size() : body_start + 1;
  mesh_reading::Tokens header(bytes.substr(0, header_end + 10));
  header.next();  // "ply"
  Encoding encoding = Encoding::Ascii;
  bool have_format = false;
  std::vector<Element> elements;
  for (;;) {
    const std::string_view word = header.next();
    const std::string at = "header line " + std::to_string(header.line());
    if (word == "end_header") break;
    if (word == "comment" || word == "obj_info") {
      header.skip_line();
    } else if (word == "format") {
      const std::string_view f = header.next(true);
      if (f == "ascii")
        encoding = Encoding::Ascii;
      else if (f == "binary_little_endian")
        encoding = Encoding::Little;
      else if (f == "binary_big_endian")
        encoding = Encoding::Big;
      else
        fail(name, at + ": unknown format \"" + std::string(f.substr(0, 40)) + "\"");
      if (header.next(true) != "1.0") fail(name, at + ": only PLY version 1.0 is read");
      have_format = true;
    } else if (word == "element") {
      Element e;
      e.name = std::string(header.next(true));
      double count = 0;
      if (!number_text::parse(header.next(true), count) || count < 0 || count > 4e9 ||
          std::trunc(count) != count)
        fail(name, at + ": element \"" + e.name + "\" needs a whole, non-negative count");
      e.count = static_cast<std::uint64_t>(count);
      elements.push_back(std::move(e));
    } else if (word == "property") {
      if (elements.empty()) fail(name, at + ": a property before any element");
      Property p;
      std::string_view type = header.next(true);
      if (type == "list") {
        p.list = true;
        if (!scalar_of(header.next(true), p.count) || !is_integer(p.count))
          fail(name, at + ": a list needs an integer count type");
        type = header.next(true);
      }
      if (!scalar_of(type, p.value))
        fail(name, at + ": unknown property type \"" + std::string(type.substr(0, 40)) + "\"");
      p.name = std::string(header.next(true));
      if (p.name.empty()) fail(name, at + ": a property without a name");
      elements.back().properties.push_back(std::move(p));
    } else {
      fail(name, at + ": unknown header keyword \"" + std::string(word.substr(0, 40)) + "\"");
    }
  }
  if (!have_format) fail(name, "no \"format\" line in the header");

  TriangleMesh mesh;
  Body body(bytes.substr(body_start), encoding, name);
  bool have_vertices = false;
  for (const Element& e : elements) {
    if (e.count > 0 && e.properties.empty())
      fail(name, "element \"" + e.name + "\" has " + std::to_string(e.count) +
                     " items but no properties");
    const bool vertices = e.name == "vertex";
    const bool faces = e.name == "face";
    int axis_of[3] = {-1, -1, -1};  // property index of x, y, z
    int indices_of = -1;
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const Property& p = e.properties[k];
      if (vertices && !p.list && (p.name == "x" || p.name == "y" || p.name == "z"))
        axis_of[p.name[0] - 'x'] = static_cast<int>(k);
      if (faces && p.list && (p.name == "vertex_indices" || p.name == "vertex_index"))
        indices_of = static_cast<int>(k);
    }
    if (vertices) {
      for (int a = 0; a < 3; ++a)
        if (axis_of[a] < 0)
          fail(name, std::string("element vertex has no property \"") + static_cast<char>('x' + a) +
                         "\"");
      have_vertices = true;
    }
    if (faces && indices_of < 0) fail(name, "element face has no list property \"vertex_indices\"");
    if (faces && !have_vertices) fail(name, "element face comes before element vertex");
    for (std::uint64_t item = 0; item < e.count; ++item) {
      Vec3 v = Vec3::Zero();
      const std::string what = "element " + e.name + " " + std::to_string(item);
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (!p.list) {
          const double value = body.read(p.value, what);
          for (int a = 0; a < 3; ++a)
            if (vertices && axis_of[a] == static_cast<int>(k)) v[a] = value;
          continue;
        }
        const double n = body.read(p.count, what);
        // ASCII counts are any number: a cast of one beyond uint64 would be undefined.
        if (!(n >= 0 && n <= 4e9) || std::trunc(n) != n)
          fail(name, what + ": a list length that is not a whole number in [0, 4e9]");
        const bool wanted = faces && indices_of == static_cast<int>(k);
        if (wanted && n < 3)
          fail(name, what + ": a face with " + std::to_string(static_cast<long long>(n)) +
                         " corners (at least 3 needed)");
        std::vector<Index> corners;
        for (std::uint64_t i = 0; i < static_cast<std::uint64_t>(n); ++i) {
          const double c = body.read(p.value, what);
          if (!wanted) continue;
          if (!(c >= 0 && c < static_cast<double>(mesh.vertices.size())) || std::trunc(c) != c)
            fail(name, what + ": vertex index " + std::to_string(c) + " is not one of the " +
                           std::to_string(mesh.vertices.size()) + " vertices");
          corners.push_back(static_cast<Index>(c));
        }
        for (std::size_t i = 1; i + 1 < corners.size(); ++i)
          mesh.triangles.push_back({corners[0], corners[i], corners[i + 1]});
      }
      if (vertices) {
        if (!v.allFinite()) fail(name, what + ": a coordinate is not finite");
        if (mesh.vertices.size() >= static_cast<std::size_t>(INT32_MAX))
          fail(name, "more vertices than Index can address");
        mesh.vertices.push_back(v);
      }
    }
  }
  compute_vertex_normals(mesh);
  return mesh;
}

}  // namespace sphcut
