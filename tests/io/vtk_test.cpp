#include "sphcut/io/vtk.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sphcut/io/atomic_file.hpp"
#include "test_support.hpp"

namespace sphcut {
namespace {

namespace fs = std::filesystem;

using test_support::entries;
using test_support::read_file;
using test_support::shell_quote;
using test_support::TempDir;

// 3 x 4 x 5 material particles with a fixed -x face whose prescribed displacement is
// not zero, so ghosts' display rules carry a constant term.
Model small_model() {
  ModelSpec spec;
  spec.body.counts = {3, 4, 5};
  spec.body.spacing = 0.5;
  spec.boundaries.faces[0].type = FaceType::Fixed;
  spec.boundaries.faces[0].displacement.offset = Vec3(0.01, 0.0, -0.02);
  return build_model(spec);
}

// Values with long binary expansions, so that any loss of precision shows.
void deform(const Model& m, State& s) {
  for (const Index p : m.op.rows) {
    const double x = static_cast<double>(p);
    s.displacement[p] = Vec3(0.01 * std::sin(x), -0.003 * std::cos(3 * x), 1e-3 / (x + 3));
    s.velocity[p] = Vec3(std::cos(x) / 7, 1e-20 * x, -std::sin(2 * x) / 3);
  }
  s.time = 0.1 + 0.2;  // 0.30000000000000004: needs all 17 digits
}

// Text of one <DataArray Name="name">, without its tags.
std::string array_text(const std::string& vtu, const std::string& name) {
  const auto tag = vtu.find("Name=\"" + name + "\"");
  if (tag == std::string::npos) return {};
  const auto begin = vtu.find('>', tag) + 1;
  return vtu.substr(begin, vtu.find("</DataArray>", begin) - begin);
}

std::vector<double> numbers(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> values;
  for (double v; in >> v;) values.push_back(v);
  return values;
}

TEST(AtomicFile, WritesExactBytes) {
  TempDir dir;
  const std::string binary("a\0b\n\r\xff", 6);  // NULs and non-ASCII must survive
  write_file_atomically(dir.path() / "bin", binary);
  EXPECT_EQ(read_file(dir.path() / "bin"), binary);
  write_file_atomically(dir.path() / "empty", "");
  EXPECT_TRUE(fs::exists(dir.path() / "empty"));
  EXPECT_EQ(fs::file_size(dir.path() / "empty"), 0u);
}

TEST(AtomicFile, ReplacesExistingFileEntirely) {
  TempDir dir;
  const fs::path file = dir.path() / "out.txt";
  write_file_atomically(file, std::string(10000, 'x'));
  write_file_atomically(file, "short");  // no tail of the longer file may remain
  EXPECT_EQ(read_file(file), "short");
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, MissingDirectoryThrowsNamingPathAndLeavesNoTemporary) {
  TempDir dir;
  const fs::path file = dir.path() / "missing" / "frame.vtu";
  try {
    write_file_atomically(file, "data");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.path() / "missing"));  // not created behind the caller's back
  EXPECT_TRUE(entries(dir.path()).empty());
}

TEST(AtomicFile, FailedRenameRemovesTemporaryAndKeepsTarget) {
  TempDir dir;
  // A non-empty directory cannot be replaced by a file: rename fails after the write.
  const fs::path target = dir.path() / "frame.vtu";
  fs::create_directory(target);
  write_file_atomically(target / "inner", "keep");
  try {
    write_file_atomically(target, "data");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(target.string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"frame.vtu"});
  EXPECT_EQ(read_file(target / "inner"), "keep");
}

TEST(AtomicFile, ConcurrentWritersLeaveOneCompleteFileAndNoTemporaries) {
  TempDir dir;
  const fs::path file = dir.path() / "shared.txt";
  std::vector<std::string> contents;
  for (int t = 0; t < 4; ++t)
    contents.push_back(std::string(100000 + t, static_cast<char>('a' + t)));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 10; ++i) write_file_atomically(file, contents[t]);
    });
  for (auto& thread : threads) thread.join();
  const std::string result = read_file(file);
  EXPECT_NE(std::find(contents.begin(), contents.end(), result), contents.end());
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"shared.txt"});
}

TEST(VtkOutput, VtuAndPvdLoadInVtkWithExactValues) {
  const Model m = small_model();
  State s = make_state(m);
  deform(m, s);
  TempDir dir;
  write_particles_vtu(dir.path() / "frame_0.vtu", m, s);
  const State rest = make_state(m);
  write_particles_vtu(dir.path() / "frame_1.vtu", m, rest);
  PvdIndex pvd;
  pvd.add(s.time, "frame_0.vtu");
  pvd.add(1.0 / 3.0, "frame_1.vtu");
  pvd.write(dir.path() / "series.pvd");

  // Every particle's expected values, computed here independently of the writer's text.
  nlohmann::json expected;
  expected["points"] = m.particle_count();
  expected["material"] = m.count(ParticleKind::Material);
  expected["ghost"] = m.count(ParticleKind::Ghost);
  expected["time"] = s.time;
  auto to_json = [](const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json particles = nlohmann::json::array();
  for (Index p = 0; p < m.particle_count(); ++p) {
    const Vec3 d = displayed_value(m, p, s.displacement);
    Vec3 u = displayed_value(m, p, s.velocity);
    if (m.display_rule[p] >= 0) u -= m.rules.constant(m.display_rule[p]);
    particles.push_back({{"id", p},
                         {"kind", static_cast<int>(m.kind[p])},
                         {"reference", to_json(m.reference_position[p])},
                         {"point", to_json(m.reference_position[p] + d)},
                         {"displacement", to_json(d)},
                         {"velocity", to_json(u)}});
  }
  expected["particles"] = particles;
  expected["frames"] = {
      {{"time", s.time}, {"file", "frame_0.vtu"}, {"points", m.particle_count()}},
      {{"time", 1.0 / 3.0}, {"file", "frame_1.vtu"}, {"points", m.particle_count()}}};
  const fs::path json_file = dir.path() / "expected.json";
  std::ofstream(json_file) << expected.dump();

  // /usr/bin/python3 explicitly: the python3 first on PATH may lack the vtk module.
  const std::string command =
      "/usr/bin/python3 " + shell_quote(SPHCUT_SOURCE_DIR "/tests/io/read_vtk.py") + " " +
      shell_quote((dir.path() / "frame_0.vtu").string()) + " " +
      shell_quote((dir.path() / "series.pvd").string()) + " " + shell_quote(json_file.string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status)) << command;
  EXPECT_NE(WEXITSTATUS(status), 3) << "python3-vtk9 is not installed (scripts/setup.sh)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << command;
}

TEST(VtkOutput, GhostVelocityIsTheRateOfItsShownDisplacement) {
  // At rest next to a fixed face with a non-zero prescribed displacement: ghosts show
  // that displacement, but a constant displacement has zero velocity.
  const Model m = small_model();
  const std::string vtu = particles_vtu(m, make_state(m));
  const auto u = numbers(array_text(vtu, "velocity"));
  const auto d = numbers(array_text(vtu, "displacement"));
  ASSERT_EQ(u.size(), 3u * static_cast<std::size_t>(m.particle_count()));
  ASSERT_EQ(d.size(), u.size());
  for (double v : u) ASSERT_EQ(v, 0.0);
  EXPECT_NE(std::count(d.begin(), d.end(), 0.0), static_cast<std::ptrdiff_t>(d.size()));
}

TEST(VtkOutput, LayoutCountsAndKinds) {
  const Model m = small_model();
  const std::string vtu = particles_vtu(m, make_state(m));
  const auto n = static_cast<std::size_t>(m.particle_count());
  EXPECT_EQ(n, 7u * 8u * 9u);  // two ghost layers around 3 x 4 x 5
  EXPECT_NE(vtu.find("NumberOfPoints=\"504\" NumberOfCells=\"504\""), std::string::npos);
  EXPECT_NE(vtu.find("byte_order=\"LittleEndian\""), std::string::npos);
  const auto kinds = numbers(array_text(vtu, "kind"));
  ASSERT_EQ(kinds.size(), n);
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), 0.0), 60);
  EXPECT_EQ(std::count(kinds.begin(), kinds.end(), 1.0), 444);
  const auto offsets = numbers(array_text(vtu, "offsets"));
  ASSERT_EQ(offsets.size(), n);
  EXPECT_EQ(offsets.front(), 1.0);
  EXPECT_EQ(offsets.back(), static_cast<double>(n));
  const auto types = numbers(array_text(vtu, "types"));
  EXPECT_EQ(std::count(types.begin(), types.end(), 1.0), static_cast<std::ptrdiff_t>(n));
}

TEST(VtkOutput, RejectsStateOfAnotherModel) {
  const Model m = small_model();
  State s = make_state(m);
  s.displacement.pop_back();
  EXPECT_THROW(particles_vtu(m, s), std::invalid_argument);
}

TEST(VtkOutput, PvdEscapesFileNamesAndKeepsFullPrecision) {
  PvdIndex pvd;
  pvd.add(0.1 + 0.2, "a&b\"<c>.vtu");
  pvd.add(0.0, "frame_0.vtu");
  const std::string text = pvd.text();
  EXPECT_NE(text.find("type=\"Collection\""), std::string::npos);
  EXPECT_NE(text.find("timestep=\"0.30000000000000004\""), std::string::npos) << text;
  EXPECT_NE(text.find("file=\"a&amp;b&quot;&lt;c&gt;.vtu\""), std::string::npos) << text;
  EXPECT_NE(text.find("timestep=\"0\" group=\"\" part=\"0\" file=\"frame_0.vtu\""),
            std::string::npos)
      << text;
  EXPECT_THROW(pvd.add(std::nan(""), "x.vtu"), std::invalid_argument);
  EXPECT_THROW(pvd.add(HUGE_VAL, "x.vtu"), std::invalid_argument);
}

TEST(VtkOutput, WritesHundredThousandParticlesQuickly) {
  ModelSpec spec;
  spec.body.counts = {44, 44, 44};  // 48^3 = 110592 particles with the ghost layers
  spec.body.spacing = 0.1;
  const Model m = build_model(spec);
  State s = make_state(m);
  deform(m, s);
  TempDir dir;
  const auto start = std::chrono::steady_clock::now();
  write_particles_vtu(dir.path() / "big.vtu", m, s);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  RecordProperty("seconds", std::to_string(seconds));
  std::cout << "wrote " << m.particle_count() << " particles ("
            << static_cast<double>(fs::file_size(dir.path() / "big.vtu")) / 1e6 << " MB) in "
            << seconds << " s\n";
  // Generous bound (Debug builds, loaded CI machines); Release takes a small fraction.
  EXPECT_LT(seconds, 5.0);
}

}  // namespace
}  // namespace sphcut
