#pragma once
// Checkpoints: everything a run needs to continue bit-identically, in one versioned,
// checksummed binary file (docs/reliability.md, "Checkpoints and blow-ups").
//
//   "SPHCUTCK"   8 bytes magic
//   version      u32 (checkpoint_format_version)
//   length       u64, bytes of the payload
//   payload      tagged sections: scene text, run, state, probes, frames, model edits
//   checksum     u64, FNV-1a-64 of the payload
//
// Integers and doubles are stored little-endian, doubles bit for bit (memcpy), so a
// restored state is the identical state.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sphcut/core/stability.hpp"
#include "sphcut/core/state.hpp"

namespace sphcut {

struct Model;

constexpr std::uint32_t checkpoint_format_version = 1;

// A frame of the .pvd index: its time and file name (relative to the output directory).
struct CheckpointFrame {
  double time = 0;
  std::string file;
  bool operator==(const CheckpointFrame&) const = default;
};

struct Checkpoint {
  // The JSON text the run was started with; the scene is parsed from it on resume.
  std::string scene_text;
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
  // Model edits (cuts) have a section of their own; this version writes and reads none.
};

// Thrown for a checkpoint that cannot be used: unreadable, truncated, corrupt, of a newer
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

}  // namespace sphcut
