#include "sphcut/surface/marching_cubes.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "count_bits.hpp"
#include "marching_cubes_table.hpp"
#include "sphcut/core/parallel.hpp"
#include "sphcut/core/written_capacity.hpp"

namespace sphcut {
namespace {

using Word = std::uint64_t;
constexpr int word_bits = 64;

// A grid point costs a few operations here, far less than a particle in the step, so the
// loops go parallel only from a larger size (32^3 points) on.
constexpr std::int64_t parallel_point_threshold = 8 * std::int64_t{parallel_threshold};

std::string point_name(Index i, Index j, Index k) {
  return "(" + std::to_string(i) + ", " + std::to_string(j) + ", " + std::to_string(k) + ")";
}

void validate_input(const ScalarGrid& field, Real iso) {
  const GridGeometry& g = field.geometry;
  if (!std::isfinite(iso)) {
    std::ostringstream message;
    message << "marching_cubes: iso is " << iso << " (must be finite)";
    throw std::invalid_argument(message.str());
  }
  if (!(g.spacing > 0) || !std::isfinite(g.spacing)) {
    std::ostringstream message;
    message << "marching_cubes: geometry.spacing is " << g.spacing << " (must be > 0)";
    throw std::invalid_argument(message.str());
  }
  if (!g.origin.allFinite()) {
    std::ostringstream message;
    message << "marching_cubes: geometry.origin is (" << g.origin.x() << ", " << g.origin.y()
            << ", " << g.origin.z() << ") (must be finite)";
    throw std::invalid_argument(message.str());
  }
  for (int axis = 0; axis < 3; ++axis)
    if (g.points[static_cast<std::size_t>(axis)] < 0)
      throw std::invalid_argument(
          "marching_cubes: geometry.points[" + std::to_string(axis) + "] is " +
          std::to_string(g.points[static_cast<std::size_t>(axis)]) + " (must be >= 0)");
  const std::int64_t expected = std::int64_t{g.points[0]} * g.points[1] * g.points[2];
  // Up to three vertices per point must be numbered by an Index.
  if (3 * expected > std::numeric_limits<Index>::max())
    throw std::invalid_argument("marching_cubes: grid of " + std::to_string(expected) +
                                " points is too large");
  if (static_cast<std::int64_t>(field.values.size()) != expected)
    throw std::invalid_argument(
        "marching_cubes: field.values has " + std::to_string(field.values.size()) +
        " values but the geometry has " + std::to_string(expected) + " points");
}

[[noreturn]] void throw_non_finite(const ScalarGrid& field) {
  const GridGeometry& g = field.geometry;
  for (Index k = 0; k < g.points[2]; ++k)
    for (Index j = 0; j < g.points[1]; ++j)
      for (Index i = 0; i < g.points[0]; ++i) {
        const Real v = field.values[static_cast<std::size_t>(g.index(i, j, k))];
        if (!std::isfinite(v)) {
          std::ostringstream message;
          message << "marching_cubes: field value at point " << point_name(i, j, k) << " is " << v;
          throw std::invalid_argument(message.str());
        }
      }
  throw std::logic_error("marching_cubes: non-finite value reported but not found");
}

// Bit b of word w of a row is point i = 64 w + b. The word of "the point one further in
// i" for each bit: bit b of the result is bit b + 1 of the row.
Word next_point_bits(const Word* row, Index w, Index words) {
  const Word high = w + 1 < words ? row[w + 1] << (word_bits - 1) : 0;
  return (row[w] >> 1) | high;
}

Word low_bits(int count) { return count == 0 ? 0 : (~Word{0} >> (word_bits - count)); }

// The bit planes of one extraction. Rows of points are r = j + ny k; each row holds
// `words` words of bits. Vertex ids: row r's crossing edges in x, then y, then z order,
// each numbered from vertex_base of its word plus the crossings below it in that word.
struct Planes {
  std::vector<Word> inside;           // (rows * words) bit set: value > iso
  std::vector<Word> crossing[3];      // (rows * words) bit i: edge from point i along axis
  std::vector<Index> vertex_base[3];  // (rows * words) id of the word's first crossing
  std::vector<Index> row_base;        // (rows + 1) id of each row's first crossing
  // (cell rows + 1) index of the first triangle of each row of cells c = j + (ny - 1) k,
  // the cells between point rows j, j + 1 and layers k, k + 1: triangles are in c order.
  std::vector<std::size_t> cell_row_first;
};

// Everything the passes share.
struct Extraction {
  Extraction(const ScalarGrid& grid, Real iso_value, Planes& bit_planes)
      : field(grid),
        iso(iso_value),
        nx(grid.geometry.points[0]),
        ny(grid.geometry.points[1]),
        nz(grid.geometry.points[2]),
        words((nx + word_bits - 1) / word_bits),
        planes(bit_planes) {}

  const ScalarGrid& field;
  Real iso;
  Index nx, ny, nz, words;
  Planes& planes;

  Index row(Index j, Index k) const { return j + ny * k; }
  Index rows() const { return ny * nz; }
  std::size_t slot(Index r, Index w) const {
    return std::size_t(r) * std::size_t(words) + std::size_t(w);
  }

  template <bool kHardware>
  Index vertex_id(int axis, Index i, Index j, Index k) const {
    const std::size_t at = slot(row(j, k), i / word_bits);
    const Word below = planes.crossing[axis][at] & low_bits(i % word_bits);
    return planes.vertex_base[axis][at] + count_bits_as<kHardware>(below);
  }

  Real value(Index i, Index j, Index k) const {
    return field.values[static_cast<std::size_t>(field.geometry.index(i, j, k))];
  }

  // Central differences inside, one-sided at the border, in grid units (times the
  // spacing): only its direction is used.
  Vec3 gradient(Index i, Index j, Index k) const {
    const Real* f = field.values.data();
    const Index p = field.geometry.index(i, j, k);
    const Index coordinate[3] = {i, j, k}, count[3] = {nx, ny, nz};
    const Index stride[3] = {1, nx, nx * ny};
    Vec3 g;
    for (int axis = 0; axis < 3; ++axis) {
      const bool has_low = coordinate[axis] > 0, has_high = coordinate[axis] + 1 < count[axis];
      const Index lo = has_low ? p - stride[axis] : p, hi = has_high ? p + stride[axis] : p;
      g[axis] = (f[hi] - f[lo]) * (has_low && has_high ? 0.5 : 1.0);
    }
    return g;
  }
};

// The passes that count bits, chosen by the CPU (defined below, with triangulate_layer).
struct RowResult;
struct Reuse;
struct VertexOutput;
struct BitPasses {
  RowResult (*place_row)(const Extraction&, Index, const VertexOutput&, const Reuse*);
  void (*triangulate)(const Extraction&, Index, const std::uint8_t*,
                      std::vector<std::array<Index, 3>>&, std::size_t*);
  Index (*row_crossings)(const Extraction&, Index);
  void (*number_row)(Extraction&, Index);
};
const BitPasses& bit_passes();

// Sets bits[w] for the row of n values: bit b of word w is whether value 64 w + b > iso.
// Returns whether every value is finite. SSE2 (every x86-64) compares two values per
// instruction; the compiler does not vectorise the portable loop.
bool classify_row(const Real* line, Index n, Real iso, Word* bits) {
  Index i = 0;
  bool finite = true;
#if defined(__SSE2__)
  const __m128d threshold = _mm_set1_pd(iso);
  __m128d not_finite = _mm_setzero_pd();
  for (; i + word_bits <= n; i += word_bits) {
    Word word = 0;
    for (int pair = 0; pair < word_bits / 2; ++pair) {
      const __m128d v = _mm_loadu_pd(line + i + 2 * pair);
      word |= Word(unsigned(_mm_movemask_pd(_mm_cmpgt_pd(v, threshold)))) << (2 * pair);
      const __m128d zero_if_finite = _mm_sub_pd(v, v);  // NaN for inf and NaN
      not_finite = _mm_or_pd(not_finite, _mm_cmpunord_pd(zero_if_finite, zero_if_finite));
    }
    bits[i / word_bits] = word;
  }
  finite = _mm_movemask_pd(not_finite) == 0;
#endif
  for (; i < n; i += word_bits) {
    Word word = 0;
    const Index end = std::min(n, i + word_bits);
    for (Index p = i; p < end; ++p) {
      word |= Word(line[p] > iso) << (p - i);
      finite = finite && std::isfinite(line[p]);
    }
    bits[i / word_bits] = word;
  }
  return finite;
}

// Sets the inside bits of every row; returns false when a value is not finite.
bool classify_points(Extraction& x) {
  const Index rows = x.rows();
  x.planes.inside.resize(static_cast<std::size_t>(rows * x.words));
  const bool parallel = std::int64_t{rows} * x.nx >= parallel_point_threshold;
  int finite = 1;
#pragma omp parallel for schedule(static) reduction(min : finite) if (parallel)
  for (Index r = 0; r < rows; ++r) {
    const bool row_finite = classify_row(x.field.values.data() + std::size_t(r) * std::size_t(x.nx),
                                         x.nx, x.iso, x.planes.inside.data() + x.slot(r, 0));
    if (!row_finite) finite = 0;
  }
  return finite != 0;
}

// The inside bits from the previous ones, reclassifying only the words of the rows that
// hold a changed point; returns false when one of those values is not finite.
// Measured on 46^3 particles at resolution 128 (18k rows changed per update, loaded
// machine): 3.8 ms without prefetching, 2.1 ms two rows ahead, 1.2 ms six rows ahead.
constexpr Index prefetch_rows = 6;
bool classify_changed_points(Extraction& x, const std::vector<Word>& previous_inside,
                             const GridChanges& changes, Index& rows_classified,
                             std::vector<std::uint8_t>& inside_changed) {
  x.planes.inside = previous_inside;
  const Index rows = x.rows();
  inside_changed.assign(static_cast<std::size_t>(rows), 0);
  int finite = 1;
  Index classified = 0;
  const bool parallel = std::int64_t{rows} * x.words >= parallel_point_threshold / word_bits;
#pragma omp parallel for schedule(static) reduction(min : finite) reduction(+ : classified) \
    if (parallel)
  for (Index r = 0; r < rows; ++r) {
    const Real* line = x.field.values.data() + std::size_t(r) * std::size_t(x.nx);
    // The changed spans of a row are a few cache lines, a row apart: too short a stream
    // for the hardware prefetcher, so the values of a row a few rows on are asked for now.
    if (r + prefetch_rows < rows) {
      const Real* ahead = line + prefetch_rows * std::size_t(x.nx);
      for (Index w = 0; w < x.words; ++w) {
        const Word changed = changes.bits[x.slot(r + prefetch_rows, w)];
        if (changed == 0) continue;
        const Index low = w * word_bits + std::countr_zero(changed);
        const Index high = w * word_bits + word_bits - 1 - std::countl_zero(changed);
        for (Index i = low; i <= high; i += 8) __builtin_prefetch(ahead + i);
        __builtin_prefetch(ahead + high);
      }
    }
    bool any = false;
    Word flipped = 0;
    for (Index w = 0; w < x.words; ++w) {
      const Word changed = changes.bits[x.slot(r, w)];
      if (changed == 0) continue;
      any = true;
      // Only the span of the word's changed bits.
      const int low = std::countr_zero(changed), high = word_bits - 1 - std::countl_zero(changed);
      const Index first = w * word_bits + low;
      const Index count = std::min(Index(high - low + 1), x.nx - first);
      Word span = 0;
      if (!classify_row(line + first, count, x.iso, &span)) finite = 0;
      const Word in_span = low_bits(int(count)) << low;
      Word& word = x.planes.inside[x.slot(r, w)];
      const Word before = word;
      word = (word & ~in_span) | (span << low);
      flipped |= word ^ before;
    }
    classified += any;
    inside_changed[static_cast<std::size_t>(r)] = flipped != 0;
  }
  rows_classified = classified;
  return finite != 0;
}

// Crossing masks per row and axis, then vertex ids by a prefix sum over rows and words.
// Returns the vertex count.
Index number_vertices(Extraction& x) {
  const Index rows = x.rows(), words = x.words;
  const std::size_t slots = static_cast<std::size_t>(rows * words);
  Planes& p = x.planes;
  for (int axis = 0; axis < 3; ++axis) {
    p.crossing[axis].resize(slots);
    p.vertex_base[axis].resize(slots);
  }
  const Word last_x_word_mask = low_bits((x.nx - 1) % word_bits);  // edges i < nx - 1
  const Index last_x_word = (x.nx - 1) / word_bits;
  const bool parallel = std::int64_t{rows} * x.nx >= parallel_point_threshold;
#pragma omp parallel for schedule(static) if (parallel)
  for (Index r = 0; r < rows; ++r) {
    const Index j = r % x.ny, k = r / x.ny;
    const Word* here = p.inside.data() + x.slot(r, 0);
    const Word* up_y = j + 1 < x.ny ? here + words : nullptr;
    const Word* up_z = k + 1 < x.nz ? here + std::size_t(x.ny) * std::size_t(words) : nullptr;
    for (Index w = 0; w < words; ++w) {
      const std::size_t at = x.slot(r, w);
      Word along_x = here[w] ^ next_point_bits(here, w, words);
      if (w == last_x_word) along_x &= last_x_word_mask;
      p.crossing[0][at] = along_x;
      p.crossing[1][at] = up_y ? here[w] ^ up_y[w] : 0;
      p.crossing[2][at] = up_z ? here[w] ^ up_z[w] : 0;
    }
  }
  // Each row's crossings (in parallel), the rows' first ids (a serial prefix sum of one
  // add per row), then every word's first id (in parallel).
  std::vector<Index>& row_base = p.row_base;
  row_base.resize(static_cast<std::size_t>(rows) + 1);
  const BitPasses& bits = bit_passes();
#pragma omp parallel for schedule(static) if (parallel)
  for (Index r = 0; r < rows; ++r)
    row_base[static_cast<std::size_t>(r) + 1] = bits.row_crossings(x, r);
  row_base[0] = 0;
  for (Index r = 0; r < rows; ++r)
    row_base[static_cast<std::size_t>(r) + 1] += row_base[static_cast<std::size_t>(r)];
#pragma omp parallel for schedule(static) if (parallel)
  for (Index r = 0; r < rows; ++r) bits.number_row(x, r);
  return row_base[static_cast<std::size_t>(rows)];
}

// Bit i of row r of `dilated`: a point within one step in each axis of point i of row r
// is marked in `changes` (a 3 x 3 x 3 box).
void dilate_changes(const Extraction& x, const GridChanges& changes, std::vector<Word>& dilated,
                    std::vector<Word>& scratch) {
  const Index rows = x.rows(), words = x.words;
  const std::size_t slots = static_cast<std::size_t>(rows * words);
  scratch.resize(slots);
  dilated.resize(slots);
  const bool parallel = std::int64_t{rows} * x.nx >= parallel_point_threshold;
#pragma omp parallel if (parallel)
  {
#pragma omp for schedule(static)
    for (Index r = 0; r < rows; ++r) {  // along x, with the carries between words
      const Word* c = changes.bits.data() + x.slot(r, 0);
      for (Index w = 0; w < words; ++w) {
        const Word from_below = (c[w] << 1) | (w > 0 ? c[w - 1] >> (word_bits - 1) : 0);
        scratch[x.slot(r, w)] = c[w] | from_below | next_point_bits(c, w, words);
      }
    }
#pragma omp for schedule(static)
    for (Index r = 0; r < rows; ++r) {  // along y
      const Index j = r % x.ny;
      for (Index w = 0; w < words; ++w) {
        Word d = scratch[x.slot(r, w)];
        if (j > 0) d |= scratch[x.slot(r - 1, w)];
        if (j + 1 < x.ny) d |= scratch[x.slot(r + 1, w)];
        dilated[x.slot(r, w)] = d;
      }
    }
#pragma omp for schedule(static)
    for (Index r = 0; r < rows; ++r) {  // along z, back into scratch
      const Index k = r / x.ny;
      for (Index w = 0; w < words; ++w) {
        Word d = dilated[x.slot(r, w)];
        if (k > 0) d |= dilated[x.slot(r - x.ny, w)];
        if (k + 1 < x.nz) d |= dilated[x.slot(r + x.ny, w)];
        scratch[x.slot(r, w)] = d;
      }
    }
  }
  std::swap(dilated, scratch);
}

// How the old ids of a reused row of cells move: by `low` below `split`, else by `high`.
struct CellRowShift {
  Index low = 0, high = 0, split = 0;
  Index operator()(Index id) const { return id + (id < split ? low : high); }
};

// What an update may copy from: the previous extraction of the same geometry and iso,
// and which vertices are near a changed point.
struct Reuse {
  const Planes& planes;
  const TriangleMesh& mesh;
  const std::vector<std::uint8_t>& flagged;
  const std::vector<Word>& dilated;                 // dilate_changes
  const std::vector<std::uint8_t>& inside_changed;  // per row of points: a bit flipped

  // Row r's inside and crossing bits are the previous extraction's (its crossings along y
  // and z also read the next rows), so its vertices lie in its block in the same order.
  bool row_same(const Extraction& x, Index r) const {
    const Index j = r % x.ny, k = r / x.ny;
    const std::uint8_t* changed = inside_changed.data();
    return !changed[r] && !(j + 1 < x.ny && changed[r + 1]) && !(k + 1 < x.nz && changed[r + x.ny]);
  }

  // The cells between point rows j, j + 1 of layers k, k + 1 have the previous triangles,
  // renumbered, when those four rows are the same. Rows j and j + 1 of a layer are
  // consecutive and row j's count is the same, so their ids all moved alike: an old id of
  // layer k's pair moves by its first row's shift, one of layer k + 1's (from `split` on)
  // by that pair's.
  bool cell_row_same(const Extraction& x, Index j, Index k, CellRowShift& shift) const {
    const Index r = x.row(j, k);
    if (!row_same(x, r) || !row_same(x, r + 1) || !row_same(x, r + x.ny) ||
        !row_same(x, r + x.ny + 1))
      return false;
    const auto moved = [&](Index row) {
      return x.planes.row_base[static_cast<std::size_t>(row)] -
             planes.row_base[static_cast<std::size_t>(row)];
    };
    shift = {moved(r), moved(r + x.ny), planes.row_base[static_cast<std::size_t>(r + x.ny)]};
    return true;
  }
};

// Where the vertices go; flagged[v]: v's gradient vanished (its normal is the face normal
// pass's, and its offset comes after that).
struct VertexOutput {
  TriangleMesh& mesh;
  std::vector<std::uint8_t>& flagged;
  Real offset;
};

// Computes vertex `id` on the edge from point (i, j, k) along axis; returns whether its
// gradient vanished (it then gets the edge direction towards the outside end as normal
// and no offset yet).
bool compute_vertex(const Extraction& x, int axis, Index i, Index j, Index k, Index id,
                    const VertexOutput& out) {
  const GridGeometry& g = x.field.geometry;
  Int3 end{i, j, k};
  ++end[static_cast<std::size_t>(axis)];
  const Real a = x.value(i, j, k), b = x.value(end[0], end[1], end[2]);
  // The ends lie on different sides of iso, so b != a and t is in [0, 1).
  const Real t = (x.iso - a) / (b - a);
  Vec3 position = g.point(i, j, k);
  position[axis] += t * g.spacing;
  const Vec3 gradient = (1 - t) * x.gradient(i, j, k) + t * x.gradient(end[0], end[1], end[2]);
  const Real length = gradient.norm();
  Vec3 normal;
  bool vanished = false;
  if (length > std::numeric_limits<Real>::min() && std::isfinite(length)) {
    normal = -gradient / length;
    if (out.offset != 0) position += out.offset * normal;
  } else {
    normal = Vec3::Zero();
    normal[axis] = a > x.iso ? 1 : -1;  // from the inside end to the outside end
    vanished = true;
  }
  out.mesh.vertices[static_cast<std::size_t>(id)] = position;
  out.mesh.normals[static_cast<std::size_t>(id)] = normal;
  out.flagged[static_cast<std::size_t>(id)] = vanished ? 1 : 0;
  return vanished;
}

struct RowResult {
  bool any_flagged = false;
  Index computed = 0;
};

// The crossings of word w of row r along axis whose vertex must be computed: those whose
// start or end point is within one step of a changed point.
Word near_changes(const Extraction& x, const Reuse& reuse, Index r, int axis, Index w) {
  const Index j = r % x.ny, k = r / x.ny;
  const Word* d = reuse.dilated.data();
  Word dirty = d[x.slot(r, w)];
  if (axis == 0) dirty |= next_point_bits(d + x.slot(r, 0), w, x.words);
  if (axis == 1 && j + 1 < x.ny) dirty |= d[x.slot(r + 1, w)];
  if (axis == 2 && k + 1 < x.nz) dirty |= d[x.slot(r + x.ny, w)];
  return dirty;
}

// Row r's vertices as one block from the previous mesh, when the row is the same
// (Reuse::row_same) and none of its vertices is near a change or had a vanished gradient:
// what the vertex-by-vertex copy would give, without finding each old id. Returns false,
// having written nothing, otherwise.
bool copy_unchanged_row(const Extraction& x, Index r, const VertexOutput& out, const Reuse& reuse) {
  if (!reuse.row_same(x, r)) return false;
  for (int axis = 0; axis < 3; ++axis)
    for (Index w = 0; w < x.words; ++w)
      if ((x.planes.crossing[axis][x.slot(r, w)] & near_changes(x, reuse, r, axis, w)) != 0)
        return false;
  const auto row = static_cast<std::size_t>(r);
  const auto to = static_cast<std::ptrdiff_t>(x.planes.row_base[row]);
  const auto from = static_cast<std::ptrdiff_t>(reuse.planes.row_base[row]);
  const std::ptrdiff_t count = x.planes.row_base[row + 1] - x.planes.row_base[row];
  const auto old_flagged = reuse.flagged.begin() + from;
  if (std::find(old_flagged, old_flagged + count, std::uint8_t{1}) != old_flagged + count)
    return false;
  std::copy_n(reuse.mesh.vertices.begin() + from, count, out.mesh.vertices.begin() + to);
  std::copy_n(reuse.mesh.normals.begin() + from, count, out.mesh.normals.begin() + to);
  std::fill_n(out.flagged.begin() + to, count, std::uint8_t{0});
  return true;
}

// The vertices of row r: computed, or copied from `reuse` where no point they depend on
// changed (and their gradient did not vanish).
template <bool kHardware>
inline __attribute__((always_inline)) RowResult place_row_vertices(const Extraction& x, Index r,
                                                                   const VertexOutput& out,
                                                                   const Reuse* reuse) {
  const Index j = r % x.ny, k = r / x.ny;
  RowResult result;
  if (reuse != nullptr && copy_unchanged_row(x, r, out, *reuse)) return result;
  for (int axis = 0; axis < 3; ++axis) {
    for (Index w = 0; w < x.words; ++w) {
      const std::size_t at = x.slot(r, w);
      Word bits = x.planes.crossing[axis][at];
      if (bits == 0) continue;
      const Word dirty = reuse != nullptr ? near_changes(x, *reuse, r, axis, w) : ~Word{0};
      Index id = x.planes.vertex_base[axis][at];
      while (bits != 0) {
        const int b = std::countr_zero(bits);
        bits &= bits - 1;
        bool copied = false;
        if (((dirty >> b) & 1) == 0) {
          // Unchanged values on both sides: the edge crossed before as well.
          const Word before = reuse->planes.crossing[axis][at];
          if ((before >> b) & 1) {
            const Index old = reuse->planes.vertex_base[axis][at] +
                              count_bits_as<kHardware>(before & low_bits(b));
            if (!reuse->flagged[static_cast<std::size_t>(old)]) {
              out.mesh.vertices[static_cast<std::size_t>(id)] =
                  reuse->mesh.vertices[static_cast<std::size_t>(old)];
              out.mesh.normals[static_cast<std::size_t>(id)] =
                  reuse->mesh.normals[static_cast<std::size_t>(old)];
              out.flagged[static_cast<std::size_t>(id)] = 0;
              copied = true;
            }
          }
        }
        if (!copied) {
          ++result.computed;
          if (compute_vertex(x, axis, w * word_bits + b, j, k, id, out)) result.any_flagged = true;
        }
        ++id;
      }
    }
  }
  return result;
}

// The triangles of the cells of layer k (between point layers k and k + 1), row by row,
// appended to out, each row's count in counts[j]; the rows with reused[j] set are skipped
// (reused may be null).
template <bool kHardware>
inline __attribute__((always_inline)) void triangulate_layer(const Extraction& x, Index k,
                                                             const std::uint8_t* reused,
                                                             std::vector<std::array<Index, 3>>& out,
                                                             std::size_t* counts) {
  const auto& cases = detail::marching_cubes_cases();
  const Index words = x.words;
  const Word last_cell_word_mask = low_bits((x.nx - 1) % word_bits);  // cells i < nx - 1
  const Index last_cell_word = (x.nx - 1) / word_bits;
  for (Index j = 0; j + 1 < x.ny; ++j) {
    if (reused != nullptr && reused[j]) continue;
    const std::size_t before = out.size();
    // The four rows of points that bound this row of cells: (dy, dz) = 00, 10, 01, 11.
    const Word* rows[4] = {
        x.planes.inside.data() + std::size_t(x.row(j, k)) * std::size_t(words),
        x.planes.inside.data() + std::size_t(x.row(j + 1, k)) * std::size_t(words),
        x.planes.inside.data() + std::size_t(x.row(j, k + 1)) * std::size_t(words),
        x.planes.inside.data() + std::size_t(x.row(j + 1, k + 1)) * std::size_t(words)};
    for (Index w = 0; w < words; ++w) {
      Word corner[8];  // bit b: corner c of cell i = 64 w + b is inside
      for (int q = 0; q < 4; ++q) {
        corner[2 * q] = rows[q][w];
        corner[2 * q + 1] = next_point_bits(rows[q], w, words);
      }
      Word any = 0, all = ~Word{0};
      for (const Word c : corner) {
        any |= c;
        all &= c;
      }
      Word cells = any & ~all;  // cells with corners on both sides
      if (w == last_cell_word) cells &= last_cell_word_mask;
      while (cells != 0) {
        const int b = std::countr_zero(cells);
        cells &= cells - 1;
        const Index i = w * word_bits + b;
        // Corner c = dx + 2 dy + 4 dz; corner[] is ordered (dx fastest, then dy, dz).
        unsigned case_index = 0;
        for (int c = 0; c < 8; ++c) case_index |= unsigned((corner[c] >> b) & 1) << c;
        const detail::MarchingCubesCase& entry = cases[case_index];
        Index edge_vertex[detail::cube_edge_count];
        unsigned known = 0;
        auto vertex_of = [&](int e) {
          if (((known >> e) & 1) == 0) {
            const detail::CubeEdge edge = detail::cube_edge(e);
            const Index di = edge.start & 1, dj = (edge.start >> 1) & 1, dk = (edge.start >> 2) & 1;
            edge_vertex[e] = x.template vertex_id<kHardware>(edge.axis, i + di, j + dj, k + dk);
            known |= 1u << e;
          }
          return edge_vertex[e];
        };
        for (int t = 0; t < entry.triangle_count; ++t) {
          const auto& tri = entry.triangles[static_cast<std::size_t>(t)];
          out.push_back({vertex_of(tri[0]), vertex_of(tri[1]), vertex_of(tri[2])});
        }
      }
    }
    counts[j] = out.size() - before;
  }
}

// The passes that count bits, in two builds: for the x86-64 baseline (count_bits) and for
// CPUs with popcnt (one instruction per word; the triangles' vertex ids count the
// crossings below an edge in its word, millions of counts per update at 128 cells across).
// Both count exactly, so both give the same mesh (set_bit_count switches, for tests).
template <bool kHardware>
inline __attribute__((always_inline)) Index row_crossings(const Extraction& x, Index r) {
  Index count = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (Index w = 0; w < x.words; ++w)
      count += count_bits_as<kHardware>(x.planes.crossing[axis][x.slot(r, w)]);
  return count;
}
// Every word's first vertex id in row r, from the row's first (row_base).
template <bool kHardware>
inline __attribute__((always_inline)) void number_row(Extraction& x, Index r) {
  Planes& p = x.planes;
  Index next = p.row_base[static_cast<std::size_t>(r)];
  for (int axis = 0; axis < 3; ++axis)
    for (Index w = 0; w < x.words; ++w) {
      const std::size_t at = x.slot(r, w);
      p.vertex_base[axis][at] = next;
      next += count_bits_as<kHardware>(p.crossing[axis][at]);
    }
}

#define SPHCUT_BIT_PASSES(attributes, name, hardware)                                          \
  attributes RowResult name##_place_row(const Extraction& x, Index r, const VertexOutput& out, \
                                        const Reuse* reuse) {                                  \
    return place_row_vertices<hardware>(x, r, out, reuse);                                     \
  }                                                                                            \
  attributes void name##_triangulate(const Extraction& x, Index k, const std::uint8_t* reused, \
                                     std::vector<std::array<Index, 3>>& out,                   \
                                     std::size_t* counts) {                                    \
    triangulate_layer<hardware>(x, k, reused, out, counts);                                    \
  }                                                                                            \
  attributes Index name##_row_crossings(const Extraction& x, Index r) {                        \
    return row_crossings<hardware>(x, r);                                                      \
  }                                                                                            \
  attributes void name##_number_row(Extraction& x, Index r) { number_row<hardware>(x, r); }
SPHCUT_BIT_PASSES(, portable, false)
#if defined(__x86_64__) && defined(__GNUC__)
SPHCUT_BIT_PASSES(__attribute__((target("popcnt"))), popcnt, true)
#endif
#undef SPHCUT_BIT_PASSES

bool cpu_has_popcnt() {
#if defined(__x86_64__) && defined(__GNUC__)
  __builtin_cpu_init();  // this may run in a static initializer, before the CPU was probed
  return __builtin_cpu_supports("popcnt");
#else
  return false;
#endif
}

const BitPasses kPortablePasses{portable_place_row, portable_triangulate, portable_row_crossings,
                                portable_number_row};
#if defined(__x86_64__) && defined(__GNUC__)
const BitPasses kPopcntPasses{popcnt_place_row, popcnt_triangulate, popcnt_row_crossings,
                              popcnt_number_row};
#endif

const BitPasses* chosen_passes() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (cpu_has_popcnt()) return &kPopcntPasses;
#endif
  return &kPortablePasses;
}
const BitPasses* current_passes = chosen_passes();

const BitPasses& bit_passes() { return *current_passes; }

// Area-weighted face normals for the flagged vertices, in triangle order (deterministic),
// then their offset along it.
void fall_back_to_face_normals(TriangleMesh& mesh, const std::vector<std::uint8_t>& flagged,
                               Real offset) {
  std::vector<Vec3> sum(mesh.vertices.size(), Vec3::Zero());
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Vec3 twice_area_normal = (mesh.vertices[static_cast<std::size_t>(tri[1])] - a)
                                       .cross(mesh.vertices[static_cast<std::size_t>(tri[2])] - a);
    for (const Index v : tri)
      if (flagged[static_cast<std::size_t>(v)])
        sum[static_cast<std::size_t>(v)] += twice_area_normal;
  }
  for (std::size_t v = 0; v < flagged.size(); ++v) {
    if (!flagged[v]) continue;
    const Real length = sum[v].norm();
    if (length > std::numeric_limits<Real>::min() && std::isfinite(length))
      mesh.normals[v] = sum[v] / length;
  }
  if (offset != 0)
    for (std::size_t v = 0; v < flagged.size(); ++v)
      if (flagged[v]) mesh.vertices[v] += offset * mesh.normals[v];
}

// What an extraction works in besides its planes and mesh, kept between updates.
struct Scratch {
  std::vector<Word> dilated, spare;  // dilate_changes
  std::vector<std::uint8_t> inside_changed;
  // Per row of cells: its triangles are the previous ones moved (and how many it has).
  std::vector<std::uint8_t> cell_reused;
  std::vector<CellRowShift> cell_shift;
  std::vector<std::size_t> cell_count;
  // Per layer of cells: the triangles of its rows triangulated again, in row order.
  std::vector<std::vector<std::array<Index, 3>>> layer_triangles;
};

// One extraction into `out` (and `planes`), reusing `previous` (its planes, mesh and
// flagged vertices) when given. The field has been validated and has at least 2 points per
// axis. Throws for a non-finite value.
MarchingCubesStatistics extract(const ScalarGrid& field, Real iso, Planes& planes,
                                const Planes* previous, const GridChanges* changes,
                                const TriangleMesh* previous_mesh,
                                const std::vector<std::uint8_t>* previous_flagged, Scratch& scratch,
                                const VertexOutput& out) {
  MarchingCubesStatistics stats;
  Extraction x(field, iso, planes);
  const bool incremental = previous != nullptr;
  stats.full = !incremental;
  bool finite;
  if (incremental) {
    finite = classify_changed_points(x, previous->inside, *changes, stats.rows_classified,
                                     scratch.inside_changed);
  } else {
    finite = classify_points(x);
    stats.rows_classified = x.rows();
  }
  if (!finite) throw_non_finite(field);

  const Index vertex_count = number_vertices(x);
  TriangleMesh& mesh = out.mesh;
  mesh.vertices.resize(static_cast<std::size_t>(vertex_count));
  mesh.normals.resize(static_cast<std::size_t>(vertex_count));
  out.flagged.resize(static_cast<std::size_t>(vertex_count));
  std::optional<Reuse> reuse;
  if (incremental) {
    dilate_changes(x, *changes, scratch.dilated, scratch.spare);
    reuse.emplace(Reuse{*previous, *previous_mesh, *previous_flagged, scratch.dilated,
                        scratch.inside_changed});
  }
  const Reuse* from = reuse ? &*reuse : nullptr;

  // Vertices by row and triangles by layer of cells in one parallel region: the
  // triangles need only the vertex ids, so no barrier between. A row of cells whose
  // triangles are the previous ones renumbered is not triangulated again but copied
  // below; the others go to one list per layer. Joined in layer order: the same mesh for
  // any number of threads.
  const Index rows = x.rows(), layers = x.nz - 1, cells_per_layer = x.ny - 1;
  const auto cell_rows = static_cast<std::size_t>(layers) * std::size_t(cells_per_layer);
  scratch.layer_triangles.resize(static_cast<std::size_t>(layers));
  scratch.cell_reused.resize(cell_rows);
  scratch.cell_shift.resize(cell_rows);
  scratch.cell_count.resize(cell_rows);
  const bool parallel = std::int64_t{rows} * x.nx >= parallel_point_threshold;
  int any_flagged = 0;
  Index computed = 0, triangulated = 0;
  const BitPasses& bits = bit_passes();
#pragma omp parallel if (parallel)
  {
#pragma omp for schedule(static) nowait reduction(max : any_flagged) reduction(+ : computed)
    for (Index r = 0; r < rows; ++r) {
      const RowResult row = bits.place_row(x, r, out, from);
      if (row.any_flagged) any_flagged = 1;
      computed += row.computed;
    }
#pragma omp for schedule(static) reduction(+ : triangulated)
    for (Index k = 0; k < layers; ++k) {
      const std::size_t first = std::size_t(k) * std::size_t(cells_per_layer);
      std::uint8_t* reused = scratch.cell_reused.data() + first;
      std::size_t* count = scratch.cell_count.data() + first;
      for (Index j = 0; j < cells_per_layer; ++j) {
        const std::size_t c = first + std::size_t(j);
        reused[j] = from != nullptr && from->cell_row_same(x, j, k, scratch.cell_shift[c]);
        if (reused[j]) count[j] = previous->cell_row_first[c + 1] - previous->cell_row_first[c];
        triangulated += !reused[j];
      }
      auto& layer = scratch.layer_triangles[static_cast<std::size_t>(k)];
      layer.clear();
      bits.triangulate(x, k, reused, layer, count);
    }
  }
  std::vector<std::size_t>& cell_first = planes.cell_row_first;
  cell_first.resize(cell_rows + 1);
  cell_first[0] = 0;
  for (std::size_t c = 0; c < cell_rows; ++c)
    cell_first[c + 1] = cell_first[c] + scratch.cell_count[c];
  mesh.triangles.resize(cell_first[cell_rows]);
#pragma omp parallel for schedule(static) if (parallel)
  for (Index k = 0; k < layers; ++k) {
    const auto& layer = scratch.layer_triangles[static_cast<std::size_t>(k)];
    auto next = layer.begin();
    for (Index j = 0; j < cells_per_layer; ++j) {
      const std::size_t c = std::size_t(k) * std::size_t(cells_per_layer) + std::size_t(j);
      const auto count = static_cast<std::ptrdiff_t>(scratch.cell_count[c]);
      const auto to = mesh.triangles.begin() + std::ptrdiff_t(cell_first[c]);
      if (!scratch.cell_reused[c]) {
        std::copy_n(next, count, to);
        next += count;
        continue;
      }
      const CellRowShift shift = scratch.cell_shift[c];
      const auto old =
          previous_mesh->triangles.begin() + std::ptrdiff_t(previous->cell_row_first[c]);
      std::transform(old, old + count, to, [shift](const std::array<Index, 3>& t) {
        return std::array<Index, 3>{shift(t[0]), shift(t[1]), shift(t[2])};
      });
    }
  }
  stats.vertices_computed = computed;
  stats.cell_rows_triangulated = triangulated;
  if (any_flagged != 0) fall_back_to_face_normals(mesh, out.flagged, out.offset);
  return stats;
}

// Room for a mesh this much larger than the last full extraction's before a buffer grows:
// a cut through the middle of a cube adds a third to its area.
constexpr std::size_t kMeshRoomNumerator = 3, kMeshRoomDenominator = 2;

void write_mesh_room(const TriangleMesh& like, TriangleMesh& mesh,
                     std::vector<std::uint8_t>& flagged) {
  const auto room = [](std::size_t n) { return n * kMeshRoomNumerator / kMeshRoomDenominator; };
  grow_written(mesh.vertices, room(like.vertices.size()), Vec3::Zero().eval());
  grow_written(mesh.normals, room(like.normals.size()), Vec3::Zero().eval());
  grow_written(mesh.triangles, room(like.triangles.size()), std::array<Index, 3>{});
  grow_written(flagged, room(like.vertices.size()), std::uint8_t{0});
}

// After a full extraction, the arrays the incremental updates that follow write: the other
// buffer's planes and mesh, the dilation's, and room to grow in both meshes, written now
// where they are too small (a full extraction every frame writes nothing more).
// Measured at 46^3 particles, resolution 128: the first incremental update wrote about
// 2,200 fresh pages, 18 ms of a 28 ms frame (written_capacity.hpp).
void write_spare_buffers(const Planes& used, Planes& spare, TriangleMesh& used_mesh,
                         std::vector<std::uint8_t>& used_flagged, TriangleMesh& spare_mesh,
                         std::vector<std::uint8_t>& spare_flagged, Scratch& scratch) {
  const std::size_t slots = used.inside.size();
  grow_written(spare.inside, slots, Word{0});
  for (int axis = 0; axis < 3; ++axis) {
    grow_written(spare.crossing[axis], slots, Word{0});
    grow_written(spare.vertex_base[axis], slots, Index{0});
  }
  grow_written(spare.row_base, used.row_base.size(), Index{0});
  grow_written(spare.cell_row_first, used.cell_row_first.size(), std::size_t{0});
  grow_written(scratch.dilated, slots, Word{0});
  grow_written(scratch.spare, slots, Word{0});
  write_mesh_room(used_mesh, used_mesh, used_flagged);
  write_mesh_room(used_mesh, spare_mesh, spare_flagged);
}

bool same_geometry(const GridGeometry& a, const GridGeometry& b) {
  return a.points == b.points && a.spacing == b.spacing && a.origin == b.origin;
}

}  // namespace

BitCount bit_count() {
#if defined(__x86_64__) && defined(__GNUC__)
  if (current_passes == &kPopcntPasses) return BitCount::Popcnt;
#endif
  return BitCount::Portable;
}

bool set_bit_count(BitCount kind) {
  if (kind == BitCount::Portable) {
    current_passes = &kPortablePasses;
    return true;
  }
#if defined(__x86_64__) && defined(__GNUC__)
  if (!cpu_has_popcnt()) return false;
  current_passes = &kPopcntPasses;
  return true;
#else
  return false;
#endif
}

TriangleMesh marching_cubes(const ScalarGrid& field, Real iso) {
  validate_input(field, iso);
  const Int3& points = field.geometry.points;
  TriangleMesh mesh;
  if (points[0] < 2 || points[1] < 2 || points[2] < 2) {
    for (const Real v : field.values)
      if (!std::isfinite(v)) throw_non_finite(field);
    return mesh;
  }
  Planes planes;
  std::vector<std::uint8_t> flagged;
  Scratch scratch;
  extract(field, iso, planes, nullptr, nullptr, nullptr, nullptr, scratch,
          VertexOutput{mesh, flagged, 0.0});
  return mesh;
}

struct MarchingCubes::Workspace {
  Real offset = 0;
  bool valid = false;  // planes[current], meshes[current] are the extraction of these:
  GridGeometry geometry;
  Real iso = 0;
  int current = 0;
  Planes planes[2];
  TriangleMesh meshes[2];
  std::vector<std::uint8_t> flagged[2];
  Scratch scratch;
  MarchingCubesStatistics last;
};

MarchingCubes::MarchingCubes(Real normal_offset) : work_(std::make_unique<Workspace>()) {
  if (!std::isfinite(normal_offset))
    throw std::invalid_argument("MarchingCubes: normal_offset is " + std::to_string(normal_offset) +
                                " (must be finite)");
  work_->offset = normal_offset;
}
MarchingCubes::~MarchingCubes() = default;
MarchingCubes::MarchingCubes(MarchingCubes&&) noexcept = default;
MarchingCubes& MarchingCubes::operator=(MarchingCubes&&) noexcept = default;

const TriangleMesh& MarchingCubes::mesh() const { return work_->meshes[work_->current]; }
const MarchingCubesStatistics& MarchingCubes::last_update() const { return work_->last; }

const TriangleMesh& MarchingCubes::update(const ScalarGrid& field, Real iso,
                                          const GridChanges& changes) {
  Workspace& w = *work_;
  validate_input(field, iso);
  const Int3& points = field.geometry.points;
  const int next = 1 - w.current;
  if (points[0] < 2 || points[1] < 2 || points[2] < 2) {
    for (const Real v : field.values)
      if (!std::isfinite(v)) {
        w.valid = false;
        throw_non_finite(field);
      }
    w.meshes[next] = TriangleMesh{};
    w.current = next;
    w.valid = false;
    w.last = MarchingCubesStatistics{};
    return w.meshes[w.current];
  }
  const Index words = (points[0] + word_bits - 1) / word_bits;
  const bool incremental =
      w.valid && !changes.all && same_geometry(w.geometry, field.geometry) && w.iso == iso &&
      changes.words_per_line == words &&
      changes.bits.size() == static_cast<std::size_t>(words * points[1] * points[2]);
  if (incremental && std::all_of(changes.bits.begin(), changes.bits.end(),
                                 [](GridChanges::Word bits) { return bits == 0; })) {
    // Not a point changed: the mesh is the last one.
    w.last = MarchingCubesStatistics{};
    w.last.full = false;
    return w.meshes[w.current];
  }
  const int previous = w.current;
  w.valid = false;  // until this extraction is complete
  w.last = extract(field, iso, w.planes[next], incremental ? &w.planes[previous] : nullptr,
                   &changes, &w.meshes[previous], &w.flagged[previous], w.scratch,
                   VertexOutput{w.meshes[next], w.flagged[next], w.offset});
  if (!incremental)
    write_spare_buffers(w.planes[next], w.planes[previous], w.meshes[next], w.flagged[next],
                        w.meshes[previous], w.flagged[previous], w.scratch);
  w.current = next;
  w.valid = true;
  w.geometry = field.geometry;
  w.iso = iso;
  return w.meshes[w.current];
}

}  // namespace sphcut
