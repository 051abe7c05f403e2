#include "sphcut/io/vtk.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include "number_text.hpp"
#include "sphcut/io/atomic_file.hpp"

namespace sphcut {
namespace {

// ASCII keeps the files diffable and needs no base64/compression code.
using number_text::append;
using number_text::append_tuple;

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

void open_array(std::string& out, std::string_view type, std::string_view name, int components) {
  out += "        <DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  out += name;
  out += "\" NumberOfComponents=\"";
  append(out, static_cast<long long>(components));
  out += "\" format=\"ascii\">\n";
}

void close_array(std::string& out) { out += "        </DataArray>\n"; }

// Scalar arrays, a fixed number of values per line so that no line grows unbounded.
template <class Value>
void append_scalars(std::string& out, Index count, Value value_of) {
  constexpr Index per_line = 16;
  for (Index i = 0; i < count; ++i) {
    append(out, static_cast<long long>(value_of(i)));
    out += (i % per_line == per_line - 1 || i + 1 == count) ? '\n' : ' ';
  }
}

// A ghost's shown velocity is the rate of its shown displacement: the display rule
// without its constant, which is a prescribed, time-independent displacement.
Vec3 displayed_rate(const Model& model, Index particle, const std::vector<Vec3>& rate) {
  const Index rule = model.display_rule[particle];
  if (rule < 0) return rate[particle];
  Vec3 value = Vec3::Zero();
  for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t) {
    const SourceTerm& term = model.rules.term(t);
    value += term.coefficient * rate[term.particle];
  }
  return value;
}

}  // namespace

std::string particles_vtu(const Model& model, const State& state) {
  const Index n = model.particle_count();
  const auto expected = static_cast<std::size_t>(n);
  if (state.displacement.size() != expected || state.velocity.size() != expected ||
      model.reference_position.size() != expected || model.display_rule.size() != expected ||
      model.kind.size() != expected)
    throw std::invalid_argument("particles_vtu: state has " +
                                std::to_string(state.displacement.size()) + " displacements and " +
                                std::to_string(state.velocity.size()) + " velocities, model has " +
                                std::to_string(n) + " particles");

  // Evaluated once: used for both the points and the "displacement" array.
  std::vector<Vec3> shown(expected);
  for (Index p = 0; p < n; ++p) shown[p] = displayed_value(model, p, state.displacement);

  std::string out;
  // About 9 doubles of <= 24 characters plus a few integers per particle.
  out.reserve(expected * 256 + 4096);
  out +=
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "  <UnstructuredGrid>\n";
  // "TimeValue" field data is what VTK's XML readers take as the time of a lone file.
  out +=
      "    <FieldData>\n"
      "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
      "format=\"ascii\">\n";
  append(out, state.time);
  out +=
      "\n      </DataArray>\n"
      "    </FieldData>\n";
  out += "    <Piece NumberOfPoints=\"";
  append(out, static_cast<long long>(n));
  out += "\" NumberOfCells=\"";
  append(out, static_cast<long long>(n));
  out += "\">\n";

  out += "      <PointData Scalars=\"kind\" Vectors=\"displacement\">\n";
  open_array(out, "Float64", "displacement", 3);
  for (Index p = 0; p < n; ++p) append_tuple(out, shown[p]);
  close_array(out);
  open_array(out, "Float64", "velocity", 3);
  for (Index p = 0; p < n; ++p) append_tuple(out, displayed_rate(model, p, state.velocity));
  close_array(out);
  open_array(out, "UInt8", "kind", 1);
  append_scalars(out, n, [&](Index p) { return static_cast<int>(model.kind[p]); });
  close_array(out);
  open_array(out, "Int32", "id", 1);
  append_scalars(out, n, [](Index p) { return p; });
  close_array(out);
  out += "      </PointData>\n";

  out += "      <Points>\n";
  open_array(out, "Float64", "Points", 3);
  for (Index p = 0; p < n; ++p) append_tuple(out, model.reference_position[p] + shown[p]);
  close_array(out);
  out += "      </Points>\n";

  // One VTK_VERTEX per particle, so that ParaView renders and filters them directly.
  out += "      <Cells>\n";
  open_array(out, "Int64", "connectivity", 1);
  append_scalars(out, n, [](Index p) { return p; });
  close_array(out);
  open_array(out, "Int64", "offsets", 1);
  append_scalars(out, n, [](Index p) { return static_cast<long long>(p) + 1; });
  close_array(out);
  open_array(out, "UInt8", "types", 1);
  append_scalars(out, n, [](Index) { return 1; });
  close_array(out);
  out += "      </Cells>\n";

  out +=
      "    </Piece>\n"
      "  </UnstructuredGrid>\n"
      "</VTKFile>\n";
  return out;
}

void write_particles_vtu(const std::filesystem::path& file, const Model& model,
                         const State& state) {
  write_file_atomically(file, particles_vtu(model, state));
}

std::string cut_surfaces_vtp(const std::vector<CutSurface>& surfaces) {
  const long long n = static_cast<long long>(surfaces.size());
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "  <PolyData>\n    <Piece NumberOfPoints=\"";
  append(out, 4 * n);
  out += "\" NumberOfPolys=\"";
  append(out, n);
  out +=
      "\">\n      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" "
      "format=\"ascii\">\n";
  for (const CutSurface& s : surfaces)
    for (const Vec3& c : corners(s)) append_tuple(out, c);
  out +=
      "        </DataArray>\n      </Points>\n      <CellData Scalars=\"surface\">\n"
      "        <DataArray type=\"Int32\" Name=\"surface\" format=\"ascii\">\n";
  for (long long i = 0; i < n; ++i) {
    append(out, i);
    out += '\n';
  }
  out +=
      "        </DataArray>\n      </CellData>\n      <Polys>\n"
      "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
  for (long long i = 0; i < 4 * n; ++i) {
    append(out, i);
    out += (i % 4 == 3) ? '\n' : ' ';
  }
  out +=
      "        </DataArray>\n"
      "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
  for (long long i = 1; i <= n; ++i) {
    append(out, 4 * i);
    out += '\n';
  }
  out += "        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  return out;
}

void write_cut_surfaces_vtp(const std::filesystem::path& file,
                            const std::vector<CutSurface>& surfaces) {
  write_file_atomically(file, cut_surfaces_vtp(surfaces));
}

void PvdIndex::add(double time, const std::string& relative_file) {
  // A non-finite timestep would make ParaView reject or misorder the whole series.
  if (!std::isfinite(time))
    throw std::invalid_argument("PvdIndex::add: time of '" + relative_file + "' is not finite");
  if (relative_file.empty()) throw std::invalid_argument("PvdIndex::add: empty file name");
  frames_.emplace_back(time, relative_file);
}

std::string PvdIndex::text() const {
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const auto& [time, file] : frames_) {
    out += "    <DataSet timestep=\"";
    append(out, time);  // shortest exact form: never more than 17 significant digits
    out += "\" group=\"\" part=\"0\" file=\"";
    out += xml_escape(file);
    out += "\"/>\n";
  }
  out +=
      "  </Collection>\n"
      "</VTKFile>\n";
  return out;
}

void PvdIndex::write(const std::filesystem::path& file) const {
  write_file_atomically(file, text());
}

}  // namespace sphcut
