#pragma once
// Draws a SimulationFrame with OpenGL 3.3 core: the organ surface (shaded by its normals),
// or surfel splats straight from the particles (thesis 7.1; discs along the frame's
// estimated surface normals, surfel_splats.hpp), the particles as sphere impostors (point
// sprites with a per-fragment normal and depth) coloured by speed or by kind, the cut
// surfaces and the blade as a solid (blade_mesh.hpp). Needs a current context; draws into
// the bound framebuffer.
#include <cstdint>
#include <vector>

#include "camera.hpp"
#include "sphcut/driver/simulation_thread.hpp"

namespace sphcut::viewer {

enum class BodyStyle : std::uint8_t { Surface, Splats, None };
enum class ParticleColour : std::uint8_t { Speed, Kind };

struct RenderStyle {
  BodyStyle body = BodyStyle::Surface;
  bool particles = false;  // the particles as spheres
  bool ghosts = false;     // ghosts too
  ParticleColour colour = ParticleColour::Speed;
  Real speed_scale = 0;  // |u| shown at full colour; 0: the frame's largest
  bool cuts = true;
  bool blade = true;
  Real blade_length = 1;
  Real spacing = 1;  // lattice spacing: sphere and splat sizes
};

class Renderer {
 public:
  Renderer();  // compiles the shaders: needs a current context; throws std::runtime_error
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  void draw(const SimulationFrame& frame, const OrbitCamera& camera, const RenderStyle& style,
            int width, int height);

 private:
  struct Impl;
  Impl* impl_;
};

// A framebuffer object with colour and depth, for offscreen frames.
class OffscreenTarget {
 public:
  OffscreenTarget(int width, int height);
  ~OffscreenTarget();
  OffscreenTarget(const OffscreenTarget&) = delete;
  OffscreenTarget& operator=(const OffscreenTarget&) = delete;
  void bind() const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  unsigned framebuffer_ = 0, colour_ = 0, depth_ = 0;
};

// The bound framebuffer's pixels, RGB, top row first.
std::vector<std::uint8_t> read_pixels(int width, int height);

// The background colour every frame is cleared to (the tests count the other pixels).
constexpr std::uint8_t background_rgb[3] = {38, 41, 46};

}  // namespace sphcut::viewer
