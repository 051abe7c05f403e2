// libFuzzer target for the PLY reader (sphcut::parse_ply). An input passes when it is read
// into a mesh whose triangles index its vertices and whose vertices are finite, or is
// refused with std::invalid_argument; any other exception, a broken invariant, a sanitizer
// report or a crash is a finding. Build and run: scripts/fuzz.sh (docs/reliability.md).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "mesh_reader_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  sphcut::fuzz::check_mesh_input(bytes, sphcut::MeshFileFormat::Ply);
  return 0;
}
