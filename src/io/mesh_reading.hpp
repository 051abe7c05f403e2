#pragma once
// What the mesh readers share (private to src/io): a whitespace tokenizer that counts
// lines, bit-exact vertex merging, and the checks every reader applies.
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut::mesh_reading {

[[noreturn]] inline void fail(const std::string& name, const std::string& what) {
  throw std::invalid_argument(name + ": " + what);
}

// Tokens of a text, separated by blanks; line() is the 1-based line of the last token.
class Tokens {
 public:
  explicit Tokens(std::string_view text) : text_(text) {}
  // The next token, or an empty view at the end. Stops at a line end when `in_line`.
  std::string_view next(bool in_line = false) {
    while (pos_ < text_.size() && is_blank(text_[pos_])) {
      if (text_[pos_] == '\n') {
        if (in_line) return {};
        ++line_;
      }
      ++pos_;
    }
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_blank(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  // Skips to the start of the next line.
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
  }
  std::size_t line() const { return line_; }
  std::size_t position() const { return pos_; }

 private:
  static bool is_blank(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
  }
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

// Merges bit-identical vertices (STL stores each triangle's corners separately).
class VertexMerger {
 public:
  explicit VertexMerger(TriangleMesh& mesh) : mesh_(mesh) {}
  Index add(const Vec3& v) {
    Key key;
    for (int a = 0; a < 3; ++a) {
      const double c = v[a] == 0.0 ? 0.0 : v[a];  // -0 and +0 are one vertex
      std::memcpy(&key[static_cast<std::size_t>(a)], &c, sizeof c);
    }
    const auto [it, inserted] = index_.try_emplace(key, static_cast<Index>(mesh_.vertices.size()));
    if (inserted) mesh_.vertices.push_back(v);
    return it->second;
  }

 private:
  using Key = std::array<std::uint64_t, 3>;
  TriangleMesh& mesh_;
  std::map<Key, Index> index_;
};

// Throws unless every vertex is finite.
void check_finite(const TriangleMesh& mesh, const std::string& name);

}  // namespace sphcut::mesh_reading
