#include "sphcut/io/checkpoint.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/operator_test_support.hpp"
#include "sphcut/core/compile.hpp"
#include "sphcut/core/model.hpp"
#include "sphcut/cutting/convert.hpp"
#include "sphcut/cutting/split.hpp"

namespace sphcut {
namespace {

using test_support::expect_equal_without_explicit_zeros;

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
  c.scene_directory = "/scenes/of/a sample";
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

// A sample with the sections of a cut scene: model edits and cutting progress.
Checkpoint sample_cut(std::size_t particles) {
  Checkpoint c = sample(particles);
  CheckpointCutting cut;
  cut.session.generator.cutting = true;
  cut.session.generator.last_issue = {Vec3(1.0, 0.5, -0.75), Vec3::UnitZ()};
  cut.session.generator.last_pose = {Vec3(1.0, 0.75, -0.75), Vec3::UnitZ()};
  cut.session.generator.start = {Vec3(1.0, 1.0 / 3.0, -0.75), Vec3(0, -0.0, 1)};
  CutSurface surface;
  surface.origin = Vec3(1.0, -0.1, -0.75);
  surface.edge_length = 3.75;
  surface.sweep_length = 0.1 + 0.2;
  cut.session.surfaces = {surface, surface};
  cut.session.statistics = {2, 81, 3, 180, 0, 0.0, 0.0};
  cut.path_finished = false;
  cut.last_model_edit_step = 340;
  cut.frames = {{0.0, "cut_surfaces_000000.vtp"}};
  ModelEdits& e = cut.model;
  e.kind.assign(particles, ParticleKind::Material);
  e.kind[1] = ParticleKind::Hybrid;
  e.kind[2] = ParticleKind::Ghost;
  e.nearest_material.assign(particles, 0);
  e.display_rule.assign(particles, -1);
  e.display_rule[2] = 4;
  e.pair_rule = {-1, 3, 4};
  e.pair_severed = {0, 1, 1};
  e.built_rules = 3;
  e.rule_offsets = {0, 1, 3};
  e.rule_terms = {{0, Mat3::Identity()}, {1, 0.5 * Mat3::Identity()}, {3, -0.0 * Mat3::Ones()}};
  e.rule_constants = {Vec3::Zero(), Vec3(0.1, 0.2, 0.3)};
  e.operator_checksum = 0x0123456789abcdefull;
  c.cutting = cut;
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
  EXPECT_EQ(r.scene_directory, c.scene_directory);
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
  // Header: magic, version 4 (u32 little-endian), payload length.
  const std::string bytes = read_bytes(dir / "c.bin");
  EXPECT_EQ(bytes.substr(0, 8), "SPHCUTCK");
  EXPECT_EQ(bytes.substr(8, 4), std::string("\x04\0\0\0", 4));
  EXPECT_FALSE(r.cutting);
}

TEST(Checkpoint, CutSectionsRoundTripBitExact) {
  const fs::path dir = fresh_directory("roundtrip_cut");
  const Checkpoint c = sample_cut(5);
  write_checkpoint(dir / "c.bin", c);
  const Checkpoint r = read_checkpoint(dir / "c.bin");
  ASSERT_TRUE(r.cutting);
  const CheckpointCutting &a = *r.cutting, &b = *c.cutting;
  EXPECT_TRUE(a.session.generator.cutting);
  for (auto pose :
       {&CutSurfaceGenerator::Progress::last_issue, &CutSurfaceGenerator::Progress::last_pose,
        &CutSurfaceGenerator::Progress::start}) {
    expect_bit_equal({(a.session.generator.*pose).tip, (a.session.generator.*pose).edge},
                     {(b.session.generator.*pose).tip, (b.session.generator.*pose).edge});
  }
  ASSERT_EQ(a.session.surfaces.size(), 2u);
  EXPECT_EQ(bits(a.session.surfaces[1].sweep_length), bits(0.1 + 0.2));
  EXPECT_EQ(a.session.statistics.pairs_severed, 81);
  EXPECT_EQ(a.session.statistics.rows_recompiled, 180);
  EXPECT_FALSE(a.path_finished);
  EXPECT_EQ(a.last_model_edit_step, 340);
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.model.kind, b.model.kind);
  EXPECT_EQ(a.model.nearest_material, b.model.nearest_material);
  EXPECT_EQ(a.model.display_rule, b.model.display_rule);
  EXPECT_EQ(a.model.pair_rule, b.model.pair_rule);
  EXPECT_EQ(a.model.pair_severed, b.model.pair_severed);
  EXPECT_EQ(a.model.built_rules, 3);
  EXPECT_EQ(a.model.rule_offsets, b.model.rule_offsets);
  ASSERT_EQ(a.model.rule_terms.size(), 3u);
  EXPECT_EQ(a.model.rule_terms[2].particle, 3);
  EXPECT_EQ(bits(a.model.rule_terms[2].coefficient(4)), bits(-0.0));
  expect_bit_equal(a.model.rule_constants, b.model.rule_constants);
  EXPECT_EQ(a.model.operator_checksum, 0x0123456789abcdefull);
  EXPECT_EQ(encode_checkpoint(r), read_bytes(dir / "c.bin"));

  // A cut checkpoint cut short or with a byte flipped in its model edits is refused too.
  const std::string whole = read_bytes(dir / "c.bin");
  write_bytes(dir / "short.bin", whole.substr(0, whole.size() - 40));
  EXPECT_NE(
      message_of(dir / "short.bin").find("is truncated: expected " + std::to_string(whole.size())),
      std::string::npos);
  std::string flipped = whole;
  flipped[whole.find("EDIT") + 12] ^= 0x04;
  write_bytes(dir / "flipped.bin", flipped);
  EXPECT_NE(message_of(dir / "flipped.bin").find("checksum mismatch"), std::string::npos);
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

TEST(Checkpoint, OtherVersionsAreRefusedNamingBothVersions) {
  const fs::path dir = fresh_directory("version");
  std::string bytes = encode_checkpoint(sample(2));
  const std::uint32_t newer = 5;
  std::memcpy(bytes.data() + 8, &newer, 4);
  write_bytes(dir / "c.bin", bytes);
  std::string m = message_of(dir / "c.bin");
  EXPECT_NE(m.find("format version 5, newer than version 4"), std::string::npos) << m;
  // Version 3 stored no instrument contacts; its files are not read (version 4 refuses them
  // rather than resume instruments without their contacts).
  const std::uint32_t older = 3;
  std::memcpy(bytes.data() + 8, &older, 4);
  write_bytes(dir / "c.bin", bytes);
  m = message_of(dir / "c.bin");
  EXPECT_NE(m.find("format version 3, older than version 4, the only one this sphcut reads"),
            std::string::npos)
      << m;
}

TEST(Checkpoint, ConsistentChecksumButInconsistentContentIsRefused) {
  const fs::path dir = fresh_directory("forged");
  // The cutting flag set without model edits, then set to 2. It is followed by the
  // instruments' tag and flag (5 bytes), the clamp CSV's tag and length (12) and the
  // checksum (8).
  std::string bytes = encode_checkpoint(sample(2));
  const std::size_t cutting_flag = bytes.size() - 8 - 12 - 5 - 1;
  bytes[cutting_flag] = 1;
  reseal(bytes);
  write_bytes(dir / "c.bin", bytes);
  EXPECT_NE(message_of(dir / "c.bin").find("model edits and cutting section must come together"),
            std::string::npos)
      << message_of(dir / "c.bin");
  bytes[cutting_flag] = 2;
  reseal(bytes);
  write_bytes(dir / "c.bin", bytes);
  EXPECT_NE(message_of(dir / "c.bin").find("the cutting section: flag = 2"), std::string::npos)
      << message_of(dir / "c.bin");

  // A particle kind that does not exist, in a cut checkpoint.
  bytes = encode_checkpoint(sample_cut(3));
  bytes[bytes.find("EDIT") + 4 + 1 + 8 + 1] = 7;  // tag, flag, count, the second kind
  reseal(bytes);
  write_bytes(dir / "c.bin", bytes);
  EXPECT_NE(message_of(dir / "c.bin").find("is malformed: particle kind 7"), std::string::npos)
      << message_of(dir / "c.bin");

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

ModelSpec prestretched_cube(OperatorKind op) {
  ModelSpec spec;
  spec.material = {0.7, 0.3, 0.2, 1.0};
  spec.body.counts = {7, 7, 7};
  spec.body.spacing = 0.25;
  spec.operator_kind = op;
  spec.boundaries.stress_free_rule = StressFreeRule::Copy;
  for (Face f : {Face::MinusX, Face::PlusX}) {
    FaceCondition& c = spec.boundaries.faces[static_cast<int>(f)];
    c.type = FaceType::Fixed;
    c.displacement.gradient = Mat3::Zero();
    c.displacement.gradient(0, 0) = 0.1;
  }
  return spec;
}

// The design resumes rest on: a model rebuilt from its spec with the edits applied and its
// operator compiled whole is the model the cuts' row recompiles left, to the bit, for both
// cut methods and both operator families.
TEST(Checkpoint, ModelEditsRebuildTheCutModelToTheBit) {
  for (const OperatorKind op : {OperatorKind::Variational, OperatorKind::Corrected}) {
    for (const bool convert : {false, true}) {
      SCOPED_TRACE(std::to_string(static_cast<int>(op)) + (convert ? " convert" : " split"));
      const ModelSpec spec = prestretched_cube(op);
      Model cut = build_model(spec);
      const Index built_rules = cut.rules.size();
      if (convert) {
        for (Real z = 2.2; z > 0.6; z -= 0.0625)
          convert_under_blade(cut, {Vec3(0.875, 0.875, z), -Vec3::UnitZ()}, Blade{0.5},
                              cut.reference_position);
      } else {
        CutSurface diagonal;  // a partial cut, then a plane: hybrids and edge links
        diagonal.origin = Vec3(0.3, -1, -1);
        diagonal.edge = Vec3::UnitZ();
        diagonal.sweep = Vec3(1, 1, 0).normalized();
        diagonal.edge_length = 2.0;
        diagonal.sweep_length = 5;
        split_along(cut, diagonal, cut.reference_position);
        CutSurface plane;
        plane.origin = Vec3(0.8, -5, -5);
        plane.edge = Vec3::UnitZ();
        plane.sweep = Vec3::UnitY();
        plane.edge_length = plane.sweep_length = 20;
        split_along(cut, plane, cut.reference_position);
      }
      ASSERT_GT(cut.rules.size(), built_rules);
      const ModelEdits edits = model_edits_of(cut, built_rules);
      EXPECT_EQ(edits.operator_checksum, operator_checksum(compile_operator(cut)));

      Model rebuilt = build_model(spec);
      ASSERT_NO_THROW(apply_model_edits(rebuilt, edits, "c.bin"));
      EXPECT_EQ(rebuilt.kind, cut.kind);
      EXPECT_EQ(rebuilt.display_rule, cut.display_rule);
      EXPECT_EQ(rebuilt.pairs.rule, cut.pairs.rule);
      EXPECT_EQ(rebuilt.rules.size(), cut.rules.size());
      // The cut's splice keeps explicit zeros (compiled_operator.hpp); the rest is the same.
      expect_equal_without_explicit_zeros(rebuilt.op, cut.op);

      // The same edits on the model of another material: the operator differs.
      ModelSpec other = spec;
      other.material.youngs_modulus = 0.8;
      Model wrong = build_model(other);
      try {
        apply_model_edits(wrong, edits, "c.bin");
        FAIL() << "expected a CheckpointError";
      } catch (const CheckpointError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind("checkpoint c.bin does not fit the model built from its scene: the "
                          "operator compiled from its scene and edits has checksum ",
                          0),
                  0u)
            << m;
        EXPECT_NE(m.find("written for another scene or by another version of sphcut"),
                  std::string::npos)
            << m;
      }
    }
  }
}

TEST(Checkpoint, ModelEditsOfAnotherShapeAreRefused) {
  Model small = build_model(prestretched_cube(OperatorKind::Variational));
  ModelEdits edits = model_edits_of(small, small.rules.size());
  edits.pair_rule.pop_back();
  edits.pair_severed.pop_back();
  try {
    apply_model_edits(small, edits, "c.bin");
    FAIL() << "expected a CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "its model edits are of " + std::to_string(small.pairs.neighbor.size() - 1) +
                  " neighbour pairs, the model has " + std::to_string(small.pairs.neighbor.size())),
              std::string::npos)
        << e.what();
  }
  edits = model_edits_of(small, small.rules.size());
  edits.display_rule[0] = small.rules.size();  // a rule the edits do not add
  try {
    apply_model_edits(small, edits, "c.bin");
    FAIL() << "expected a CheckpointError";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("display_rule of particle 0 is " +
                                         std::to_string(small.rules.size())),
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
