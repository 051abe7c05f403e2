#include "renderer.hpp"

#include <epoxy/gl.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "blade_mesh.hpp"
#include "surfel_splats.hpp"

namespace sphcut::viewer {
namespace {

// Lit triangles (surface, cuts, blade): a headlight, two-sided, with a little specular.
const char* mesh_vertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 view;
uniform mat4 projection;
out vec3 eye_normal;
out vec3 eye_position;
void main() {
  vec4 p = view * vec4(position, 1.0);
  eye_position = p.xyz;
  eye_normal = mat3(view) * normal;
  gl_Position = projection * p;
}
)";
const char* mesh_fragment = R"(#version 330 core
in vec3 eye_normal;
in vec3 eye_position;
uniform vec4 colour;
uniform float lit;
uniform float shine;
out vec4 result;
void main() {
  vec3 n = normalize(eye_normal);
  vec3 v = normalize(-eye_position);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = normalize(v + vec3(0.3, 0.5, 0.0));
  float diffuse = max(dot(n, l), 0.0);
  float specular = pow(max(dot(n, normalize(l + v)), 0.0), 40.0);
  vec3 c = colour.rgb * (0.25 + 0.75 * diffuse) + vec3(shine * specular);
  result = vec4(mix(colour.rgb, c, lit), colour.a);
}
)";
// Spheres as point-sprite impostors: each point covers its sphere's projection; the
// fragment shader finds the sphere's surface under each pixel, lights it by its normal as
// the meshes are lit, and writes its depth, so that spheres intersect each other and the
// meshes as solid spheres would. (The sprite is the orthographic silhouette, a fair
// approximation for spheres far smaller than their distance to the eye.)
const char* point_vertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 colour_in;
uniform mat4 view;
uniform mat4 projection;
uniform float radius;
uniform float pixels_per_unit;
out vec3 point_colour;
out vec3 eye_centre;
void main() {
  vec4 p = view * vec4(position, 1.0);
  eye_centre = p.xyz;
  gl_Position = projection * p;
  gl_PointSize = max(2.0 * radius * pixels_per_unit / max(-p.z, 1e-4), 1.0);
  point_colour = colour_in;
}
)";
const char* point_fragment = R"(#version 330 core
in vec3 point_colour;
in vec3 eye_centre;
uniform mat4 projection;
uniform float radius;
out vec4 result;
void main() {
  vec2 d = 2.0 * gl_PointCoord - vec2(1.0);
  float r2 = dot(d, d);
  if (r2 > 1.0) discard;
  vec3 n = vec3(d.x, -d.y, sqrt(1.0 - r2));  // eye space (gl_PointCoord's y points down)
  vec3 eye_position = eye_centre + radius * n;
  vec4 clip = projection * vec4(eye_position, 1.0);
  gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;  // the default depth range [0, 1]
  vec3 v = normalize(-eye_position);
  vec3 l = normalize(v + vec3(0.3, 0.5, 0.0));
  float diffuse = max(dot(n, l), 0.0);
  float specular = pow(max(dot(n, normalize(l + v)), 0.0), 40.0);
  result = vec4(point_colour * (0.25 + 0.75 * diffuse) + vec3(0.25 * specular), 1.0);
}
)";

unsigned compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("shader does not compile: ") + log);
  }
  return s;
}

unsigned program(const char* vertex, const char* fragment) {
  const GLuint p = glCreateProgram();
  const GLuint v = compile(GL_VERTEX_SHADER, vertex), f = compile(GL_FRAGMENT_SHADER, fragment);
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) throw std::runtime_error("shader program does not link");
  return p;
}

Vec3f f3(const Vec3& v) { return v.cast<float>(); }

// Blue (slow) through green to red (fast): velocity magnitude as ParticleDisplay showed it.
Vec3f speed_colour(Real s) {
  const float t = static_cast<float>(std::clamp(s, 0.0, 1.0));
  if (t < 0.5f) return Vec3f(0.1f, 0.3f + 1.2f * t, 1.0f - 1.6f * t);
  return Vec3f(2.0f * (t - 0.5f) + 0.1f, 0.9f - 1.4f * (t - 0.5f), 0.2f);
}

Vec3f kind_colour(ParticleKind k) {
  switch (k) {
    case ParticleKind::Material:
      return Vec3f(0.85f, 0.45f, 0.45f);
    case ParticleKind::Ghost:
      return Vec3f(0.55f, 0.55f, 0.6f);
    case ParticleKind::Hybrid:
      return Vec3f(0.95f, 0.85f, 0.25f);
  }
  return Vec3f::Ones();
}

const Vec3f organ_colour(0.80f, 0.42f, 0.40f);

}  // namespace

struct Renderer::Impl {
  GLuint mesh_program = 0, point_program = 0;
  GLuint vao = 0, vertices = 0, normals = 0, indices = 0;
  std::vector<float> a, b;
  std::vector<unsigned> idx;

  void upload(const std::vector<float>& first, const std::vector<float>& second) {
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vertices);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(first.size() * sizeof(float)),
                 first.data(), GL_STREAM_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    glEnableVertexAttribArray(0);
    glBindBuffer(GL_ARRAY_BUFFER, normals);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(second.size() * sizeof(float)),
                 second.data(), GL_STREAM_DRAW);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    glEnableVertexAttribArray(1);
  }

  void set_camera(GLuint p, const Mat4f& view, const Mat4f& projection) {
    glUseProgram(p);
    glUniformMatrix4fv(glGetUniformLocation(p, "view"), 1, GL_FALSE, view.data());
    glUniformMatrix4fv(glGetUniformLocation(p, "projection"), 1, GL_FALSE, projection.data());
  }

  void triangles(const std::vector<float>& pos, const std::vector<float>& nor,
                 const std::vector<unsigned>& index, const Vec3f& colour, float alpha, float lit,
                 float shine = 0.25f) {
    if (index.empty()) return;
    glUseProgram(mesh_program);
    glUniform1f(glGetUniformLocation(mesh_program, "shine"), shine);
    glUniform4f(glGetUniformLocation(mesh_program, "colour"), colour.x(), colour.y(), colour.z(),
                alpha);
    glUniform1f(glGetUniformLocation(mesh_program, "lit"), lit);
    upload(pos, nor);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, indices);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(index.size() * sizeof(unsigned)),
                 index.data(), GL_STREAM_DRAW);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(index.size()), GL_UNSIGNED_INT, nullptr);
  }

  void mesh(const LitMesh& m, const Vec3f& colour, float alpha, float lit, float shine = 0.25f) {
    a.clear();
    b.clear();
    for (const Vec3f& x : m.positions) a.insert(a.end(), {x.x(), x.y(), x.z()});
    for (const Vec3f& n : m.normals) b.insert(b.end(), {n.x(), n.y(), n.z()});
    triangles(a, b, m.indices, colour, alpha, lit, shine);
  }

  void points(const std::vector<float>& pos, const std::vector<float>& colour, float radius,
              float pixels_per_unit) {
    if (pos.empty()) return;
    glUseProgram(point_program);
    glUniform1f(glGetUniformLocation(point_program, "radius"), radius);
    glUniform1f(glGetUniformLocation(point_program, "pixels_per_unit"), pixels_per_unit);
    upload(pos, colour);
    glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(pos.size() / 3));
  }
};

Renderer::Renderer() : impl_(new Impl) {
  impl_->mesh_program = program(mesh_vertex, mesh_fragment);
  impl_->point_program = program(point_vertex, point_fragment);
  glGenVertexArrays(1, &impl_->vao);
  glGenBuffers(1, &impl_->vertices);
  glGenBuffers(1, &impl_->normals);
  glGenBuffers(1, &impl_->indices);
}

Renderer::~Renderer() {
  glDeleteBuffers(1, &impl_->vertices);
  glDeleteBuffers(1, &impl_->normals);
  glDeleteBuffers(1, &impl_->indices);
  glDeleteVertexArrays(1, &impl_->vao);
  glDeleteProgram(impl_->mesh_program);
  glDeleteProgram(impl_->point_program);
  delete impl_;
}

void Renderer::draw(const SimulationFrame& frame, const OrbitCamera& camera,
                    const RenderStyle& style, int width, int height) {
  Impl& r = *impl_;
  glViewport(0, 0, width, height);
  glClearColor(background_rgb[0] / 255.0f, background_rgb[1] / 255.0f, background_rgb[2] / 255.0f,
               1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_PROGRAM_POINT_SIZE);
  glDisable(GL_CULL_FACE);
  const float aspect = static_cast<float>(width) / static_cast<float>(std::max(height, 1));
  const Mat4f view = camera.view(), projection = camera.projection(aspect);
  r.set_camera(r.mesh_program, view, projection);
  r.set_camera(r.point_program, view, projection);
  const float pixels_per_unit = 0.5f * static_cast<float>(height) / std::tan(0.5f * camera.fov_y);
  const float dx = static_cast<float>(style.spacing);

  auto& pos = r.a;
  auto& other = r.b;
  auto& idx = r.idx;
  if (style.body == BodyStyle::Surface && !frame.surface.triangles.empty()) {
    pos.clear();
    other.clear();
    idx.clear();
    for (const Vec3& v : frame.surface.vertices)
      pos.insert(pos.end(), {float(v.x()), float(v.y()), float(v.z())});
    for (const Vec3& n : frame.surface.normals)
      other.insert(other.end(), {float(n.x()), float(n.y()), float(n.z())});
    for (const auto& t : frame.surface.triangles)
      idx.insert(idx.end(), {unsigned(t[0]), unsigned(t[1]), unsigned(t[2])});
    r.triangles(pos, other, idx, organ_colour, 1.0f, 1.0f);
  }
  if (style.body == BodyStyle::Splats)
    // Discs of radius 0.75 dx (they overlap: the lattice's gaps close seen at any angle)
    // in the planes normal to the particles' surface normals.
    // No highlight: on a flat disc it would light the whole disc at once.
    r.mesh(surfel_splats(frame.positions, frame.normals, 0.75f * dx), organ_colour, 1.0f, 1.0f,
           0.0f);
  if (style.particles) {
    pos.clear();
    other.clear();
    Real top = style.speed_scale;
    if (top <= 0)
      for (std::size_t p = 0; p < frame.kind.size(); ++p) top = std::max(top, frame.speed[p]);
    for (std::size_t p = 0; p < frame.kind.size(); ++p) {
      if (frame.kind[p] == ParticleKind::Ghost && !style.ghosts) continue;
      const Vec3& x = frame.positions[p];
      pos.insert(pos.end(), {float(x.x()), float(x.y()), float(x.z())});
      const Vec3f c = style.colour == ParticleColour::Kind
                          ? kind_colour(frame.kind[p])
                          : speed_colour(top > 0 ? frame.speed[p] / top : 0);
      other.insert(other.end(), {c.x(), c.y(), c.z()});
    }
    // Smaller than the spacing, so that they read as separate spheres.
    r.points(pos, other, 0.3f * dx, pixels_per_unit);
  }
  // Translucent things last: cut surfaces, then the blade.
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  if (style.cuts && !frame.cuts.empty()) {
    pos.clear();
    other.clear();
    idx.clear();
    for (const CutSurface& s : frame.cuts) {
      const auto c = corners(s);
      const unsigned base = static_cast<unsigned>(pos.size() / 3);
      const Vec3f n = f3(s.edge.cross(s.sweep));
      for (const Vec3& x : c) {
        pos.insert(pos.end(), {float(x.x()), float(x.y()), float(x.z())});
        other.insert(other.end(), {n.x(), n.y(), n.z()});
      }
      idx.insert(idx.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
    r.triangles(pos, other, idx, Vec3f(0.35f, 0.75f, 0.95f), 0.25f, 0.5f);
  }
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  if (style.blade && frame.blade) {
    // A solid blade and a darker handle. Its back trails the edge: opposite to the sweep of
    // the last cut surface (the blade's last motion in the body). Before any cut it is
    // turned a little from facing the camera, so that a flank and the back both show.
    const Vec3f edge = f3(frame.blade->edge);
    const Vec3f facing = edge.cross(camera.forward());
    Vec3f side = Eigen::AngleAxisf(0.6f, edge) * facing;
    if (!frame.cuts.empty()) {
      const Vec3f trailing = -f3(frame.cuts.back().sweep);
      if ((trailing - edge.dot(trailing) * edge).norm() > 0.1f) side = trailing;
    }
    const BladeMesh blade =
        blade_mesh(f3(frame.blade->tip), edge, side, static_cast<float>(style.blade_length));
    // Gold while it is in the body (not red: the tests count red pixels as the organ).
    const Vec3f steel = frame.blade_in_body ? Vec3f(0.95f, 0.85f, 0.3f) : Vec3f(0.8f, 0.82f, 0.86f);
    r.mesh(blade.blade, steel, 1.0f, 1.0f);
    r.mesh(blade.handle, Vec3f(0.25f, 0.3f, 0.5f), 1.0f, 1.0f);
  }
  glBindVertexArray(0);
  glUseProgram(0);
}

OffscreenTarget::OffscreenTarget(int width, int height) : width_(width), height_(height) {
  glGenFramebuffers(1, &framebuffer_);
  glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_);
  glGenRenderbuffers(1, &colour_);
  glBindRenderbuffer(GL_RENDERBUFFER, colour_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour_);
  glGenRenderbuffers(1, &depth_);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("the offscreen framebuffer is not complete");
}

OffscreenTarget::~OffscreenTarget() {
  glDeleteFramebuffers(1, &framebuffer_);
  glDeleteRenderbuffers(1, &colour_);
  glDeleteRenderbuffers(1, &depth_);
}

void OffscreenTarget::bind() const { glBindFramebuffer(GL_FRAMEBUFFER, framebuffer_); }

std::vector<std::uint8_t> read_pixels(int width, int height) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * height * 3);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, rgb.data());
  // GL's rows are bottom first.
  const std::size_t row = static_cast<std::size_t>(width) * 3;
  for (int y = 0; y < height / 2; ++y)
    std::swap_ranges(rgb.begin() + static_cast<std::ptrdiff_t>(y * row),
                     rgb.begin() + static_cast<std::ptrdiff_t>((y + 1) * row),
                     rgb.begin() + static_cast<std::ptrdiff_t>((height - 1 - y) * row));
  return rgb;
}

}  // namespace sphcut::viewer
