#include "sphcut/io/checkpoint.hpp"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "sphcut/core/compile.hpp"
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
constexpr std::string_view tag_cutting = "CUTS";
constexpr std::string_view tag_instruments = "INST";
constexpr std::string_view tag_clamps = "CLMP";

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
  // In one piece (3 doubles each, no padding: static_assert above); element by element the
  // 100k-particle state took most of a checkpoint's encoding time.
  void vectors(const std::vector<Vec3>& v) {
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(Vec3));
  }
  void vector(const Vec3& x) {
    for (int k = 0; k < 3; ++k) value(x[k]);
  }
  // An array of integers (no padding bytes, so the file is a function of the content).
  template <class T>
  void array(const std::vector<T>& v) {
    static_assert(std::is_integral_v<T> || std::is_enum_v<T>);
    value(static_cast<std::uint64_t>(v.size()));
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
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
    for (Vec3& x : v) {
      std::memcpy(x.data(), bytes_.data() + at_, sizeof(Vec3));
      at_ += sizeof(Vec3);
    }
    return v;
  }
  Vec3 vector(const char* what) {
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = value<double>(what);
    return x;
  }
  template <class T>
  std::vector<T> array(const char* what) {
    static_assert(std::is_integral_v<T> || std::is_enum_v<T>);
    const auto count = value<std::uint64_t>(what);
    // Before allocating: the count comes from the file.
    if (count > (bytes_.size() - at_) / sizeof(T))
      fail(std::string("the payload ends inside ") + what);
    std::vector<T> v(count);
    if (count > 0) std::memcpy(v.data(), bytes_.data() + at_, count * sizeof(T));
    at_ += count * sizeof(T);
    return v;
  }
  // A count of items taking at least `bytes_each` bytes: bounded by the bytes left.
  std::uint64_t count(std::size_t bytes_each, const char* what) {
    const auto n = value<std::uint64_t>(what);
    if (n > (bytes_.size() - at_) / bytes_each)
      fail(std::string("the payload ends inside ") + what);
    return n;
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

void write_edits(Writer& w, const ModelEdits& e) {
  w.array(e.kind);
  w.array(e.nearest_material);
  w.array(e.display_rule);
  w.array(e.pair_rule);
  w.array(e.pair_severed);
  w.value(e.built_rules);
  w.array(e.rule_offsets);
  w.value(static_cast<std::uint64_t>(e.rule_terms.size()));
  for (const SourceTerm& t : e.rule_terms) {  // field by field: SourceTerm has padding
    w.value(t.particle);
    for (Index k = 0; k < 9; ++k) w.value(t.coefficient(k));
  }
  w.vectors(e.rule_constants);
  w.value(e.operator_checksum);
}

void write_pose(Writer& w, const BladePose& pose) {
  w.vector(pose.tip);
  w.vector(pose.edge);
}

void write_cutting(Writer& w, const CheckpointCutting& c) {
  const CutSurfaceGenerator::Progress& g = c.session.generator;
  w.value(static_cast<std::uint8_t>(g.cutting ? 1 : 0));
  write_pose(w, g.last_issue);
  write_pose(w, g.last_pose);
  write_pose(w, g.start);
  w.value(static_cast<std::uint64_t>(c.session.surfaces.size()));
  for (const CutSurface& s : c.session.surfaces) {
    w.vector(s.origin);
    w.vector(s.edge);
    w.vector(s.sweep);
    w.value(s.edge_length);
    w.value(s.sweep_length);
  }
  const CutStatistics& st = c.session.statistics;
  for (const Index n :
       {st.surfaces, st.pairs_severed, st.edge_links, st.rows_recompiled, st.converted})
    w.value(n);
  w.value(st.volume_lost);
  // Not `seconds`: a wall time, which would make the file differ from run to run (a
  // resumed run counts its own, as it does its wall_time_s).
  w.value(static_cast<std::uint8_t>(c.path_finished ? 1 : 0));
  w.value(static_cast<std::uint8_t>(c.last_model_edit_step ? 1 : 0));
  w.value(c.last_model_edit_step.value_or(0));
  w.value(static_cast<std::uint64_t>(c.frames.size()));
  for (const CheckpointFrame& f : c.frames) {
    w.value(f.time);
    w.text(f.file);
  }
}

void write_flag(Writer& w, bool b) { w.value(static_cast<std::uint8_t>(b ? 1 : 0)); }

void write_progress(Writer& w, const InstrumentProgress& p) {
  w.array(p.particles);
  w.value(static_cast<std::uint64_t>(p.offset.size()));
  w.vectors(p.offset);
  w.vector(p.shape.a);
  w.vector(p.shape.b);
  w.value(p.shape.radius);
  w.value(p.indentation);
  write_flag(w, p.changed);
  write_flag(w, p.closed);
  write_flag(w, p.opened);
}

void write_instruments(Writer& w, const CheckpointInstruments& c) {
  w.value(static_cast<std::uint64_t>(c.probes.size()));
  for (const InstrumentProgress& p : c.probes) write_progress(w, p);
  w.value(static_cast<std::uint64_t>(c.graspers.size()));
  for (const InstrumentProgress& g : c.graspers) write_progress(w, g);
  write_flag(w, c.scalpel.has_value());
  if (c.scalpel) {
    write_progress(w, c.scalpel->contact);
    write_pose(w, c.scalpel->previous);
    write_flag(w, c.scalpel->cutting);
    write_flag(w, c.scalpel->changed);
    write_flag(w, c.scalpel->pushed);
    w.value(c.scalpel->peak_force);
  }
  w.value(static_cast<std::uint64_t>(c.peak.size()));
  for (const double f : c.peak) w.value(f);
  write_flag(w, c.changed);
  w.text(c.csv);
}

std::string payload_of(const Checkpoint& c) {
  Writer w;
  w.tag(tag_scene);
  w.text(c.scene_text);
  w.text(c.scene_directory);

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

  w.tag(tag_edits);
  w.value(static_cast<std::uint8_t>(c.cutting ? 1 : 0));
  if (c.cutting) write_edits(w, c.cutting->model);

  w.tag(tag_cutting);
  w.value(static_cast<std::uint8_t>(c.cutting ? 1 : 0));
  if (c.cutting) write_cutting(w, *c.cutting);

  w.tag(tag_instruments);
  write_flag(w, c.instruments.has_value());
  if (c.instruments) write_instruments(w, *c.instruments);

  w.tag(tag_clamps);
  w.text(c.clamps_csv);
  return std::move(w.bytes());
}

bool flag(Reader& r, const char* what) {
  const auto v = r.value<std::uint8_t>(what);
  if (v > 1) r.fail(std::string(what) + ": flag = " + std::to_string(v));
  return v == 1;
}

ModelEdits read_edits(Reader& r) {
  ModelEdits e;
  e.kind = r.array<ParticleKind>("the particle kinds");
  for (const ParticleKind k : e.kind)
    if (static_cast<std::uint8_t>(k) > static_cast<std::uint8_t>(ParticleKind::Hybrid))
      r.fail("particle kind " + std::to_string(static_cast<int>(k)));
  e.nearest_material = r.array<Index>("the nearest material particles");
  e.display_rule = r.array<Index>("the display rules");
  e.pair_rule = r.array<Index>("the pair rules");
  e.pair_severed = r.array<std::uint8_t>("the severed pairs");
  for (const std::uint8_t v : e.pair_severed)
    if (v > 1) r.fail("severed = " + std::to_string(v));
  e.built_rules = r.value<Index>("the model edits");
  e.rule_offsets = r.array<Index>("the added rules");
  constexpr std::size_t term_bytes = sizeof(Index) + 9 * sizeof(double);
  e.rule_terms.resize(r.count(term_bytes, "the added rules' terms"));
  for (SourceTerm& t : e.rule_terms) {
    t.particle = r.value<Index>("the added rules' terms");
    for (Index k = 0; k < 9; ++k) t.coefficient(k) = r.value<double>("the added rules' terms");
  }
  const std::size_t rules = e.rule_offsets.empty() ? 0 : e.rule_offsets.size() - 1;
  e.rule_constants = r.vectors(rules, "the added rules' constants");
  e.operator_checksum = r.value<std::uint64_t>("the model edits");
  if (e.built_rules < 0) r.fail("built rules = " + std::to_string(e.built_rules));
  if (e.nearest_material.size() != e.kind.size() || e.display_rule.size() != e.kind.size())
    r.fail("particle arrays of different sizes");
  if (e.pair_severed.size() != e.pair_rule.size()) r.fail("pair arrays of different sizes");
  if (e.rule_offsets.empty() || e.rule_offsets.front() != 0 ||
      !std::is_sorted(e.rule_offsets.begin(), e.rule_offsets.end()) ||
      static_cast<std::size_t>(e.rule_offsets.back()) != e.rule_terms.size())
    r.fail("the added rules' offsets do not run from 0 to their " +
           std::to_string(e.rule_terms.size()) + " terms");
  return e;
}

BladePose read_pose(Reader& r) {
  BladePose pose;
  pose.tip = r.vector("the blade poses");
  pose.edge = r.vector("the blade poses");
  if (!pose.tip.allFinite() || !pose.edge.allFinite()) r.fail("a blade pose is not finite");
  return pose;
}

CheckpointCutting read_cutting(Reader& r, std::int64_t step) {
  CheckpointCutting c;
  CutSurfaceGenerator::Progress& g = c.session.generator;
  g.cutting = flag(r, "the cutting section");
  g.last_issue = read_pose(r);
  g.last_pose = read_pose(r);
  g.start = read_pose(r);
  c.session.surfaces.resize(r.count(11 * sizeof(double), "the cut surfaces"));
  for (CutSurface& s : c.session.surfaces) {
    s.origin = r.vector("the cut surfaces");
    s.edge = r.vector("the cut surfaces");
    s.sweep = r.vector("the cut surfaces");
    s.edge_length = r.value<double>("the cut surfaces");
    s.sweep_length = r.value<double>("the cut surfaces");
  }
  CutStatistics& st = c.session.statistics;
  for (Index* n :
       {&st.surfaces, &st.pairs_severed, &st.edge_links, &st.rows_recompiled, &st.converted}) {
    *n = r.value<Index>("the cutting statistics");
    if (*n < 0) r.fail("a negative cutting statistic " + std::to_string(*n));
  }
  st.volume_lost = r.value<double>("the cutting statistics");
  c.path_finished = flag(r, "the cutting section");
  const bool edited = flag(r, "the cutting section");
  const auto edit_step = r.value<std::int64_t>("the cutting section");
  if (edited && (edit_step < 0 || edit_step > step))
    r.fail("last model edit at step " + std::to_string(edit_step) + ", not in 0.." +
           std::to_string(step));
  if (edited) c.last_model_edit_step = edit_step;
  c.frames.resize(r.count(16, "the cut-surface frame list"));
  for (CheckpointFrame& f : c.frames) {
    f.time = r.value<double>("the cut-surface frame list");
    f.file = r.text("the cut-surface frame list");
  }
  return c;
}

InstrumentProgress read_progress(Reader& r) {
  InstrumentProgress p;
  p.particles = r.array<Index>("the instruments' held particles");
  p.offset =
      r.vectors(r.value<std::uint64_t>("the instruments' offsets"), "the instruments' offsets");
  if (p.offset.size() != p.particles.size())
    r.fail("an instrument holds " + std::to_string(p.particles.size()) + " particles but has " +
           std::to_string(p.offset.size()) + " offsets");
  p.shape.a = r.vector("the instruments' capsules");
  p.shape.b = r.vector("the instruments' capsules");
  p.shape.radius = r.value<double>("the instruments' capsules");
  p.indentation = r.value<double>("the instruments' section");
  if (!p.shape.a.allFinite() || !p.shape.b.allFinite() || !(p.shape.radius > 0) ||
      !std::isfinite(p.shape.radius))
    r.fail("an instrument's capsule is not finite with a radius > 0");
  for (const Vec3& o : p.offset)
    if (!o.allFinite()) r.fail("an instrument's offset is not finite");
  p.changed = flag(r, "the instruments' section");
  p.closed = flag(r, "the instruments' section");
  p.opened = flag(r, "the instruments' section");
  return p;
}

CheckpointInstruments read_instruments(Reader& r) {
  CheckpointInstruments c;
  constexpr std::size_t least = 8 + 8 + 7 * 8 + 8 + 3;  // an empty instrument's bytes
  c.probes.resize(r.count(least, "the probes"));
  for (InstrumentProgress& p : c.probes) p = read_progress(r);
  c.graspers.resize(r.count(least, "the graspers"));
  for (InstrumentProgress& g : c.graspers) g = read_progress(r);
  if (flag(r, "the instruments' section")) {
    PenetratingScalpelProgress s;
    s.contact = read_progress(r);
    s.previous = read_pose(r);
    s.cutting = flag(r, "the pressing scalpel");
    s.changed = flag(r, "the pressing scalpel");
    s.pushed = flag(r, "the pressing scalpel");
    s.peak_force = r.value<double>("the pressing scalpel");
    c.scalpel = s;
  }
  c.peak.resize(r.count(8, "the instruments' peak forces"));
  for (double& f : c.peak) f = r.value<double>("the instruments' peak forces");
  c.changed = flag(r, "the instruments' section");
  c.csv = r.text("the instrument CSV");
  return c;
}

Checkpoint parse_payload(std::string_view payload, const std::string& name) {
  Reader r(payload, name);
  Checkpoint c;
  r.tag(tag_scene);
  c.scene_text = r.text("the scene text");
  c.scene_directory = r.text("the scene directory");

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
  const bool has_edits = flag(r, "the model edits");
  ModelEdits edits;
  if (has_edits) edits = read_edits(r);

  r.tag(tag_cutting);
  if (flag(r, "the cutting section") != has_edits)
    r.fail("model edits and cutting section must come together");
  if (has_edits) {
    c.cutting = read_cutting(r, s.step);
    c.cutting->model = std::move(edits);
  }

  r.tag(tag_instruments);
  if (flag(r, "the instruments' section")) c.instruments = read_instruments(r);

  r.tag(tag_clamps);
  c.clamps_csv = r.text("the clamp CSV");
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
  if (version < checkpoint_format_version)
    throw CheckpointError(prefix + " has format version " + std::to_string(version) +
                          ", older than version " + std::to_string(checkpoint_format_version) +
                          ", the only one this sphcut reads; resume it with the sphcut that "
                          "wrote it, or start the scene again");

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

namespace {

// FNV-1a over 64-bit words in four interleaved lanes, each word's product rotated so that
// high bits reach the low ones: the operator of a 100k-particle model is close to a
// gigabyte, which byte-wise FNV would take seconds over.
class WordHash {
 public:
  template <class T>
  void add(const std::vector<T>& v) {
    const std::uint64_t size = v.size();
    add_bytes(&size, sizeof size);
    add_bytes(v.data(), v.size() * sizeof(T));
  }
  // The same as add(v) for the vector of `count` elements that each(feed) passes to feed one
  // by one, without forming it.
  template <class T, class Each>
  void add_streamed(std::uint64_t count, Each&& each) {
    add_bytes(&count, sizeof count);
    unsigned char buffer[sizeof(std::uint64_t[4])];
    std::size_t used = 0;
    each([&](const T& x) {
      const auto* p = reinterpret_cast<const unsigned char*>(&x);
      for (std::size_t left = sizeof(T); left > 0;) {
        const std::size_t n = std::min(left, sizeof buffer - used);
        std::memcpy(buffer + used, p, n);
        used += n, p += n, left -= n;
        if (used == sizeof buffer) {
          add_bytes(buffer, used);
          used = 0;
        }
      }
    });
    add_bytes(buffer, used);  // what add_bytes does with a whole vector's last bytes
  }
  std::uint64_t value() const {
    std::uint64_t h = offset_basis;
    for (const std::uint64_t lane : lanes_) h = std::rotl((h ^ lane) * prime, 29);
    return h;
  }

 private:
  static constexpr std::uint64_t offset_basis = 14695981039346656037ull;
  static constexpr std::uint64_t prime = 1099511628211ull;
  void add_bytes(const void* data, std::size_t bytes) {
    const char* p = static_cast<const char*>(data);
    std::uint64_t words[4];
    for (; bytes >= sizeof words; p += sizeof words, bytes -= sizeof words) {
      std::memcpy(words, p, sizeof words);
      for (int l = 0; l < 4; ++l) lanes_[l] = std::rotl((lanes_[l] ^ words[l]) * prime, 29);
    }
    for (; bytes > 0; ++p, --bytes)
      lanes_[0] = std::rotl((lanes_[0] ^ static_cast<unsigned char>(*p)) * prime, 29);
  }
  std::uint64_t lanes_[4] = {offset_basis, offset_basis + 1, offset_basis + 2, offset_basis + 3};
};

[[noreturn]] void refuse_edits(const std::string& name, const std::string& what) {
  throw CheckpointError("checkpoint " + name +
                        " does not fit the model built from its scene: " + what +
                        "; it was written for another scene or by another version of sphcut");
}

void check_indices(const std::vector<Index>& v, Index lowest, Index end, const char* what,
                   const std::string& name) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (v[i] < lowest || v[i] >= end)
      refuse_edits(name, std::string(what) + " " + std::to_string(i) + " is " +
                             std::to_string(v[i]) + ", not in " + std::to_string(lowest) + ".." +
                             std::to_string(end - 1));
}

}  // namespace

std::uint64_t operator_checksum(const CompiledOperator& op) {
  static_assert(sizeof(Mat3) == 9 * sizeof(double), "Mat3 blocks are hashed as their bytes");
  WordHash h;
  h.add(op.rows);
  // Entry by entry through entry_block: the hash of the blocks in entry order, however the
  // operator stores them (compiled_operator.hpp, block_start).
  const auto for_each_entry = [&op](auto&& visit) {
    for (Index r = 0; r < op.row_count(); ++r)
      for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) visit(e, entry_block(op, r, e));
  };
  std::uint64_t kept = 0;
  for_each_entry([&kept](Index, const Mat3& b) { kept += is_explicit_zero(b) ? 0 : 1; });
  if (kept == op.columns.size()) {
    h.add(op.offsets);
    h.add(op.columns);
    h.add_streamed<Mat3>(
        kept, [&](auto&& feed) { for_each_entry([&feed](Index, const Mat3& b) { feed(b); }); });
  } else {
    // The explicit zeros a cut's splice leaves are not hashed: the operator is a fresh
    // compile's (compile.hpp), and a restore compiles it fresh.
    h.add_streamed<Index>(op.offsets.size(), [&](auto&& feed) {
      Index entries = 0;
      feed(entries);
      for (Index r = 0; r < op.row_count(); ++r) {
        for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
          entries += is_explicit_zero(entry_block(op, r, e)) ? 0 : 1;
        feed(entries);
      }
    });
    h.add_streamed<Index>(kept, [&](auto&& feed) {
      for_each_entry([&](Index e, const Mat3& b) {
        if (!is_explicit_zero(b)) feed(op.columns[e]);
      });
    });
    h.add_streamed<Mat3>(kept, [&](auto&& feed) {
      for_each_entry([&feed](Index, const Mat3& b) {
        if (!is_explicit_zero(b)) feed(b);
      });
    });
  }
  h.add(op.constant);
  return h.value();
}

ModelEdits model_edits_of(const Model& model, Index built_rules) {
  ModelEdits e;
  e.kind = model.kind;
  e.nearest_material = model.nearest_material;
  e.display_rule = model.display_rule;
  e.pair_rule = model.pairs.rule;
  e.pair_severed = model.pairs.severed;
  e.built_rules = built_rules;
  // The edits only append rules (model_edit.cpp), so the rules past the built ones are theirs.
  for (Index rule = built_rules; rule < model.rules.size(); ++rule) {
    for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t)
      e.rule_terms.push_back(model.rules.term(t));
    e.rule_offsets.push_back(static_cast<Index>(e.rule_terms.size()));
    e.rule_constants.push_back(model.rules.constant(rule));
  }
  e.operator_checksum = operator_checksum(model.op);
  return e;
}

void apply_model_edits(Model& model, const ModelEdits& edits, const std::string& name,
                       bool check_operator) {
  const Index n = model.particle_count();
  const auto pairs = model.pairs.neighbor.size();
  if (edits.kind.size() != static_cast<std::size_t>(n))
    refuse_edits(name, "its model edits are of " + std::to_string(edits.kind.size()) +
                           " particles, the model has " + std::to_string(n));
  if (edits.pair_rule.size() != pairs)
    refuse_edits(name, "its model edits are of " + std::to_string(edits.pair_rule.size()) +
                           " neighbour pairs, the model has " + std::to_string(pairs));
  if (edits.built_rules != model.rules.size())
    refuse_edits(name, "its model edits follow " + std::to_string(edits.built_rules) +
                           " source rules, the model has " + std::to_string(model.rules.size()));
  const Index added = static_cast<Index>(edits.rule_constants.size());
  const Index rules = model.rules.size() + added;
  check_indices(edits.nearest_material, 0, n, "nearest_material of particle", name);
  check_indices(edits.display_rule, -1, rules, "display_rule of particle", name);
  check_indices(edits.pair_rule, -1, rules, "the rule of pair", name);
  for (const SourceTerm& t : edits.rule_terms)
    if (t.particle < 0 || t.particle >= n)
      refuse_edits(name, "an added rule reads particle " + std::to_string(t.particle));

  model.kind = edits.kind;
  model.nearest_material = edits.nearest_material;
  model.display_rule = edits.display_rule;
  model.pairs.rule = edits.pair_rule;
  model.pairs.severed = edits.pair_severed;
  std::vector<SourceTerm> terms;
  for (Index rule = 0; rule < added; ++rule) {
    terms.assign(edits.rule_terms.begin() + edits.rule_offsets[rule],
                 edits.rule_terms.begin() + edits.rule_offsets[rule + 1]);
    model.rules.add(terms, edits.rule_constants[rule]);
  }
  model.op = compile_operator(model);
  if (model.spec.material.model != MaterialModel::Linear)
    model.deformation = compile_deformation_stencil(model);
  if (!check_operator) return;
  const std::uint64_t checksum = operator_checksum(model.op);
  if (checksum != edits.operator_checksum) {
    std::ostringstream m;
    m << std::hex << "the operator compiled from its scene and edits has checksum " << checksum
      << ", the checkpoint's " << edits.operator_checksum;
    refuse_edits(name, m.str());
  }
}

}  // namespace sphcut
