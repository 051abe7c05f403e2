#include "sphcut/shape/region.hpp"

#include <stdexcept>

#include "sphcut/core/model.hpp"
#include "sphcut/shape/mesh_body.hpp"

namespace sphcut {

void validate(const Region& region, const std::string& field) {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(field + ": " + what); };
  if (const auto* b = std::get_if<BoxRegion>(&region)) {
    if (!b->min.allFinite() || !b->max.allFinite()) fail("box min and max must be finite");
    if ((b->min.array() > b->max.array()).any()) fail("box min must not exceed max");
  } else if (const auto* s = std::get_if<SphereRegion>(&region)) {
    if (!s->centre.allFinite()) fail("sphere centre must be finite");
    if (!(std::isfinite(s->radius) && s->radius > 0)) fail("sphere radius must be finite and > 0");
  } else if (const auto* h = std::get_if<HalfSpaceRegion>(&region)) {
    if (!h->point.allFinite() || !h->normal.allFinite()) fail("half_space must be finite");
    if (!(h->normal.norm() > 0)) fail("half_space normal must not be zero");
  } else {
    const auto& m = std::get<MeshRegion>(region);
    inside_flags(m.mesh, {}, field + " (" + m.name + ")");  // mesh checks, no points
  }
}

std::vector<Index> particles_in(const Region& region, const Model& model) {
  std::vector<Index> out;
  std::vector<Index> candidates;
  for (Index p = 0; p < model.particle_count(); ++p)
    if (has_state(model.kind[p])) candidates.push_back(p);
  if (const auto* m = std::get_if<MeshRegion>(&region)) {
    std::vector<Vec3> points;
    for (Index p : candidates) points.push_back(model.reference_position[p]);
    const std::vector<std::uint8_t> inside = inside_flags(m->mesh, points, m->name);
    for (std::size_t i = 0; i < candidates.size(); ++i)
      if (inside[i]) out.push_back(candidates[i]);
    return out;
  }
  for (Index p : candidates) {
    const Vec3& x = model.reference_position[p];
    bool in = false;
    if (const auto* b = std::get_if<BoxRegion>(&region))
      in = (x.array() >= b->min.array()).all() && (x.array() <= b->max.array()).all();
    else if (const auto* s = std::get_if<SphereRegion>(&region))
      in = (x - s->centre).norm() <= s->radius;
    else if (const auto* h = std::get_if<HalfSpaceRegion>(&region))
      in = (x - h->point).dot(h->normal) <= 0;
    if (in) out.push_back(p);
  }
  return out;
}

}  // namespace sphcut
