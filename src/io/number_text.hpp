#pragma once
// Numbers as text for the ASCII output formats (VTK XML, OBJ); private to src/io.
// std::to_chars is locale-independent, several times faster than iostreams, and its
// shortest form parses back to the identical double, so nothing is lost.
#include <charconv>
#include <string>
#include <string_view>
#include <system_error>

#include "sphcut/core/types.hpp"

namespace sphcut::number_text {

inline void append(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, static_cast<std::size_t>(result.ptr - buffer));
}

inline void append(std::string& out, long long value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, static_cast<std::size_t>(result.ptr - buffer));
}

// "x y z\n"
inline void append_tuple(std::string& out, const Vec3& v) {
  append(out, v.x());
  out += ' ';
  append(out, v.y());
  out += ' ';
  append(out, v.z());
  out += '\n';
}

}  // namespace sphcut::number_text

namespace sphcut::number_text {

// Parses a whole token as a double (a leading '+' allowed, as strtod does; "inf" and "nan"
// parse, so callers check finiteness). False for anything else. Locale-independent.
inline bool parse(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, value);
  return result.ec == std::errc() && result.ptr == end;
}

}  // namespace sphcut::number_text
