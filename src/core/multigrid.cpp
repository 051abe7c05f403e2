#include "sphcut/core/multigrid.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "sphcut/core/body.hpp"
#include "sphcut/core/compiled_operator.hpp"
#include "sphcut/core/parallel.hpp"

namespace sphcut {
namespace {

// Rows per partial sum of a dot product: fixed, so the sum does not depend on the threads.
constexpr Index chunk_rows = 1024;

template <class F>
Real reduce(Index rows, F f) {
  const Index chunks = (rows + chunk_rows - 1) / chunk_rows;
  std::vector<Real> partial(static_cast<std::size_t>(chunks), 0);
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index c = 0; c < chunks; ++c) {
    Real sum = 0;
    const Index end = std::min(rows, (c + 1) * chunk_rows);
    for (Index r = c * chunk_rows; r < end; ++r) sum += f(r);
    partial[static_cast<std::size_t>(c)] = sum;
  }
  Real total = 0;
  for (Real p : partial) total += p;
  return total;
}

template <class F>
void for_rows(Index rows, F f) {
#pragma omp parallel for schedule(static) if (rows > parallel_threshold)
  for (Index r = 0; r < rows; ++r) f(r);
}

// out = a x
void multiply(const BlockMatrix& a, const std::vector<Vec3>& x, std::vector<Vec3>& out) {
  for_rows(a.rows(), [&](Index r) {
    Vec3 sum = Vec3::Zero();
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) sum += a.blocks[e] * x[a.columns[e]];
    out[r] = sum;
  });
}

// out = b - a x
void residual(const BlockMatrix& a, const std::vector<Vec3>& x, const std::vector<Vec3>& b,
              std::vector<Vec3>& out) {
  for_rows(a.rows(), [&](Index r) {
    Vec3 sum = b[r];
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) sum -= a.blocks[e] * x[a.columns[e]];
    out[r] = sum;
  });
}

// The product a b, row by row (each row on one thread, its sums in a's then b's entry order).
BlockMatrix product(const BlockMatrix& a, const BlockMatrix& b) {
  const Index rows = a.rows();
  std::vector<std::vector<Index>> cols(static_cast<std::size_t>(rows));
  std::vector<std::vector<Mat3>> vals(static_cast<std::size_t>(rows));
#pragma omp parallel if (rows > parallel_threshold)
  {
    std::vector<Index> where(static_cast<std::size_t>(b.columns_count), -1);
#pragma omp for schedule(static)
    for (Index r = 0; r < rows; ++r) {
      std::vector<Index>& c = cols[static_cast<std::size_t>(r)];
      std::vector<Mat3>& v = vals[static_cast<std::size_t>(r)];
      for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) {
        const Index k = a.columns[e];
        for (Index f = b.offsets[k]; f < b.offsets[k + 1]; ++f) {
          const Index j = b.columns[f];
          Index& slot = where[static_cast<std::size_t>(j)];
          if (slot < 0) {
            slot = static_cast<Index>(c.size());
            c.push_back(j);
            v.push_back(Mat3::Zero());
          }
          v[static_cast<std::size_t>(slot)] += a.blocks[e] * b.blocks[f];
        }
      }
      // Sorted columns: a permutation of the accumulated blocks (the sums are unchanged).
      std::vector<Index> order(c.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<Index>(i);
      std::sort(order.begin(), order.end(), [&](Index x, Index y) { return c[x] < c[y]; });
      std::vector<Index> sc(c.size());
      std::vector<Mat3> sv(c.size());
      for (std::size_t i = 0; i < order.size(); ++i) {
        sc[i] = c[static_cast<std::size_t>(order[i])];
        sv[i] = v[static_cast<std::size_t>(order[i])];
        where[static_cast<std::size_t>(sc[i])] = -1;
      }
      c.swap(sc);
      v.swap(sv);
    }
  }
  BlockMatrix out;
  out.columns_count = b.columns_count;
  out.offsets.assign(static_cast<std::size_t>(rows) + 1, 0);
  for (Index r = 0; r < rows; ++r)
    out.offsets[r + 1] = out.offsets[r] + static_cast<Index>(cols[r].size());
  out.columns.resize(static_cast<std::size_t>(out.offsets[rows]));
  out.blocks.resize(out.columns.size());
  for_rows(rows, [&](Index r) {
    std::copy(cols[r].begin(), cols[r].end(), out.columns.begin() + out.offsets[r]);
    std::copy(vals[r].begin(), vals[r].end(), out.blocks.begin() + out.offsets[r]);
  });
  return out;
}

BlockMatrix transpose(const BlockMatrix& a) {
  BlockMatrix t;
  t.columns_count = a.rows();
  t.offsets.assign(static_cast<std::size_t>(a.columns_count) + 1, 0);
  for (Index c : a.columns) ++t.offsets[c + 1];
  for (Index r = 0; r < a.columns_count; ++r) t.offsets[r + 1] += t.offsets[r];
  t.columns.resize(a.columns.size());
  t.blocks.resize(a.columns.size());
  std::vector<Index> next(t.offsets.begin(), t.offsets.end() - 1);
  for (Index r = 0; r < a.rows(); ++r)
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) {
      const Index k = next[static_cast<std::size_t>(a.columns[e])]++;
      t.columns[k] = r;
      t.blocks[k] = a.blocks[e].transpose();
    }
  return t;
}

Real norm(const Mat3& m) { return m.norm(); }

// Inverse diagonal blocks (symmetrised); false if one is not positive definite.
bool inverse_diagonal(const BlockMatrix& a, std::vector<Mat3>& inverse) {
  inverse.assign(static_cast<std::size_t>(a.rows()), Mat3::Identity());
  bool ok = true;
  for (Index r = 0; r < a.rows(); ++r) {
    Mat3 d = Mat3::Zero();
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      if (a.columns[e] == r) d = a.blocks[e];
    d = 0.5 * (d + d.transpose()).eval();
    Eigen::LLT<Mat3> llt(d);
    if (llt.info() != Eigen::Success) {
      ok = false;
      continue;
    }
    inverse[static_cast<std::size_t>(r)] = d.inverse();
  }
  return ok;
}

// Deterministic start vector of the power iteration.
Vec3 start_value(Index r) {
  std::uint64_t s = static_cast<std::uint64_t>(r) * 0x9E3779B97F4A7C15ull + 12345;
  auto next = [&s] {
    s ^= s >> 33;
    s *= 0xff51afd7ed558ccdull;
    s ^= s >> 33;
    return static_cast<Real>(s >> 11) / static_cast<Real>(1ull << 53) - 0.5;
  };
  return Vec3(next(), next(), next());
}

// An upper estimate of the largest eigenvalue of D^-1 a (a symmetric positive definite:
// the eigenvalues are those of D^-1/2 a D^-1/2, real and positive): the Rayleigh quotient
// v.a v / v.D v after power iterations, with a margin, and never above the block
// Gershgorin bound (an upper bound of the spectral radius).
Real largest_eigenvalue(const BlockMatrix& a, const std::vector<Mat3>& inverse) {
  const Index n = a.rows();
  Real gershgorin = 0;
  for (Index r = 0; r < n; ++r) {
    Real sum = 0;
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      sum += (inverse[static_cast<std::size_t>(r)] * a.blocks[e])
                 .cwiseAbs()
                 .rowwise()
                 .sum()
                 .maxCoeff();
    gershgorin = std::max(gershgorin, sum);
  }
  std::vector<Vec3> v(static_cast<std::size_t>(n)), av(v.size());
  for_rows(n, [&](Index r) { v[r] = start_value(r); });
  Real rayleigh = 0;
  for (int it = 0; it < 15; ++it) {
    multiply(a, v, av);
    const Real vav = reduce(n, [&](Index r) { return v[r].dot(av[r]); });
    // v.D v = v.(D^-1)^-1 v: computed with the diagonal blocks themselves.
    const Real vdv = reduce(n, [&](Index r) {
      Mat3 d = Mat3::Zero();
      for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
        if (a.columns[e] == r) d = a.blocks[e];
      return v[r].dot(d * v[r]);
    });
    rayleigh = vdv > 0 ? vav / vdv : 0;
    for_rows(n, [&](Index r) { av[r] = inverse[static_cast<std::size_t>(r)] * av[r]; });
    const Real scale = std::sqrt(reduce(n, [&](Index r) { return av[r].squaredNorm(); }));
    if (!(scale > 0)) break;
    for_rows(n, [&](Index r) { v[r] = av[r] / scale; });
  }
  return std::min(1.1 * rayleigh, gershgorin);
}

// Greedy aggregation on the strong couplings, in row order (Vanek, Mandel & Brezina 1996):
// 1. a row whose strong neighbours are all free starts an aggregate with them;
// 2. a row left over joins the aggregate of its most strongly coupled aggregated neighbour;
// 3. rows still left form aggregates with their free strong neighbours.
std::vector<Index> aggregate(const BlockMatrix& a, const std::vector<std::uint8_t>& strong,
                             Index& count) {
  const Index n = a.rows();
  std::vector<Index> agg(static_cast<std::size_t>(n), -1);
  count = 0;
  for (Index r = 0; r < n; ++r) {
    bool free = true;
    for (Index e = a.offsets[r]; e < a.offsets[r + 1] && free; ++e)
      if (strong[e] && agg[a.columns[e]] >= 0) free = false;
    if (!free || agg[r] >= 0) continue;
    agg[r] = count;
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      if (strong[e]) agg[a.columns[e]] = count;
    ++count;
  }
  const std::vector<Index> first = agg;
  for (Index r = 0; r < n; ++r) {
    if (agg[r] >= 0) continue;
    Real best = -1;
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) {
      const Index c = a.columns[e];
      if (c != r && strong[e] && first[c] >= 0 && norm(a.blocks[e]) > best) {
        best = norm(a.blocks[e]);
        agg[r] = first[c];
      }
    }
  }
  for (Index r = 0; r < n; ++r) {
    if (agg[r] >= 0) continue;
    agg[r] = count;
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      if (strong[e] && agg[a.columns[e]] < 0) agg[a.columns[e]] = count;
    ++count;
  }
  return agg;
}

// Where a row sits on the lattice: its parity class (which of the 8 interleaved
// sub-lattices of spacing 2h) and its cell on that sub-lattice, halved at every level.
struct Site {
  int parity = 0;
  Int3 cell{0, 0, 0};
};

// Geometric aggregation: the rows of one parity class in one 2x2x2 block of its cells. The
// SPH gradient is odd, so the checkerboard patterns (-1)^i, (-1)^j, ... (each sub-lattice
// constant) have no gradient in the bulk: modulated by a smooth envelope they are
// low-energy modes of K that a smoother cannot reduce and that aggregates mixing the
// parities cannot represent (block Jacobi's iteration growth, measured, without this).
// Aggregates numbered in row order of their first row: deterministic.
std::vector<Index> aggregate_sites(const std::vector<Site>& sites, Index& count,
                                   std::vector<Site>& coarse) {
  std::vector<Index> agg(sites.size(), -1);
  std::unordered_map<std::uint64_t, Index> id;
  id.reserve(sites.size() / 4 + 1);
  coarse.clear();
  for (std::size_t r = 0; r < sites.size(); ++r) {
    const Site& s = sites[r];
    const Int3 c{s.cell[0] >> 1, s.cell[1] >> 1, s.cell[2] >> 1};
    const std::uint64_t key = (static_cast<std::uint64_t>(s.parity) << 60) |
                              (static_cast<std::uint64_t>(c[0] & 0xFFFFF) << 40) |
                              (static_cast<std::uint64_t>(c[1] & 0xFFFFF) << 20) |
                              static_cast<std::uint64_t>(c[2] & 0xFFFFF);
    const auto [it, inserted] = id.emplace(key, static_cast<Index>(coarse.size()));
    if (inserted) coarse.push_back({s.parity, c});
    agg[r] = it->second;
  }
  count = static_cast<Index>(coarse.size());
  return agg;
}

// Builds the prolongation of level `fine` (its a, inverse diagonal and lambda set) and
// returns the number of coarse rows; with `sites` (null: algebraic aggregation) by the
// lattice, replacing them by the coarse level's.
Index coarsen(MultigridLevel& fine, const MultigridSettings& settings, std::vector<Site>* sites) {
  const BlockMatrix& a = fine.a;
  const Index n = a.rows();
  // Strong couplings: |A_ij| >= strength * max_k |A_ik| over the off-diagonal k, in either
  // row (so that the graph is symmetric).
  std::vector<Real> row_max(static_cast<std::size_t>(n), 0);
  for_rows(n, [&](Index r) {
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
      if (a.columns[e] != r) row_max[r] = std::max(row_max[r], norm(a.blocks[e]));
  });
  std::vector<std::uint8_t> strong(static_cast<std::size_t>(a.entries()), 0);
  for_rows(n, [&](Index r) {
    for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) {
      const Index c = a.columns[e];
      const Real v = norm(a.blocks[e]);
      strong[e] = c != r && v > 0 &&
                  (v >= settings.strength * row_max[r] || v >= settings.strength * row_max[c]);
    }
  });
  Index count = 0;
  std::vector<Index> agg;
  if (sites != nullptr) {
    std::vector<Site> coarse;
    agg = aggregate_sites(*sites, count, coarse);
    sites->swap(coarse);
  } else {
    agg = aggregate(a, strong, count);
  }
  // Tentative prolongation: the translations, one identity block per row.
  BlockMatrix tentative;
  tentative.columns_count = count;
  tentative.offsets.resize(static_cast<std::size_t>(n) + 1);
  tentative.columns.resize(static_cast<std::size_t>(n));
  tentative.blocks.assign(static_cast<std::size_t>(n), Mat3::Identity());
  for (Index r = 0; r < n; ++r) {
    tentative.offsets[r + 1] = r + 1;
    tentative.columns[r] = agg[r];
  }
  if (!settings.smooth_prolongation) {
    fine.prolongation = std::move(tentative);
  } else {
    // P = (I - omega D^-1 A_f) P_tent, A_f the strong part of A with the weak blocks added
    // to the diagonal (so that A_f keeps A's action on translations), omega = 4/3 / lambda.
    BlockMatrix s;
    s.columns_count = n;
    s.offsets.assign(static_cast<std::size_t>(n) + 1, 0);
    for (Index r = 0; r < n; ++r) {
      Index k = 0;
      for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
        if (strong[e] || a.columns[e] == r) ++k;
      s.offsets[r + 1] = s.offsets[r] + k;
    }
    s.columns.resize(static_cast<std::size_t>(s.offsets[n]));
    s.blocks.resize(s.columns.size());
    for_rows(n, [&](Index r) {
      Mat3 lumped = Mat3::Zero();
      for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e)
        if (!strong[e] && a.columns[e] != r) lumped += a.blocks[e];
      Index k = s.offsets[r];
      for (Index e = a.offsets[r]; e < a.offsets[r + 1]; ++e) {
        if (!strong[e] && a.columns[e] != r) continue;
        s.columns[k] = a.columns[e];
        s.blocks[k] = a.blocks[e] + (a.columns[e] == r ? lumped : Mat3::Zero());
        ++k;
      }
    });
    std::vector<Mat3> inverse;
    inverse_diagonal(s, inverse);
    const Real omega = (4.0 / 3.0) / largest_eigenvalue(s, inverse);
    for_rows(n, [&](Index r) {
      for (Index e = s.offsets[r]; e < s.offsets[r + 1]; ++e) {
        s.blocks[e] = -omega * inverse[static_cast<std::size_t>(r)] * s.blocks[e];
        if (s.columns[e] == r) s.blocks[e] += Mat3::Identity();
      }
    });
    fine.prolongation = product(s, tentative);
  }
  fine.restriction = transpose(fine.prolongation);
  return count;
}

// x += Chebyshev smoothing of a x = b (degree steps on D^-1 a over [lambda/10, lambda]).
// `zero`: x is zero on entry (the residual is b, no product needed).
void smooth(const MultigridLevel& level, int degree, std::vector<Vec3>& x,
            const std::vector<Vec3>& b, std::vector<Vec3>& r, std::vector<Vec3>& d,
            bool zero = false) {
  const Real upper = level.lambda_max, lower = upper / 10;
  const Real theta = 0.5 * (upper + lower), delta = 0.5 * (upper - lower);
  const Real sigma = theta / delta;
  Real rho = 1 / sigma;
  const Index n = level.a.rows();
  const std::vector<Mat3>& inv = level.inverse_diagonal;
  if (zero)
    for_rows(n, [&](Index i) { x[i].setZero(); });
  else
    residual(level.a, x, b, r);
  const std::vector<Vec3>& r0 = zero ? b : r;
  for_rows(n, [&](Index i) { d[i] = (inv[static_cast<std::size_t>(i)] * r0[i]) / theta; });
  for (int k = 0; k < degree; ++k) {
    for_rows(n, [&](Index i) { x[i] += d[i]; });
    if (k + 1 == degree) break;
    residual(level.a, x, b, r);
    const Real rho_next = 1 / (2 * sigma - rho);
    for_rows(n, [&](Index i) {
      d[i] = rho_next * rho * d[i] +
             (2 * rho_next / delta) * (inv[static_cast<std::size_t>(i)] * r[i]);
    });
    rho = rho_next;
  }
}

void cycle(const MultigridHierarchy& h, MultigridScratch& s, std::size_t l, int degree) {
  const MultigridLevel& level = h.levels[l];
  std::vector<Vec3>& x = s.x[l];
  const std::vector<Vec3>& b = s.b[l];
  const Index n = level.a.rows();
  if (l + 1 == h.levels.size()) {
    if (h.coarsest_direct) {
      // Forward and back substitution with the dense factor L (row-major lower).
      const Index m = h.coarsest_size;
      std::vector<Real> y(static_cast<std::size_t>(m));
      for (Index i = 0; i < m; ++i) {
        Real v = b[i / 3](i % 3);
        for (Index j = 0; j < i; ++j) v -= h.coarsest_factor[i * m + j] * y[j];
        y[i] = v / h.coarsest_factor[i * m + i];
      }
      for (Index i = m - 1; i >= 0; --i) {
        Real v = y[i];
        for (Index j = i + 1; j < m; ++j) v -= h.coarsest_factor[j * m + i] * x[j / 3](j % 3);
        x[i / 3](i % 3) = v / h.coarsest_factor[i * m + i];
      }
    } else {
      smooth(level, 4 * degree, x, b, s.r[l], s.d[l], true);
    }
    return;
  }
  smooth(level, degree, x, b, s.r[l], s.d[l], true);
  residual(level.a, x, b, s.r[l]);
  multiply(level.restriction, s.r[l], s.b[l + 1]);
  cycle(h, s, l + 1, degree);
  multiply(level.prolongation, s.x[l + 1], s.d[l]);
  for_rows(n, [&](Index i) { x[i] += s.d[l][i]; });
  smooth(level, degree, x, b, s.r[l], s.d[l]);
}

}  // namespace

std::shared_ptr<const MultigridHierarchy> build_multigrid(const CompiledOperator& op,
                                                          Index particle_count, Real beta,
                                                          const std::vector<std::uint8_t>& fixed,
                                                          const Lattice* lattice,
                                                          const MultigridSettings& settings) {
  auto h = std::make_shared<MultigridHierarchy>();
  h->beta = beta;
  h->smoothing_degree = settings.smoothing_degree;
  h->slot.assign(static_cast<std::size_t>(particle_count), -1);
  const auto is_fixed = [&](Index i) {
    return !fixed.empty() && fixed[static_cast<std::size_t>(i)] != 0;
  };
  std::vector<Index> row_of;  // fine unknown -> operator row
  for (Index r = 0; r < op.row_count(); ++r)
    if (!is_fixed(op.rows[r])) {
      h->slot[static_cast<std::size_t>(op.rows[r])] = static_cast<Index>(h->particle.size());
      h->particle.push_back(op.rows[r]);
      row_of.push_back(r);
    }
  const Index n = static_cast<Index>(h->particle.size());
  // The finest matrix: I - beta K over the free rows and columns, columns sorted.
  MultigridLevel finest;
  BlockMatrix& a = finest.a;
  a.columns_count = n;
  a.offsets.assign(static_cast<std::size_t>(n) + 1, 0);
  // A cut's explicit zeros (compile.hpp) are no couplings: left out, the hierarchy is a
  // fresh compile's (a resumed run's), to the bit.
  const auto slot_of = [&](Index r, Index e) -> Index {
    const Index col = op.columns[e];
    if (col < 0 || col >= particle_count) return -1;
    if (col != op.rows[r] && is_explicit_zero(entry_block(op, r, e))) return -1;
    return h->slot[static_cast<std::size_t>(col)];
  };
  for (Index i = 0; i < n; ++i) {
    const Index r = row_of[static_cast<std::size_t>(i)];
    Index k = 0;
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) k += slot_of(r, e) >= 0;
    a.offsets[i + 1] = a.offsets[i] + k;
  }
  a.columns.resize(static_cast<std::size_t>(a.offsets[n]));
  a.blocks.resize(a.columns.size());
  bool has_diagonal = true;
  for (Index i = 0; i < n; ++i) {
    const Index r = row_of[static_cast<std::size_t>(i)];
    std::vector<std::pair<Index, Mat3>> row;
    bool diagonal = false;
    for (Index e = op.offsets[r]; e < op.offsets[r + 1]; ++e) {
      const Index j = slot_of(r, e);
      if (j < 0) continue;
      Mat3 block = -beta * entry_block(op, r, e);
      if (j == i) {
        block += Mat3::Identity();
        diagonal = true;
      }
      row.emplace_back(j, block);
    }
    has_diagonal = has_diagonal && diagonal;
    std::sort(row.begin(), row.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (std::size_t k = 0; k < row.size(); ++k) {
      a.columns[a.offsets[i] + static_cast<Index>(k)] = row[k].first;
      a.blocks[a.offsets[i] + static_cast<Index>(k)] = row[k].second;
    }
  }
  if (!has_diagonal) return nullptr;  // a row without its own block: not this operator
  h->levels.push_back(std::move(finest));
  std::vector<Site> sites;
  if (lattice != nullptr) {
    sites.resize(static_cast<std::size_t>(n));
    for (Index i = 0; i < n; ++i) {
      const Int3 c = lattice->coord_of(h->particle[static_cast<std::size_t>(i)]);
      Site& s = sites[static_cast<std::size_t>(i)];
      for (int d = 0; d < 3; ++d) {
        const Index v = std::max<Index>(0, c[d]);  // material rows: 0 <= c < counts
        s.parity |= (v & 1) << d;
        s.cell[d] = v >> 1;
      }
    }
  }
  const Real finest_entries = static_cast<Real>(std::max<Index>(1, h->levels[0].a.entries()));
  Real entries = 0;
  for (;;) {
    MultigridLevel& level = h->levels.back();
    if (!inverse_diagonal(level.a, level.inverse_diagonal)) return nullptr;
    level.lambda_max = largest_eigenvalue(level.a, level.inverse_diagonal);
    entries += static_cast<Real>(level.a.entries());
    const Index rows = level.a.rows();
    if (rows <= settings.coarsest_rows) {
      h->coarsest_direct = true;
      break;
    }
    const Index coarse = coarsen(level, settings, lattice != nullptr ? &sites : nullptr);
    if (coarse * 10 > rows * 9) {  // stalled: less than 10 % fewer rows
      level.prolongation = {};
      level.restriction = {};
      h->coarsest_direct = false;
      break;
    }
    MultigridLevel next;
    next.a = product(level.restriction, product(level.a, level.prolongation));
    h->levels.push_back(std::move(next));
  }
  h->complexity = entries / finest_entries;
  if (h->coarsest_direct) {
    const BlockMatrix& c = h->levels.back().a;
    const Index m = 3 * c.rows();
    h->coarsest_size = m;
    std::vector<Real>& l = h->coarsest_factor;
    l.assign(static_cast<std::size_t>(m) * static_cast<std::size_t>(m), 0);
    for (Index r = 0; r < c.rows(); ++r)
      for (Index e = c.offsets[r]; e < c.offsets[r + 1]; ++e)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            l[static_cast<std::size_t>(3 * r + i) * m + 3 * c.columns[e] + j] = c.blocks[e](i, j);
    // In-place Cholesky of the symmetric matrix (its lower triangle), row-major.
    for (Index j = 0; j < m; ++j) {
      Real d = l[static_cast<std::size_t>(j) * m + j];
      for (Index k = 0; k < j; ++k) d -= l[j * m + k] * l[j * m + k];
      if (!(d > 0)) return nullptr;
      d = std::sqrt(d);
      l[j * m + j] = d;
      for (Index i = j + 1; i < m; ++i) {
        Real v = 0.5 * (l[i * m + j] + l[j * m + i]);
        for (Index k = 0; k < j; ++k) v -= l[i * m + k] * l[j * m + k];
        l[i * m + j] = v / d;
      }
    }
  }
  return h;
}

void apply_multigrid(const MultigridHierarchy& h, MultigridScratch& s, const std::vector<Vec3>& in,
                     std::vector<Vec3>& out) {
  const std::size_t levels = h.levels.size();
  if (s.x.size() != levels) {
    s.x.assign(levels, {});
    s.b.assign(levels, {});
    s.r.assign(levels, {});
    s.d.assign(levels, {});
  }
  for (std::size_t l = 0; l < levels; ++l) {
    const std::size_t n = static_cast<std::size_t>(h.levels[l].a.rows());
    for (auto* v : {&s.x[l], &s.b[l], &s.r[l], &s.d[l]})
      if (v->size() != n) v->assign(n, Vec3::Zero());
  }
  std::copy(in.begin(), in.begin() + static_cast<std::ptrdiff_t>(s.b[0].size()), s.b[0].begin());
  cycle(h, s, 0, h.smoothing_degree);
  std::copy(s.x[0].begin(), s.x[0].end(), out.begin());
}

}  // namespace sphcut
