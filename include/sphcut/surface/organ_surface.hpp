#pragma once
// The organ's surface as the viewer and the output show it (thesis 2.1.3, 4.2, 5.2): the
// density field of the material and hybrid particles on their current positions
// (density_field.hpp), its iso-surface by marching cubes (marching_cubes.hpp), moved out
// onto the material face (below), with the update schedule of thesis mode (a).
//
// Why the face offset: the body's material fills the cells of its particles, so its
// surface lies half a spacing outside the outermost particles (DESIGN.md section 1). A
// symmetric kernel puts density 0.5 of the rest density on that face, so the thesis's
// iso-value 0.8 lies inside it, by 0.44 of a spacing for the default kernel: a 9^3 cube then
// shows 71 % of its volume and a cut's gap looks almost a spacing wider than it is. Moving every
// vertex out along its normal by planar_face_offset (the distance for a flat face) puts
// the surface on the face; for a curved face the error is of order offset^2 * curvature.
#include <cstdint>
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/io/mesh_files.hpp"
#include "sphcut/surface/density_field.hpp"
#include "sphcut/surface/marching_cubes.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "sphcut/surface/triangle_mesh.hpp"

namespace sphcut {

// What the iso-surface is taken of.
enum class SurfaceField : std::uint8_t {
  // Thesis Eq. 2.8 with rest masses m_b = V_b rho_init: about 1/J where the tissue is
  // dilated by J, so stretched tissue looks thinner and, past some 17 % of local dilation,
  // shows holes at iso 0.8.
  Density,
  // Each particle weighted by its current volume ratio J_b (particle_volume.hpp): a volume
  // fraction, about 1 inside whatever the strain.
  VolumeFraction,
};

struct SurfaceSettings {
  SurfaceField field = SurfaceField::Density;
  DensityFieldSettings density;  // kernel, support, grid resolution, incremental mode, iso
  bool face_offset = true;       // move the iso-surface out onto the material face
  // Thesis mode (a): steps between surface updates; the output shows the latest. 0: the
  // surface is computed only when it is written (every output frame).
  std::int64_t update_every = 0;
  std::vector<MeshFormat> formats{MeshFormat::Vtp};  // files written per output frame
};

// Throws std::invalid_argument naming the field and its value when it is not usable.
void validate(const SurfaceSettings& settings);

struct SurfaceUpdateStatistics {
  DensityUpdateStatistics density;
  MarchingCubesStatistics marching_cubes;
  Real density_seconds = 0;
  Real marching_cubes_seconds = 0;
  Real seconds = 0;  // the whole update
};

class OrganSurface {
 public:
  // dx: lattice spacing of the body. Throws std::invalid_argument for bad settings.
  OrganSurface(const SurfaceSettings& settings, Real dx);

  // The surface of particles at positions (particles) of which those with a non-zero
  // contributes (particles) count, each with mass weights[b] dx^3 (all 1 when null). Same
  // errors as DensityField::update.
  const TriangleMesh& update(const std::vector<Vec3>& positions,
                             const std::vector<std::uint8_t>& contributes,
                             const std::vector<Real>* weights = nullptr);
  // The surface of a simulation: material and hybrid particles at xi + d, weighted as
  // settings.field says; ghosts never.
  const TriangleMesh& update(const Model& model, const State& state);

  const TriangleMesh& mesh() const { return extractor_.mesh(); }
  bool has_mesh() const { return updates_ > 0; }
  const DensityField& field() const { return field_; }
  const SurfaceSettings& settings() const { return settings_; }
  Real face_offset() const { return offset_; }  // 0 when settings.face_offset is off
  const SurfaceUpdateStatistics& last_update() const { return last_; }
  std::int64_t update_count() const { return updates_; }
  Real total_seconds() const { return total_seconds_; }

 private:
  SurfaceSettings settings_;
  DensityField field_;
  Real offset_;
  MarchingCubes extractor_;  // redoes only the vertices near the points the field changed
  SurfaceUpdateStatistics last_;
  std::int64_t updates_ = 0;
  Real total_seconds_ = 0;
  std::vector<Vec3> positions_;            // scratch (particles)
  std::vector<std::uint8_t> contributes_;  // scratch (particles)
  std::vector<Real> weights_;              // scratch (particles): J_b for VolumeFraction
};

}  // namespace sphcut
