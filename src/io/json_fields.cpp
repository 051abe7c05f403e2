#include "json_fields.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <set>
#include <vector>

namespace sphcut::json_fields {

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string indexed(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string where(const std::string& path) { return path.empty() ? "top level" : path; }

// The offending value as JSON, shortened so that a whole misplaced object stays readable.
std::string show(const json& value) {
  std::string s = value.dump();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// Shortest round-trip form ("9.2", not 9.1999999999999993), whole numbers without ".0".
std::string show(Real value) {
  if (std::trunc(value) == value && std::abs(value) < 1e15)
    return std::to_string(static_cast<std::int64_t>(value));
  return json(value).dump();
}

[[noreturn]] void fail(const std::string& message) { throw FieldError(message); }

[[noreturn]] void fail(const std::string& path, const json& value, const std::string& what) {
  fail(where(path) + " = " + show(value) + ": " + what);
}

void check_keys(const json& v, const std::string& path,
                std::initializer_list<std::string_view> allowed) {
  if (!v.is_object()) fail(path, v, "expected an object");
  for (const auto& item : v.items()) {
    bool known = false;
    for (std::string_view a : allowed) known = known || item.key() == a;
    if (known) continue;
    std::string list;
    for (std::string_view a : allowed)
      list += (list.empty() ? "\"" : ", \"") + std::string(a) + "\"";
    fail("unknown key \"" + item.key() + "\" " + (path.empty() ? "at top level" : "in " + path) +
         " (allowed: " + list + ")");
  }
}

const json& require(const json& v, const std::string& path, std::string_view key) {
  const auto it = v.find(key);
  if (it == v.end()) fail(where(path) + ": missing required key \"" + std::string(key) + "\"");
  return *it;
}

Object::Object(const json& value, std::string path, std::initializer_list<std::string_view> allowed)
    : value_(value), path_(std::move(path)) {
  check_keys(value_, path_, allowed);
}

const json* Object::find(std::string_view key) const {
  const auto it = value_.find(key);
  return it == value_.end() ? nullptr : &*it;
}

const json& Object::require(std::string_view key) const {
  return json_fields::require(value_, path_, key);
}

Real number(const json& v, const std::string& path) {
  if (!v.is_number()) fail(path, v, "expected a number");
  const auto x = v.get<Real>();
  if (!std::isfinite(x)) fail(path, v, "must be finite");
  return x;
}

// Integers may be written as 9 or 9.0, never 9.5.
std::int64_t integer(const json& v, const std::string& path) {
  if (v.is_number_unsigned()) {
    if (v.get<std::uint64_t>() >
        static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
      fail(path, v, "out of range");
    return static_cast<std::int64_t>(v.get<std::uint64_t>());
  }
  if (v.is_number_integer()) return v.get<std::int64_t>();
  if (v.is_number_float()) {
    const auto x = v.get<double>();
    if (!std::isfinite(x) || std::trunc(x) != x) fail(path, v, "expected an integer");
    if (std::abs(x) >= 9.2e18) fail(path, v, "out of range");
    return static_cast<std::int64_t>(x);
  }
  fail(path, v, "expected an integer");
}

std::string string(const json& v, const std::string& path) {
  if (!v.is_string()) fail(path, v, "expected a string");
  return v.get<std::string>();
}

const json& array(const json& v, const std::string& path, std::size_t size, const char* what) {
  if (!v.is_array() || v.size() != size) fail(path, v, std::string("expected ") + what);
  return v;
}

Vec3 vec3(const json& v, const std::string& path) {
  array(v, path, 3, "an array of 3 numbers");
  Vec3 r;
  for (std::size_t i = 0; i < 3; ++i)
    r[static_cast<Eigen::Index>(i)] = number(v[i], indexed(path, i));
  return r;
}

Mat3 mat3_rows(const json& v, const std::string& path) {
  array(v, path, 3, "a 3x3 array of rows");
  Mat3 m;
  for (std::size_t r = 0; r < 3; ++r) {
    const std::string row = indexed(path, r);
    array(v[r], row, 3, "a row of 3 numbers");
    for (std::size_t c = 0; c < 3; ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
          number(v[r][c], indexed(row, c));
  }
  return m;
}

namespace {

// Finds the first duplicate key, naming its path, and the first value nested too deep.
class DuplicateKeyFinder {
 public:
  bool operator()(int depth, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    // Printing or copying a value recurses once per level: a file nested thousands of
    // levels deep overflowed the stack in an error message (found by fuzzing). No scene or
    // replay needs more than a few levels; deeper values are dropped and the text refused.
    if (depth > max_depth) {
      if (first_.empty()) first_ = "nesting deeper than " + std::to_string(max_depth) + " levels";
      return false;
    }
    switch (event) {
      case E::object_start:
      case E::array_start:
        stack_.push_back({event == E::array_start, child_path(), 0, {}, {}});
        break;
      case E::key: {
        Frame& top = stack_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second && first_.empty())
          first_ = "duplicate key \"" + top.key + "\" " +
                   (top.path.empty() ? std::string("at top level") : "in " + top.path);
        break;
      }
      case E::object_end:
      case E::array_end:
        stack_.pop_back();
        if (!stack_.empty() && stack_.back().array) ++stack_.back().count;
        break;
      case E::value:
        if (!stack_.empty() && stack_.back().array) ++stack_.back().count;
        break;
    }
    return true;
  }
  const std::string& first() const { return first_; }

 private:
  struct Frame {
    bool array;
    std::string path;
    std::size_t count;  // finished elements, when an array
    std::string key;    // last key read, when an object
    std::set<std::string> keys;
  };
  std::string child_path() const {
    if (stack_.empty()) return "";
    const Frame& top = stack_.back();
    return top.array ? indexed(top.path, top.count) : join(top.path, top.key);
  }
  std::vector<Frame> stack_;
  std::string first_;
};

}  // namespace

json parse(std::string_view text) {
  DuplicateKeyFinder finder;
  json root;
  try {
    root = json::parse(text.begin(), text.end(), std::ref(finder));
  } catch (const json::exception& e) {
    // parse_error, or out_of_range for a number overflow. Drop nlohmann's
    // "[json.exception.parse_error.101] " tag; keep its position text.
    std::string what = e.what();
    if (const auto close = what.find("] "); what.rfind("[json.", 0) == 0 && close != what.npos)
      what = what.substr(close + 2);
    fail("malformed JSON: " + what);
  }
  if (!finder.first().empty()) fail(finder.first());
  return root;
}

}  // namespace sphcut::json_fields
