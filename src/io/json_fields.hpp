#pragma once
// What the JSON parsers of scenes and replays share (private to src/io): reading fields with
// errors that name the key path and the offending value, an object whose keys are checked
// against the allowed ones, and parsing text that refuses duplicate keys and deep nesting.
//
// Every error is a FieldError with the message alone; each parser catches it at its entry
// point and throws its own error type with its prefix ("scene: ", "replay: ").
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "sphcut/core/types.hpp"

namespace sphcut::json_fields {

using nlohmann::json;

class FieldError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string join(const std::string& path, std::string_view key);  // "a.b"
std::string indexed(const std::string& path, std::size_t i);      // "a[3]"
std::string where(const std::string& path);                       // "" -> "top level"
std::string show(const json& value);  // as JSON, shortened to 80 characters
// Shortest round-trip form ("9.2", not 9.1999999999999993), whole numbers without ".0".
std::string show(Real value);

[[noreturn]] void fail(const std::string& message);
// "PATH = VALUE: WHAT".
[[noreturn]] void fail(const std::string& path, const json& value, const std::string& what);

// Fails naming the first key of `v` (an object, else that is the error) not in `allowed`.
void check_keys(const json& v, const std::string& path,
                std::initializer_list<std::string_view> allowed);
const json& require(const json& v, const std::string& path, std::string_view key);

// An object whose keys have been checked against the ones the format allows.
class Object {
 public:
  Object(const json& value, std::string path, std::initializer_list<std::string_view> allowed);
  const json* find(std::string_view key) const;  // nullptr when absent
  const json& require(std::string_view key) const;
  std::string path(std::string_view key) const { return join(path_, key); }

 private:
  const json& value_;
  std::string path_;
};

Real number(const json& v, const std::string& path);  // finite
// Integers may be written as 9 or 9.0, never 9.5.
std::int64_t integer(const json& v, const std::string& path);
std::string string(const json& v, const std::string& path);
// v, checked to be an array of `size` elements ("expected " + what otherwise).
const json& array(const json& v, const std::string& path, std::size_t size, const char* what);
Vec3 vec3(const json& v, const std::string& path);
Mat3 mat3_rows(const json& v, const std::string& path);  // [[row 0], [row 1], [row 2]]

template <class E>
E choice(const json& v, const std::string& path,
         std::initializer_list<std::pair<std::string_view, E>> options) {
  if (v.is_string())
    for (const auto& [name, e] : options)
      if (v.get<std::string>() == name) return e;
  std::string list;
  for (const auto& option : options)
    list += (list.empty() ? "\"" : ", \"") + std::string(option.first) + "\"";
  fail(path, v, "expected one of " + list);
}

// Parses JSON text; fails on malformed JSON (nlohmann's message without its tag), on a
// duplicate key (legal JSON, but nlohmann would keep the last one and the file would
// silently lose a setting) and on nesting deeper than max_depth.
constexpr int max_depth = 32;
json parse(std::string_view text);

}  // namespace sphcut::json_fields
