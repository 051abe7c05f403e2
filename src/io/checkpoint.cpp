#include "sphcut/io/checkpoint.hpp"

#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "sphcut/core/model.hpp"
#include "sphcut/io/atomic_file.hpp"

namespace sphcut {
namespace {

// Values are copied byte for byte, so the file is little-endian only on such a host;
// a big-endian port would have to swap here.
static_assert(std::endian::native == std::endian::little,
              "the checkpoint format assumes a little-endian host");
static_assert(std::numeric_limits<double>::is_iec559, "the checkpoint format stores IEEE doubles");
static_assert(sizeof(Vec3) == 3 * sizeof(double));

constexpr std::string_view magic = "SPHCUTCK";
constexpr std::size_t header_size = 8 + 4 + 8;  // magic, version, payload length
constexpr std::size_t checksum_size = 8;

// Section tags: a reader that gets out of step says where, instead of reading garbage.
constexpr std::string_view tag_scene = "SCEN";
constexpr std::string_view tag_run = "RUN ";
constexpr std::string_view tag_state = "STAT";
constexpr std::string_view tag_probes = "PROB";
constexpr std::string_view tag_frames = "PVD ";
constexpr std::string_view tag_edits = "EDIT";

std::uint64_t fnv1a_64(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

class Writer {
 public:
  template <class T>
  void value(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    char bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));
    out_.append(bytes, sizeof(T));
  }
  void tag(std::string_view t) { out_.append(t); }
  void text(std::string_view s) {
    value(static_cast<std::uint64_t>(s.size()));
    out_.append(s);
  }
  void vectors(const std::vector<Vec3>& v) {
    for (const Vec3& x : v)
      for (int k = 0; k < 3; ++k) value(x[k]);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Bounds-checked: a payload whose checksum matches but whose content does not add up
// (a buggy or foreign writer) is refused, never read past its end.
class Reader {
 public:
  Reader(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}
  template <class T>
  T value(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  void tag(std::string_view t) {
    need(t.size(), "a section tag");
    if (bytes_.substr(at_, t.size()) != t)
      fail("expected section \"" + std::string(t) + "\" at byte " + std::to_string(at_));
    at_ += t.size();
  }
  std::string text(const char* what) {
    const auto size = value<std::uint64_t>(what);
    need(size, what);
    std::string s(bytes_.substr(at_, size));
    at_ += size;
    return s;
  }
  std::vector<Vec3> vectors(std::uint64_t count, const char* what) {
    // Before allocating: the count comes from the file.
    if (count > (bytes_.size() - at_) / sizeof(Vec3))
      fail(std::string("the payload ends inside ") + what);
    std::vector<Vec3> v(count);
    for (Vec3& x : v)
      for (int k = 0; k < 3; ++k) x[k] = value<double>(what);
    return v;
  }
  void finish() const {
    if (at_ != bytes_.size())
      fail(std::to_string(bytes_.size() - at_) + " bytes after the last section");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError("checkpoint " + name_ + " is malformed: " + what);
  }

 private:
  void need(std::uint64_t n, const char* what) const {
    if (n > bytes_.size() - at_) fail(std::string("the payload ends inside ") + what);
  }
  std::string_view bytes_;
  const std::string& name_;
  std::size_t at_ = 0;
};

std::string payload_of(const Checkpoint& c) {
  Writer w;
  w.tag(tag_scene);
  w.text(c.scene_text);

  w.tag(tag_run);
  w.value(c.total_steps);
  w.value(c.checkpoint_every);
  w.value(c.stability.kappa_max);
  w.value(c.stability.dt_beeman);
  w.value(c.stability.dt_euler_cromer);
  w.value(static_cast<std::int32_t>(c.stability.iterations));
  w.value(c.stability.growth_rate);

  const State& s = c.state;
  w.tag(tag_state);
  w.value(s.time);
  w.value(s.step);
  w.value(static_cast<std::uint8_t>(s.acceleration_valid ? 1 : 0));
  w.value(static_cast<std::int32_t>(s.history));
  w.value(static_cast<std::uint64_t>(s.displacement.size()));
  for (const std::vector<Vec3>* field :
       {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration}) {
    if (field->size() != s.displacement.size())
      throw std::invalid_argument("encode_checkpoint: state arrays differ in size");
    w.vectors(*field);
  }

  w.tag(tag_probes);
  w.text(c.probes_csv);

  w.tag(tag_frames);
  w.value(static_cast<std::uint64_t>(c.frames.size()));
  for (const CheckpointFrame& f : c.frames) {
    w.value(f.time);
    w.text(f.file);
  }

  // Cuts and other edits of the model will be listed here, replayed on resume.
  w.tag(tag_edits);
  w.value(static_cast<std::uint64_t>(0));
  return std::move(w.bytes());
}

Checkpoint parse_payload(std::string_view payload, const std::string& name) {
  Reader r(payload, name);
  Checkpoint c;
  r.tag(tag_scene);
  c.scene_text = r.text("the scene text");

  r.tag(tag_run);
  c.total_steps = r.value<std::int64_t>("the run section");
  c.checkpoint_every = r.value<std::int64_t>("the run section");
  c.stability.kappa_max = r.value<double>("the run section");
  c.stability.dt_beeman = r.value<double>("the run section");
  c.stability.dt_euler_cromer = r.value<double>("the run section");
  c.stability.iterations = r.value<std::int32_t>("the run section");
  c.stability.growth_rate = r.value<double>("the run section");
  if (c.total_steps < 0 || c.checkpoint_every < 0)
    r.fail("negative total steps or checkpoint interval");

  State& s = c.state;
  r.tag(tag_state);
  s.time = r.value<double>("the state section");
  s.step = r.value<std::int64_t>("the state section");
  const auto valid = r.value<std::uint8_t>("the state section");
  s.history = r.value<std::int32_t>("the state section");
  if (s.step < 0) r.fail("negative step " + std::to_string(s.step));
  if (valid > 1) r.fail("acceleration_valid = " + std::to_string(valid));
  if (s.history < 0 || s.history > 2) r.fail("history = " + std::to_string(s.history));
  s.acceleration_valid = valid == 1;
  const auto particles = r.value<std::uint64_t>("the state section");
  s.displacement = r.vectors(particles, "the displacements");
  s.velocity = r.vectors(particles, "the velocities");
  s.acceleration = r.vectors(particles, "the accelerations");
  s.previous_acceleration = r.vectors(particles, "the previous accelerations");

  r.tag(tag_probes);
  c.probes_csv = r.text("the probe CSV");

  r.tag(tag_frames);
  const auto frames = r.value<std::uint64_t>("the frame list");
  // Each frame takes at least 16 bytes: a bound before reserving anything.
  if (frames > payload.size() / 16) r.fail(std::to_string(frames) + " frames");
  c.frames.resize(frames);
  for (CheckpointFrame& f : c.frames) {
    f.time = r.value<double>("the frame list");
    f.file = r.text("the frame list");
  }

  r.tag(tag_edits);
  const auto edits = r.value<std::uint64_t>("the model edits");
  if (edits != 0)
    throw CheckpointError("checkpoint " + name + " holds " + std::to_string(edits) +
                          " model edits, which this version of sphcut cannot replay");
  r.finish();
  return c;
}

template <class T>
T read_at(std::string_view bytes, std::size_t offset) {
  T v;
  std::memcpy(&v, bytes.data() + offset, sizeof(T));
  return v;
}

}  // namespace

std::string encode_checkpoint(const Checkpoint& checkpoint) {
  const std::string payload = payload_of(checkpoint);
  Writer w;
  w.tag(magic);
  w.value(checkpoint_format_version);
  w.value(static_cast<std::uint64_t>(payload.size()));
  w.bytes() += payload;
  w.value(fnv1a_64(payload));
  return std::move(w.bytes());
}

Checkpoint decode_checkpoint(std::string_view bytes, const std::string& name) {
  const std::string prefix = "checkpoint " + name;
  const std::size_t found = bytes.size();
  // Shorter than the magic: truncated if what there is starts like a checkpoint.
  if (bytes.substr(0, magic.size()) != magic.substr(0, std::min(found, magic.size())))
    throw CheckpointError(name + " is not a sphcut checkpoint (it does not start with \"" +
                          std::string(magic) + "\")");
  if (found < header_size)
    throw CheckpointError(prefix + " is truncated: expected at least " +
                          std::to_string(header_size + checksum_size) + " bytes, found " +
                          std::to_string(found));

  const auto version = read_at<std::uint32_t>(bytes, magic.size());
  if (version > checkpoint_format_version)
    throw CheckpointError(prefix + " has format version " + std::to_string(version) +
                          ", newer than version " + std::to_string(checkpoint_format_version) +
                          ", the newest this sphcut reads; resume it with a newer sphcut");
  if (version == 0) throw CheckpointError(prefix + " has format version 0, which does not exist");

  const auto length = read_at<std::uint64_t>(bytes, magic.size() + 4);
  if (length > std::numeric_limits<std::uint64_t>::max() - header_size - checksum_size)
    throw CheckpointError(prefix + " states a payload of " + std::to_string(length) +
                          " bytes: the file is corrupt");
  const std::uint64_t expected = header_size + length + checksum_size;
  if (found < expected)
    throw CheckpointError(prefix + " is truncated: expected " + std::to_string(expected) +
                          " bytes, found " + std::to_string(found));
  if (found > expected)
    throw CheckpointError(prefix + " has " + std::to_string(found - expected) +
                          " bytes more than its header states (" + std::to_string(expected) +
                          "): the file is corrupt");

  const std::string_view payload = bytes.substr(header_size, length);
  const auto stored = read_at<std::uint64_t>(bytes, header_size + length);
  if (fnv1a_64(payload) != stored)
    throw CheckpointError(prefix + ": checksum mismatch: the file is corrupt");
  return parse_payload(payload, name);
}

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint) {
  write_file_atomically(file, encode_checkpoint(checkpoint));
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw CheckpointError("checkpoint " + file.string() + " is a directory");
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw CheckpointError("cannot open checkpoint " + file.string() + ": " + std::strerror(errno));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad())
    throw CheckpointError("cannot read checkpoint " + file.string() + ": " + std::strerror(errno));
  return decode_checkpoint(bytes.view(), file.string());
}

void check_against_model(const Checkpoint& checkpoint, const Model& model,
                         const std::string& name) {
  const State& s = checkpoint.state;
  const auto n = static_cast<std::size_t>(model.particle_count());
  for (const std::vector<Vec3>* field :
       {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration})
    if (field->size() != n)
      throw CheckpointError(
          "checkpoint " + name + " holds a state of " + std::to_string(field->size()) +
          " particles, but the model built from its scene has " + std::to_string(n));
}

}  // namespace sphcut
