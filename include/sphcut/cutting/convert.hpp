#pragma once
// Cutting by converting particles (thesis 3.2): the material under the blade becomes
// stress-free ghosts linked to their direct neighbours; ghosts that referred to them
// relink to the nearest particles with state. The volume of the converted particles is
// lost from the body, and reported.
#include <vector>

#include "sphcut/core/model_edit.hpp"
#include "sphcut/cutting/scalpel.hpp"

namespace sphcut {

struct Model;

// The particles with state whose cell (the cube of edge dx centred on the particle at
// `positions`, the volume it stands for) the cutting edge passes through, in increasing
// order.
std::vector<Index> particles_under_blade(const Model& model, const BladePose& pose,
                                         const Blade& blade, const std::vector<Vec3>& positions);

struct ConvertResult {
  Index converted = 0;
  Real volume_lost = 0;  // converted particles times the particle volume
  EditResult edit;
};

// Converts the particles under the blade (positions as in particles_under_blade).
ConvertResult convert_under_blade(Model& model, const BladePose& pose, const Blade& blade,
                                  const std::vector<Vec3>& positions);

}  // namespace sphcut
