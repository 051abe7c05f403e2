#include "sphcut/core/compiled_operator.hpp"

#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "sphcut/core/parallel.hpp"
#include "sphcut/core/written_capacity.hpp"

namespace sphcut {

void apply_reference(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
                     bool with_constant) {
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    Vec3 sum = with_constant ? op.constant[r] : Vec3::Zero();
    const Mat3* block = row_blocks(op, r);
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) sum += *block++ * w[op.columns[e]];
    out[op.rows[r]] = sum;
  }
}

namespace {

// Shared rows come in runs of consecutive particles (lattice lines along x). A run is
// applied stencil entry by stencil entry: one block times the run's values, so the block
// stays in registers and the rows' sums are independent dependency chains instead of one long
// dependency chain per row. A point-symmetric stencil is applied pair by pair (half the
// products; the sum's order differs from the row's own, docs/performance.md gives the
// bound); otherwise every row adds the same products in the same order as its own blocks.
// `finish(p, sum)` stores row p's result (and, fused, what the integrator does with it).
// Without a stencil (`shared` null) every row is its own.
constexpr Index kRun = 32;

// One run's sums, component by component (structure of arrays), so that the loop over the
// run's particles vectorises: each lane is one particle, doing that particle's operations
// in their scalar order. Written by hand rather than with Eigen's 3x3 product because
// Eigen vectorises within one product, not across the run. Each component is summed in the order
// Eigen's Mat3 * Vec3 uses (rows 0 and 1: (b0 x + b1 y) + b2 z, row 2: b0 x + (b1 y + b2 z),
// measured), so a shared row stays bit for bit its own blocks' sum. No FMA: the AVX2 variant is
// compiled without it, so both variants round every product and sum alike.
struct RunSums {
  double x[kRun], y[kRun], z[kRun];
};

// Where a run's values come from: interleaved (x y z of each particle in turn) or planes
// (every x, then every y, then every z; Vec3Planes). `load(j, x, y, z)` reads lane j's
// particle (p + j, p the particle the values are seen from); `shifted(o)` sees them from
// p + o. A plane's x, y and z of a run are
// contiguous, so the loop below loads them with plain vector loads instead of
// de-interleaving triples (docs/performance.md, "Structure of arrays for w").
struct Interleaved {
  const double* v;
  Interleaved shifted(std::ptrdiff_t o) const { return {v + 3 * o}; }
  void load(Index j, double& x, double& y, double& z) const {
    x = v[3 * j];
    y = v[3 * j + 1];
    z = v[3 * j + 2];
  }
};
struct Planar {
  const double* x;
  const double* y;
  const double* z;
  Planar shifted(std::ptrdiff_t o) const { return {x + o, y + o, z + o}; }
  void load(Index j, double& vx, double& vy, double& vz) const {
    vx = x[j];
    vy = y[j];
    vz = z[j];
  }
};

// The same with lane j at particle p + j * stride: a run of one class's rows along y
// (apply_rows). The loads are strided; the products are the same.
struct StridedInterleaved {
  const double* v;
  std::ptrdiff_t stride;
  StridedInterleaved shifted(std::ptrdiff_t o) const { return {v + 3 * o, stride}; }
  void load(Index j, double& x, double& y, double& z) const {
    const double* q = v + 3 * (j * stride);
    x = q[0];
    y = q[1];
    z = q[2];
  }
};
struct StridedPlanar {
  const double* x;
  const double* y;
  const double* z;
  std::ptrdiff_t stride;
  StridedPlanar shifted(std::ptrdiff_t o) const { return {x + o, y + o, z + o, stride}; }
  void load(Index j, double& vx, double& vy, double& vz) const {
    vx = x[j * stride];
    vy = y[j * stride];
    vz = z[j * stride];
  }
};

// sums += sum over entries s of B_s (w[p + o_s] (+ w[p - o_s] when Paired)), B_s column-major
// at blocks + 9 s, `w` the values seen from particle p.
template <bool Paired, class Values>
inline __attribute__((always_inline)) void accumulate_run(Values w, Index n,
                                                          const Index* __restrict offset,
                                                          const double* __restrict blocks,
                                                          Index entries, RunSums& __restrict s) {
  for (Index e = 0; e < entries; ++e) {
    const double* b = blocks + 9 * e;
    const double b00 = b[0], b10 = b[1], b20 = b[2], b01 = b[3], b11 = b[4], b21 = b[5], b02 = b[6],
                 b12 = b[7], b22 = b[8];
    const Values qa = w.shifted(offset[e]);
    // Formed only for pairs: a one-sided entry has no partner inside the array.
    const Values qb = Paired ? w.shifted(-static_cast<std::ptrdiff_t>(offset[e])) : qa;
    for (Index j = 0; j < n; ++j) {
      double x, y, z;
      qa.load(j, x, y, z);
      if constexpr (Paired) {
        double px, py, pz;
        qb.load(j, px, py, pz);
        x += px;
        y += py;
        z += pz;
      }
      s.x[j] += (b00 * x + b01 * y) + b02 * z;
      s.y[j] += (b10 * x + b11 * y) + b12 * z;
      s.z[j] += b20 * x + (b21 * y + b22 * z);
    }
  }
}

// Either kind of run, inlined into each instruction-set variant below.
template <class Values>
inline __attribute__((always_inline)) void accumulate_any(Values w, Index n, const Index* offset,
                                                          const double* blocks, Index entries,
                                                          bool paired, RunSums& s) {
  if (paired)
    accumulate_run<true>(w, n, offset, blocks, entries, s);
  else
    accumulate_run<false>(w, n, offset, blocks, entries, s);
}

// The same code three times: for the x86-64 baseline (SSE2, two lanes), AVX2 (four) and
// AVX-512 (eight), chosen once by what the CPU has. The build stays portable, and the result
// does not depend on which runs (lanes are particles; no FMA in any: -ffp-contract=off on
// this file, CMakeLists.txt).
#define SPHCUT_RUN_LAYOUT(attributes, name, Values)                                  \
  attributes void name(Values w, Index n, const Index* offset, const double* blocks, \
                       Index entries, bool paired, RunSums& s) {                     \
    accumulate_any(w, n, offset, blocks, entries, paired, s);                        \
  }
#define SPHCUT_RUN_VARIANT(attributes, name)                                    \
  SPHCUT_RUN_LAYOUT(attributes, name##_interleaved, Interleaved)                \
  SPHCUT_RUN_LAYOUT(attributes, name##_planar, Planar)                          \
  SPHCUT_RUN_LAYOUT(attributes, name##_strided_interleaved, StridedInterleaved) \
  SPHCUT_RUN_LAYOUT(attributes, name##_strided_planar, StridedPlanar)
// clang-format off
SPHCUT_RUN_VARIANT(, run_baseline)
#if defined(__x86_64__) && defined(__GNUC__)
SPHCUT_RUN_VARIANT(__attribute__((target("avx2"))), run_avx2)
SPHCUT_RUN_VARIANT(__attribute__((target("avx512f"))), run_avx512)
#endif
// clang-format on
#undef SPHCUT_RUN_VARIANT
#undef SPHCUT_RUN_LAYOUT

bool cpu_has_avx512() {
#if defined(__x86_64__) && defined(__GNUC__)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f");
#else
  return false;
#endif
}

bool cpu_has_avx2() {
#if defined(__x86_64__) && defined(__GNUC__)
  __builtin_cpu_init();  // this may run in a static initializer, before the CPU was probed
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

template <class Values>
using RunKernel = void (*)(Values, Index, const Index*, const double*, Index, bool, RunSums&);
struct RunKernels {
  RunKernel<Interleaved> interleaved;
  RunKernel<Planar> planar;
  RunKernel<StridedInterleaved> strided_interleaved;
  RunKernel<StridedPlanar> strided_planar;
  template <class Values>
  void operator()(Values w, Index n, const Index* offset, const double* blocks, Index entries,
                  bool paired, RunSums& s) const {
    if constexpr (std::is_same_v<Values, Interleaved>)
      interleaved(w, n, offset, blocks, entries, paired, s);
    else if constexpr (std::is_same_v<Values, Planar>)
      planar(w, n, offset, blocks, entries, paired, s);
    else if constexpr (std::is_same_v<Values, StridedInterleaved>)
      strided_interleaved(w, n, offset, blocks, entries, paired, s);
    else
      strided_planar(w, n, offset, blocks, entries, paired, s);
  }
};
#define SPHCUT_KERNELS(name)                                                             \
  RunKernels {                                                                           \
    name##_interleaved, name##_planar, name##_strided_interleaved, name##_strided_planar \
  }
RunKernels kernel_for(KernelIsa isa) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (isa == KernelIsa::Avx2) return SPHCUT_KERNELS(run_avx2);
  if (isa == KernelIsa::Avx512) return SPHCUT_KERNELS(run_avx512);
#endif
  (void)isa;
  return SPHCUT_KERNELS(run_baseline);
}
#undef SPHCUT_KERNELS
KernelIsa chosen_isa = cpu_has_avx512() ? KernelIsa::Avx512
                       : cpu_has_avx2() ? KernelIsa::Avx2
                                        : KernelIsa::Baseline;
RunKernels run_kernel = kernel_for(chosen_isa);

// The values of w seen from particle p, and particle i's own, for either layout.
Interleaved values_from(const Vec3* w, Index p) { return {w[p].data()}; }
Planar values_from(const Vec3Planes& w, Index p) { return {w.x + p, w.y + p, w.z + p}; }
StridedInterleaved strided_from(const Vec3* w, Index p, Index stride) {
  return {w[p].data(), stride};
}
StridedPlanar strided_from(const Vec3Planes& w, Index p, Index stride) {
  return {w.x + p, w.y + p, w.z + p, stride};
}
Vec3 value_at(const Vec3* w, Index i) { return w[i]; }
Vec3 value_at(const Vec3Planes& w, Index i) { return {w.x[i], w.y[i], w.z[i]}; }

// The stencil's run: every entry, or the pairs and then the centre. Unpaired in float
// mode, from its float-rounded blocks (as its rows' own float copies would be).
template <class Values>
void apply_stencil(const SharedStencil& st, bool float_mode, Values w, Index n, RunSums& s) {
  if (st.paired()) {
    run_kernel(w, n, st.pair_offset.data(), st.pair_block.data()->data(),
               static_cast<Index>(st.pair_offset.size()), true, s);
    if (st.centre >= 0)
      run_kernel(w, n, st.offset.data() + st.centre,
                 st.block[static_cast<std::size_t>(st.centre)].data(), 1, false, s);
  } else {
    const bool rounded = float_mode && st.block_float.size() == st.block.size();
    run_kernel(w, n, st.offset.data(), (rounded ? st.block_float : st.block).data()->data(),
               static_cast<Index>(st.offset.size()), false, s);
  }
}

// Class c's run (c as in class_of: class + 1): by its pairs and centre when paired, with
// double blocks in float mode too (shared_stencil.hpp), else every entry.
template <class Values>
void apply_class(const SharedStencil& st, const std::vector<Mat3>& class_block, Index c, Values w,
                 Index n, RunSums& s) {
  if (st.class_paired(c - 1)) {
    const Index b = st.class_pair_begin[c - 1];
    run_kernel(w, n, st.class_pair_offset.data() + b, st.class_pair_block[b].data(),
               st.class_pair_begin[c] - b, true, s);
    const Index centre = st.class_centre[c - 1];
    if (centre >= 0)
      run_kernel(w, n, st.class_offset.data() + centre, st.class_block[centre].data(), 1, false, s);
  } else {
    const Index b = st.class_begin[c - 1];
    run_kernel(w, n, st.class_offset.data() + b, class_block[b].data(), st.class_begin[c] - b,
               false, s);
  }
}

// Whether classed row r (`c` its class + 1, as in class_of; not shared) has a neighbour
// along x in its class, so that runs along x carry it; a row without one goes in a run
// along y.
bool class_continues_along_x(const CompiledOperator& op, const std::uint8_t* shared,
                             const std::uint16_t* class_of, Index r, Index c) {
  const Index p = op.rows[r];
  const auto same = [&](Index q) { return class_of[q] == c && !shared[q]; };
  return (r + 1 < op.row_count() && op.rows[r + 1] == p + 1 && same(r + 1)) ||
         (r > 0 && op.rows[r - 1] == p - 1 && same(r - 1));
}

// The row of particle p among rows [from, to) (sorted), or -1.
Index row_of_particle(const CompiledOperator& op, Index p, Index from, Index to) {
  const auto first = op.rows.begin() + from, last = op.rows.begin() + to;
  const auto it = std::lower_bound(first, last, p);
  return it != last && *it == p ? static_cast<Index>(it - op.rows.begin()) : -1;
}

template <class Source, class Finish>
void apply_rows(const CompiledOperator& op, const std::uint8_t* shared,
                const std::uint16_t* class_of, const FloatRows* rows_f, const Source& w,
                bool with_constant, Index begin, Index end, const Finish& finish) {
  const SharedStencil& stencil = op.stencil;
  const std::vector<Mat3>& class_block = rows_f ? stencil.class_block_float : stencil.class_block;
  RunSums sums;
  Index r = begin;
  while (r < end) {
    const Index p = op.rows[r];
    const bool own = !shared || !shared[r];
    const Index c = own && class_of ? class_of[r] : 0;
    if (own && c == 0) {
      Vec3 row = with_constant ? op.constant[r] : Vec3::Zero();
      if (rows_f) {
        const Index* column = op.columns.data() + op.offsets[r];
        const Eigen::Matrix3f* block = rows_f->block.data() + rows_f->begin[r];
        const Index entries = rows_f->begin[r + 1] - rows_f->begin[r];
        // Through a Mat3, so the product sums in Mat3 * Vec3's order (a cast expression
        // sums differently), the order the class kernel keeps: bit for bit the same.
        for (Index k = 0; k < entries; ++k) {
          const Mat3 b = block[k].cast<Real>();
          row += b * value_at(w, column[k]);
        }
      } else {
        const Mat3* block = row_blocks(op, r);
        for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
          row += *block++ * value_at(w, op.columns[e]);
      }
      finish(p, row);
      ++r;
      continue;
    }
    const Index stride = op.stencil.run_stride;
    if (own && stride > 0 && !class_continues_along_x(op, shared, class_of, r, c)) {
      // A run along y: rows of class c at particles p, p + stride, ... (a chain), none with a
      // neighbour along x in the class. The chain's first row in this range takes them all;
      // a row whose predecessor is in the chain and in the range was done with it. Each
      // lane does its own particle's operations, so a result does not depend on the runs.
      const auto in_chain = [&](Index q) {
        return q >= 0 && class_of[q] == c && !shared[q] &&
               !class_continues_along_x(op, shared, class_of, q, c);
      };
      if (in_chain(row_of_particle(op, p - stride, std::max(begin, r - stride), r))) {
        ++r;
        continue;
      }
      Index chain_row = r;
      while (chain_row >= 0) {
        Index run_rows[kRun];
        Index n = 0;
        while (chain_row >= 0 && n < kRun) {
          run_rows[n++] = chain_row;
          const Index next = row_of_particle(op, op.rows[chain_row] + stride, chain_row + 1,
                                             std::min(end, chain_row + stride + 1));
          chain_row = in_chain(next) ? next : -1;
        }
        for (Index j = 0; j < n; ++j) {
          const Vec3 k = with_constant ? op.constant[run_rows[j]] : Vec3::Zero();
          sums.x[j] = k.x();
          sums.y[j] = k.y();
          sums.z[j] = k.z();
        }
        const Index first = op.rows[run_rows[0]];
        apply_class(stencil, class_block, c, strided_from(w, first, stride), n, sums);
        for (Index j = 0; j < n; ++j)
          finish(op.rows[run_rows[j]], Vec3(sums.x[j], sums.y[j], sums.z[j]));
      }
      ++r;
      continue;
    }
    // A run: consecutive particles of the stencil, or of one class.
    Index n = 1;
    if (own) {
      while (n < kRun && r + n < end && class_of[r + n] == c && !shared[r + n] &&
             op.rows[r + n] == p + n)
        ++n;
    } else {
      while (n < kRun && r + n < end && shared[r + n] && op.rows[r + n] == p + n) ++n;
    }
    for (Index j = 0; j < n; ++j) {
      const Vec3 k = with_constant ? op.constant[r + j] : Vec3::Zero();
      sums.x[j] = k.x();
      sums.y[j] = k.y();
      sums.z[j] = k.z();
    }
    if (own)
      apply_class(stencil, class_block, c, values_from(w, p), n, sums);
    else
      apply_stencil(stencil, rows_f != nullptr, values_from(w, p), n, sums);
    for (Index j = 0; j < n; ++j) finish(p + j, Vec3(sums.x[j], sums.y[j], sums.z[j]));
    r += n;
  }
}

// Each thread takes one contiguous range of rows (rows are independent: no reduction), so
// the result does not depend on the number of threads.
template <class Source, class Finish>
void apply_parallel(const CompiledOperator& op, const FloatRows* rows_f, const Source& w,
                    bool with_constant, const Finish& finish) {
  const Index rows = op.row_count();
  const SharedStencil& stencil = op.stencil;
  const std::uint8_t* shared = stencil.describes(rows) ? stencil.shared.data() : nullptr;
  const std::uint16_t* class_of = stencil.classes_describe(rows) && stencil.classed_rows > 0
                                      ? stencil.class_of.data()
                                      : nullptr;
#pragma omp parallel if (rows > parallel_threshold)
  {
    const Index threads = omp_get_num_threads(), t = omp_get_thread_num();
    const Index begin = static_cast<Index>(static_cast<std::int64_t>(rows) * t / threads);
    const Index end = static_cast<Index>(static_cast<std::int64_t>(rows) * (t + 1) / threads);
    apply_rows(op, shared, class_of, rows_f, w, with_constant, begin, end, finish);
  }
}

}  // namespace

void apply(const CompiledOperator& op, const std::vector<Vec3>& w, std::vector<Vec3>& out,
           bool with_constant) {
  const SharedStencil& stencil = op.stencil;
  if (!stencil.describes(op.row_count()) ||
      (stencil.shared_rows == 0 && stencil.classed_rows == 0)) {
    apply_reference(op, w, out, with_constant);
    return;
  }
  Vec3* o = out.data();
  apply_parallel(op, nullptr, w.data(), with_constant,
                 [o](Index p, const Vec3& sum) { o[p] = sum; });
}

void apply(const CompiledOperator& op, const Vec3Planes& w, std::vector<Vec3>& out,
           bool with_constant) {
  Vec3* o = out.data();
  apply_parallel(op, nullptr, w, with_constant, [o](Index p, const Vec3& sum) { o[p] = sum; });
}

KernelIsa kernel_isa() { return chosen_isa; }

bool set_kernel_isa(KernelIsa isa) {
  if (isa == KernelIsa::Avx2 && !cpu_has_avx2()) return false;
  if (isa == KernelIsa::Avx512 && !cpu_has_avx512()) return false;
  chosen_isa = isa;
  run_kernel = kernel_for(isa);
  return true;
}

bool FloatRows::describes(const CompiledOperator& op) const {
  const Index rows = op.row_count();
  if (begin.size() != static_cast<std::size_t>(rows) + 1) return false;
  const SharedStencil& st = op.stencil;
  const bool stencil = st.describes(rows);
  const Index copied = static_cast<Index>(op.columns.size()) -
                       (stencil ? st.shared_rows * static_cast<Index>(st.offset.size()) : 0) -
                       (st.classes_describe(rows) ? st.class_entries : 0);
  return begin.back() == copied && block.size() == static_cast<std::size_t>(copied);
}

std::size_t FloatRows::memory_bytes() const {
  return block.capacity() * sizeof(Eigen::Matrix3f) + begin.capacity() * sizeof(Index);
}

FloatRows make_float_rows(const CompiledOperator& op) {
  const Index rows = op.row_count();
  const SharedStencil& st = op.stencil;
  const bool stencil = st.describes(rows);
  const bool classes = st.classes_describe(rows);
  FloatRows f;
  f.begin.resize(static_cast<std::size_t>(rows) + 1);
  f.begin[0] = 0;
  for (Index r = 0; r < rows; ++r) {
    const bool own = !(stencil && st.shared[r]) && !(classes && st.class_of[r] > 0);
    f.begin[r + 1] = f.begin[r] + (own ? op.offsets[r + 1] - op.offsets[r] : 0);
  }
  f.block.resize(static_cast<std::size_t>(f.begin[rows]));
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) {
    const Mat3* own = row_blocks(op, r);
    for (Index k = 0; k < f.begin[r + 1] - f.begin[r]; ++k)
      f.block[f.begin[r] + k] = own[k].cast<float>();
  }
  return f;
}

void apply_float(const CompiledOperator& op, const FloatRows& rows_f, const std::vector<Vec3>& w,
                 std::vector<Vec3>& out, bool with_constant) {
  Vec3* o = out.data();
  apply_parallel(op, &rows_f, w.data(), with_constant,
                 [o](Index p, const Vec3& sum) { o[p] = sum; });
}

void apply_beeman(const CompiledOperator& op, const Vec3Planes& w, std::vector<Vec3>& out,
                  const BeemanCorrector& c, const FloatRows* rows_f) {
  Vec3* o = out.data();
  const Vec3* a = c.acceleration;
  const Vec3* ap = c.previous_acceleration;
  Vec3* u = c.velocity;
  const Real dt12 = c.dt / 12.0;
  apply_parallel(op, rows_f, w, true, [=](Index p, const Vec3& sum) {
    o[p] = sum;
    // The expression of the unfused corrector, term for term (integrator.cpp).
    u[p] += dt12 * (5.0 * sum + 8.0 * a[p] - ap[p]);
  });
}

Eigen::MatrixXd dense_matrix(const CompiledOperator& op, Index particle_count) {
  const Index n = op.row_count();
  std::vector<Index> column_of(particle_count, -1);
  for (Index r = 0; r < n; ++r) column_of[op.rows[r]] = r;
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (Index r = 0; r < n; ++r) {
    const Mat3* block = row_blocks(op, r);
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e)
      k.block(3 * r, 3 * column_of[op.columns[e]], 3, 3) = *block++;
  }
  return k;
}

BlockArray entry_blocks(const CompiledOperator& op) {
  BlockArray blocks(op.columns.size());
  const Index rows = op.row_count();
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r)
    std::copy_n(row_blocks(op, r), op.offsets[r + 1] - op.offsets[r],
                blocks.begin() + op.offsets[r]);
  return blocks;
}

void expand_blocks(CompiledOperator& op) {
  if (op.block_start.empty()) return;
  op.blocks = entry_blocks(op);
  op.block_start = {};
}

void store_only_differing_blocks(CompiledOperator& op) {
  const Index rows = op.row_count();
  const SharedStencil& s = op.stencil;
  if (!s.describes(rows)) return;
  const bool classes = s.classes_describe(rows);
  const auto stencil_length = static_cast<Index>(s.offset.size());
  std::vector<Index> start(static_cast<std::size_t>(rows));
  Index stored = 0;
  for (Index r = 0; r < rows; ++r) {
    const Index length = op.offsets[r + 1] - op.offsets[r];
    const Index c = classes ? s.class_of[r] : 0;
    // Same length and the same pattern: the same columns (a cut's explicit zeros make a
    // classed row longer than its class, and then it keeps its own blocks).
    const bool in_stencil = (s.shared[r] && length == stencil_length) ||
                            (c > 0 && length == s.class_begin[c] - s.class_begin[c - 1]);
    start[r] = in_stencil ? CompiledOperator::kStoredInStencil : stored;
    if (!in_stencil) stored += length;
  }
  BlockArray blocks(static_cast<std::size_t>(stored));
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r)
    if (start[r] >= 0)
      std::copy_n(row_blocks(op, r), op.offsets[r + 1] - op.offsets[r], blocks.begin() + start[r]);
  op.blocks = std::move(blocks);
  op.block_start = std::move(start);
}

void reserve_cut_room(CompiledOperator& op) {
  // The classes cuts add (classes_for_new_rows): at 46^3 one pass of the frame benchmark
  // takes them from 60 to 112, and each growth of their arrays copied them to fresh pages
  // (280 of them in the blade's exit surface). Room for four times as many entries.
  SharedStencil& st = op.stencil;
  const auto class_room = [](std::size_t size, std::size_t least) {
    return std::max(4 * size, least);
  };
  const std::size_t entries = class_room(st.class_offset.size(), 4096);
  reserve_written(st.class_offset, entries, Index{0});
  reserve_written(st.class_block, entries, Mat3::Zero().eval());
  reserve_written(st.class_block_float, entries, Mat3::Zero().eval());
  const std::size_t pair_entries = class_room(st.class_pair_offset.size(), 1024);
  reserve_written(st.class_pair_offset, pair_entries, Index{0});
  reserve_written(st.class_pair_block, pair_entries, Mat3::Zero().eval());
  const std::size_t classes = class_room(st.class_begin.size(), 256);
  reserve_written(st.class_begin, classes, Index{0});
  reserve_written(st.class_pair_begin, classes, Index{0});
  reserve_written(st.class_centre, classes, Index{0});
  if (op.block_start.empty()) return;
  const std::size_t used = op.blocks.size();
  const std::size_t room = op.columns.size() / kCutRoomFraction;
  reserve_written(op.blocks, std::max(op.blocks.capacity(), used + room), Mat3::Zero().eval());
}

void drop_stencil(CompiledOperator& op) {
  expand_blocks(op);
  op.stencil = {};
}

void clear_keeping_capacity(CompiledOperator& op) {
  op.rows.clear();
  op.offsets.clear();
  op.columns.clear();
  op.blocks.clear();
  op.block_start.clear();
  op.constant.clear();
  op.stencil = {};
}

std::size_t CompiledOperator::memory_bytes() const {
  return rows.capacity() * sizeof(Index) + offsets.capacity() * sizeof(Index) +
         columns.capacity() * sizeof(Index) + blocks.capacity() * sizeof(Mat3) +
         block_start.capacity() * sizeof(Index) + constant.capacity() * sizeof(Vec3) +
         stencil.memory_bytes();
}

}  // namespace sphcut
