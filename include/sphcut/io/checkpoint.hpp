#pragma once
// Checkpoints: everything a run needs to continue bit-identically, in one versioned,
// checksummed binary file (docs/reliability.md, "Checkpoints and blow-ups").
//
//   "SPHCUTCK"   8 bytes magic
//   version      u32 (checkpoint_format_version)
//   length       u64, bytes of the payload
//   payload      tagged sections: scene text, run, state, probes, frames, model edits,
//                cutting, instruments, clamp CSV
//   checksum     u64, FNV-1a-64 of the payload
//
// Integers and doubles are stored little-endian, doubles bit for bit (memcpy), so a
// restored state is the identical state. A scene with "cutting" also stores what the cuts
// changed in the model and where the scalpel is, so that its run resumes bit-identically
// too.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sphcut/core/source_rule.hpp"
#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/cutting_session.hpp"
#include "sphcut/instruments/penetrating_scalpel.hpp"

namespace sphcut {

struct Model;
struct CompiledOperator;

// 2: model edits and cutting stored (version 1 had neither and refused cut scenes).
// 3: the scene's directory stored after its text (mesh paths of a resumed run).
// 4: the instruments' contacts, instruments.csv and clamps.csv stored.
constexpr std::uint32_t checkpoint_format_version = 4;

// A frame of the .pvd index: its time and file name (relative to the output directory).
struct CheckpointFrame {
  double time = 0;
  std::string file;
  bool operator==(const CheckpointFrame&) const = default;
};

// What the edits of model_edit.hpp (cuts) changed in a Model built from its scene: the
// arrays they rewrite, as they are now, and the source rules they appended. A resumed run
// rebuilds the model from the scene, overwrites these arrays, appends the rules and
// compiles the whole operator (equal to the edits' row recompiles to the bit, but for the
// explicit zeros a cut's splice leaves: compile.hpp), whose
// checksum must then be `operator_checksum`: a checkpoint that does not fit its scene,
// or this sphcut, is refused instead of continuing another model.
struct ModelEdits {
  std::vector<ParticleKind> kind;          // (particles) Model::kind
  std::vector<Index> nearest_material;     // (particles) Model::nearest_material
  std::vector<Index> display_rule;         // (particles) Model::display_rule
  std::vector<Index> pair_rule;            // (pairs) PairTable::rule
  std::vector<std::uint8_t> pair_severed;  // (pairs) PairTable::severed
  Index built_rules = 0;                   // rules of the model as built; the added ones follow
  std::vector<Index> rule_offsets{0};      // (added rules + 1) into rule_terms
  std::vector<SourceTerm> rule_terms;      // (terms of the added rules)
  std::vector<Vec3> rule_constants;        // (added rules)
  std::uint64_t operator_checksum = 0;     // of Model::op
};

// The cutting of a scene with "cutting", as far as the run has got.
struct CheckpointCutting {
  CuttingProgress session;     // the scalpel's cut-surface generator, surfaces, statistics
  bool path_finished = false;  // the scalpel path has ended and the session was finished
  std::optional<std::int64_t> last_model_edit_step;  // for the cause of a blow-up
  std::vector<CheckpointFrame> frames;               // cut_surfaces.pvd as far as it is written
  ModelEdits model;
};

// The instruments of a scene with "instruments" or cutting.penetration (driver's
// InstrumentRun), as far as the run has got: in the order of instruments.csv.
struct CheckpointInstruments {
  std::vector<InstrumentProgress> probes;
  std::vector<InstrumentProgress> graspers;
  std::optional<PenetratingScalpelProgress> scalpel;
  std::vector<double> peak;  // (instruments) the largest |force| so far
  bool changed = false;      // whether the held sets changed since the last step took them
  std::string csv;           // instruments.csv as far as it is written
};

struct Checkpoint {
  // The JSON text the run was started with; the scene is parsed from it on resume.
  std::string scene_text;
  // The directory the scene's mesh paths are relative to (Scene::base_directory, absolute);
  // a resumed run parses the text against it, wherever it is started from.
  std::string scene_directory = ".";
  std::int64_t total_steps = 0;       // the step the run is to end at
  std::int64_t checkpoint_every = 0;  // steps between checkpoints; 0: none
  // Of the model built from the scene: a resumed run reports it without recomputing it.
  StabilityEstimate stability;
  // displacement, velocity, acceleration, previous_acceleration, time, step,
  // acceleration_valid and history; the scratch arrays are not stored (make_state sizes
  // them) because every step overwrites them before reading them.
  State state;
  std::string probes_csv;               // probes.csv as far as it is written
  std::vector<CheckpointFrame> frames;  // particles.pvd as far as it is written
  // Set exactly when the scene has "cutting".
  std::optional<CheckpointCutting> cutting;
  // Set exactly when the scene has instruments or cutting.penetration.
  std::optional<CheckpointInstruments> instruments;
  std::string clamps_csv;  // clamps.csv as far as it is written; empty without clamps
};

// Thrown for a checkpoint that cannot be used: unreadable, truncated, corrupt, of another
// format, or not matching the model of its own scene. what() names the file.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string encode_checkpoint(const Checkpoint& checkpoint);
// `name` is what messages call the data (normally its path).
Checkpoint decode_checkpoint(std::string_view bytes, const std::string& name);

// Written atomically (write_file_atomically): a reader sees the old file or the new one.
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint);
Checkpoint read_checkpoint(const std::filesystem::path& file);

// Refuses a checkpoint whose state arrays do not have one entry per particle of `model`
// (the model built from the checkpoint's own scene).
void check_against_model(const Checkpoint& checkpoint, const Model& model, const std::string& name);

// A checksum of every array of the compiled operator, bit for bit, its explicit zero blocks
// left out (so that a cut operator and its fresh compile have the same).
std::uint64_t operator_checksum(const CompiledOperator& op);

// The edits of `model` since it was built with `built_rules` source rules.
ModelEdits model_edits_of(const Model& model, Index built_rules);

// Applies `edits` to a model just built from the checkpoint's scene and compiles its whole
// operator. Throws CheckpointError naming the checkpoint `name` when the edits do not fit
// the model (sizes, indices, number of rules) or the operator's checksum differs. Without
// `check_operator` the checksum is not compared: for a model rebuilt with other material
// parameters or gravity, whose operator differs by design (driver/live_simulation.hpp).
void apply_model_edits(Model& model, const ModelEdits& edits, const std::string& name,
                       bool check_operator = true);

}  // namespace sphcut
