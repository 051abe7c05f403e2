#include "sphcut/core/compile.hpp"

#include <algorithm>

#include "sphcut/core/model.hpp"
#include "sphcut/core/variational_operator.hpp"

namespace sphcut {
namespace {

struct Entry {
  Index column;
  Mat3 block;
};

// Row a as (column, block) entries, merged and sorted by column; `constant` receives c_a.
void compile_row(const Model& model, Index a, std::vector<Entry>& entries, Vec3& constant) {
  const PairTable& pairs = model.pairs;
  const Real inverse_density = 1.0 / model.spec.material.density;
  entries.clear();
  constant = model.spec.gravity;
  Mat3 diagonal = Mat3::Zero();
  for (Index e = pairs.offsets[a]; e < pairs.offsets[a + 1]; ++e) {
    const Mat3 b = pairs.block[e] * inverse_density;
    diagonal -= b;
    const Index rule = pairs.rule[e];
    if (rule < 0) {
      entries.push_back({pairs.neighbor[e], b});
      continue;
    }
    for (Index t = model.rules.begin(rule); t < model.rules.end(rule); ++t) {
      const SourceTerm& term = model.rules.term(t);
      entries.push_back({term.particle, b * term.coefficient});
    }
    constant += b * model.rules.constant(rule);
  }
  entries.push_back({a, diagonal});
  std::stable_sort(entries.begin(), entries.end(),
                   [](const Entry& x, const Entry& y) { return x.column < y.column; });
  std::size_t out = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (out > 0 && entries[out - 1].column == entries[i].column)
      entries[out - 1].block += entries[i].block;
    else
      entries[out++] = entries[i];
  }
  entries.resize(out);
}

}  // namespace

CompiledOperator compile_operator(const Model& model) {
  if (model.spec.operator_kind == OperatorKind::Variational)
    return compile_variational_operator(model);
  CompiledOperator op;
  op.offsets.push_back(0);
  std::vector<Entry> entries;
  Vec3 constant;
  for (Index a = 0; a < model.particle_count(); ++a) {
    if (model.kind[a] != ParticleKind::Material) continue;
    compile_row(model, a, entries, constant);
    op.rows.push_back(a);
    for (const Entry& e : entries) {
      op.columns.push_back(e.column);
      op.blocks.push_back(e.block);
    }
    op.offsets.push_back(static_cast<Index>(op.columns.size()));
    op.constant.push_back(constant);
  }
  return op;
}

}  // namespace sphcut
