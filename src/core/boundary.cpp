#include "sphcut/core/boundary.hpp"

namespace sphcut {

const char* face_name(int face) {
  static const char* const names[face_count] = {"-x", "+x", "-y", "+y", "-z", "+z"};
  return names[face];
}

}  // namespace sphcut
