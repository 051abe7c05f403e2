#pragma once
// VTK XML output for ParaView: one unstructured grid (.vtu) per frame and a .pvd
// time-series index.
#include <filesystem>
#include <string>
#include <vector>

#include "sphcut/core/model.hpp"
#include "sphcut/core/state.hpp"
#include "sphcut/cutting/cut_surface.hpp"

namespace sphcut {

// All particles (ghosts included) as VTK_VERTEX cells. Points: current positions
// xi + d; point data: "displacement" (Float64 x3), "velocity" (Float64 x3),
// "kind" (UInt8: 0 material, 1 ghost, 2 hybrid), "id" (Int32). Ghosts show the displacement
// their display rule gives. Written atomically.
std::string particles_vtu(const Model& model, const State& state);
void write_particles_vtu(const std::filesystem::path& file, const Model& model, const State& state);

// Cut surfaces as VTK polydata (.vtp): one quadrilateral polygon per surface, corners in
// the order of corners() (so its normal is the surface's), with cell data "surface" (Int32,
// the order issued). Written atomically.
std::string cut_surfaces_vtp(const std::vector<CutSurface>& surfaces);
void write_cut_surfaces_vtp(const std::filesystem::path& file,
                            const std::vector<CutSurface>& surfaces);

// The .pvd collection: (time, file name relative to the .pvd) per frame.
class PvdIndex {
 public:
  void add(double time, const std::string& relative_file);
  std::string text() const;
  void write(const std::filesystem::path& file) const;  // atomically

 private:
  std::vector<std::pair<double, std::string>> frames_;
};

}  // namespace sphcut
