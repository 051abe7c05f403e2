#include "sphcut/io/checkpoint.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "sphcut/core/model.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

fs::path fresh_directory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sphcut_checkpoint_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

// The same FNV-1a-64 the format documents, to forge files whose checksum is right.
std::uint64_t fnv1a_64(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

void reseal(std::string& bytes) {
  const std::uint64_t h = fnv1a_64(std::string_view(bytes).substr(20, bytes.size() - 28));
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
}

std::uint64_t bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, 8);
  return b;
}

// Values that a text format would not bring back bit for bit: negative zero, subnormals,
// infinities, a NaN with a payload, and doubles that need all 17 digits.
Checkpoint sample(std::size_t particles) {
  Checkpoint c;
  c.scene_text = "{\"name\": \"sample\", \"time\": {\"steps\": 7}}\n";
  c.total_steps = 700;
  c.checkpoint_every = 50;
  c.stability.kappa_max = 60.24869171452476;
  c.stability.dt_beeman = 0.04354326919407142;
  c.stability.dt_euler_cromer = 0.1261770733242632;
  c.stability.iterations = 594;
  c.stability.growth_rate = -0.0;
  State& s = c.state;
  s.time = 0.1 + 0.2;
  s.step = 350;
  s.acceleration_valid = true;
  s.history = 2;
  std::uint64_t nan_bits = 0x7ff8dead0000beefull;
  double payload_nan;
  std::memcpy(&payload_nan, &nan_bits, 8);
  const double specials[] = {-0.0,
                             std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::infinity(),
                             payload_nan,
                             1.0 / 3.0,
                             -2.2250738585072014e-308,
                             std::nextafter(1.0, 2.0)};
  std::size_t next = 0;
  for (std::vector<Vec3>* field :
       {&s.displacement, &s.velocity, &s.acceleration, &s.previous_acceleration}) {
    field->resize(particles);
    for (Vec3& v : *field)
      for (int k = 0; k < 3; ++k) v[k] = specials[next++ % std::size(specials)];
  }
  c.probes_csv = "step,time\n0,0\n1,0.01\n";
  c.frames = {{0.0, "particles_000000.vtu"}, {0.5, "particles_000050.vtu"}};
  return c;
}

void expect_bit_equal(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t p = 0; p < a.size(); ++p)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(bits(a[p][k]), bits(b[p][k])) << p << "," << k;
}

std::string message_of(const fs::path& file) {
  try {
    read_checkpoint(file);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Checkpoint, RoundTripIsBitExact) {
  const fs::path dir = fresh_directory("roundtrip");
  const Checkpoint c = sample(11);
  write_checkpoint(dir / "c.bin", c);
  const Checkpoint r = read_checkpoint(dir / "c.bin");
  EXPECT_EQ(r.scene_text, c.scene_text);
  EXPECT_EQ(r.total_steps, 700);
  EXPECT_EQ(r.checkpoint_every, 50);
  EXPECT_EQ(bits(r.stability.kappa_max), bits(c.stability.kappa_max));
  EXPECT_EQ(bits(r.stability.dt_beeman), bits(c.stability.dt_beeman));
  EXPECT_EQ(bits(r.stability.dt_euler_cromer), bits(c.stability.dt_euler_cromer));
  EXPECT_EQ(r.stability.iterations, 594);
  EXPECT_EQ(bits(r.stability.growth_rate), bits(-0.0));
  EXPECT_EQ(bits(r.state.time), bits(0.1 + 0.2));
  EXPECT_EQ(r.state.step, 350);
  EXPECT_TRUE(r.state.acceleration_valid);
  EXPECT_EQ(r.state.history, 2);
  expect_bit_equal(r.state.displacement, c.state.displacement);
  expect_bit_equal(r.state.velocity, c.state.velocity);
  expect_bit_equal(r.state.acceleration, c.state.acceleration);
  expect_bit_equal(r.state.previous_acceleration, c.state.previous_acceleration);
  EXPECT_EQ(r.probes_csv, c.probes_csv);
  EXPECT_EQ(r.frames, c.frames);
  // Encoding is a function of the content: the re-encoded file is the same file.
  EXPECT_EQ(encode_checkpoint(r), read_bytes(dir / "c.bin"));
  // Header: magic, version 1 (u32 little-endian), payload length.
  const std::string bytes = read_bytes(dir / "c.bin");
  EXPECT_EQ(bytes.substr(0, 8), "SPHCUTCK");
  EXPECT_EQ(bytes.substr(8, 4), std::string("\x01\0\0\0", 4));
}

TEST(Checkpoint, TruncatedFileIsRefusedWithBothSizes) {
  const fs::path dir = fresh_directory("truncated");
  const std::string whole = encode_checkpoint(sample(5));
  for (const std::size_t size : {whole.size() - 1, whole.size() / 2, std::size_t{21}}) {
    write_bytes(dir / "c.bin", whole.substr(0, size));
    const std::string m = message_of(dir / "c.bin");
    EXPECT_EQ(m, "checkpoint " + (dir / "c.bin").string() + " is truncated: expected " +
                     std::to_string(whole.size()) + " bytes, found " + std::to_string(size))
        << size;
  }
  // Shorter than the header (or empty): the length is not known yet.
  for (const std::size_t size : {std::size_t{0}, std::size_t{5}, std::size_t{12}}) {
    write_bytes(dir / "c.bin", whole.substr(0, size));
    const std::string m = message_of(dir / "c.bin");
    EXPECT_NE(m.find("is truncated: expected at least 28 bytes, found " + std::to_string(size)),
              std::string::npos)
        << m;
  }
}

TEST(Checkpoint, FlippedByteIsRefusedByTheChecksum) {
  const fs::path dir = fresh_directory("flipped");
  const std::string whole = encode_checkpoint(sample(5));
  // In the scene text, in the state doubles, in the frame list, in the stored checksum.
  for (const std::size_t at :
       {std::size_t{30}, whole.size() / 2, whole.size() - 20, whole.size() - 1}) {
    std::string bytes = whole;
    bytes[at] = static_cast<char>(bytes[at] ^ 0x10);
    write_bytes(dir / "c.bin", bytes);
    const std::string m = message_of(dir / "c.bin");
    EXPECT_NE(m.find("checksum mismatch: the file is corrupt"), std::string::npos)
        << at << ": " << m;
  }
  // Bytes appended after the checksum.
  write_bytes(dir / "c.bin", whole + "x");
  EXPECT_NE(message_of(dir / "c.bin").find("the file is corrupt"), std::string::npos);
}

TEST(Checkpoint, WrongMagicIsRefused) {
  const fs::path dir = fresh_directory("magic");
  std::string bytes = encode_checkpoint(sample(2));
  bytes[0] = 'X';
  write_bytes(dir / "c.bin", bytes);
  EXPECT_EQ(message_of(dir / "c.bin"),
            (dir / "c.bin").string() +
                " is not a sphcut checkpoint (it does not start with \"SPHCUTCK\")");
  write_bytes(dir / "scene.json", "{\"name\": \"a scene, not a checkpoint\"}");
  EXPECT_NE(message_of(dir / "scene.json").find("is not a sphcut checkpoint"), std::string::npos);
}

TEST(Checkpoint, NewerVersionIsRefusedNamingBothVersions) {
  const fs::path dir = fresh_directory("version");
  std::string bytes = encode_checkpoint(sample(2));
  const std::uint32_t newer = 2;
  std::memcpy(bytes.data() + 8, &newer, 4);
  write_bytes(dir / "c.bin", bytes);
  const std::string m = message_of(dir / "c.bin");
  EXPECT_NE(m.find("format version 2, newer than version 1"), std::string::npos) << m;
}

TEST(Checkpoint, ConsistentChecksumButInconsistentContentIsRefused) {
  const fs::path dir = fresh_directory("forged");
  // A model-edit count of 1 (the last 8 payload bytes): not replayable by this version.
  std::string bytes = encode_checkpoint(sample(2));
  bytes[bytes.size() - 16] = 1;
  reseal(bytes);
  write_bytes(dir / "c.bin", bytes);
  EXPECT_NE(message_of(dir / "c.bin").find("holds 1 model edits"), std::string::npos);

  // A particle count far beyond the payload: refused before anything is allocated.
  bytes = encode_checkpoint(sample(2));
  const std::size_t count_at = bytes.find("STAT") + 4 + 8 + 8 + 1 + 4;
  const std::uint64_t huge = std::uint64_t{1} << 60;
  std::memcpy(bytes.data() + count_at, &huge, 8);
  reseal(bytes);
  write_bytes(dir / "c.bin", bytes);
  const std::string m = message_of(dir / "c.bin");
  EXPECT_NE(m.find("is malformed: the payload ends inside the displacements"), std::string::npos)
      << m;
}

TEST(Checkpoint, StateMustMatchTheModelOfItsScene) {
  ModelSpec spec;
  spec.body.counts = {3, 3, 3};
  const Model model = build_model(spec);
  Checkpoint c = sample(static_cast<std::size_t>(model.particle_count()));
  EXPECT_NO_THROW(check_against_model(c, model, "c.bin"));
  c.state.velocity.pop_back();
  try {
    check_against_model(c, model, "c.bin");
    FAIL() << "expected a CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("holds a state of " +
                                         std::to_string(model.particle_count() - 1) +
                                         " particles, but the model built from its scene has " +
                                         std::to_string(model.particle_count())),
              std::string::npos)
        << e.what();
  }
}

TEST(Checkpoint, MissingFileIsRefused) {
  const fs::path dir = fresh_directory("missing");
  EXPECT_NE(message_of(dir / "none.bin").find("cannot open checkpoint"), std::string::npos);
}

}  // namespace
}  // namespace sphcut
