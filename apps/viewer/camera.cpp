#include "camera.hpp"

#include <algorithm>
#include <cmath>

namespace sphcut::viewer {

void OrbitCamera::frame(const Vec3f& lo, const Vec3f& hi) {
  target = 0.5f * (lo + hi);
  const float radius = 0.5f * (hi - lo).norm();
  distance = 1.35f * radius / std::sin(0.5f * fov_y);
}

void OrbitCamera::orbit(float d_azimuth, float d_elevation) {
  azimuth += d_azimuth;
  elevation = std::clamp(elevation + d_elevation, -1.55f, 1.55f);
}

void OrbitCamera::pan(float dx, float dy) {
  const float height = 2 * distance * std::tan(0.5f * fov_y);
  target += height * (dx * right() + dy * up());
}

void OrbitCamera::zoom(float factor) { distance = std::max(distance * factor, 1e-4f); }

Vec3f OrbitCamera::eye() const { return target - distance * forward(); }

Vec3f OrbitCamera::forward() const {
  return -Vec3f(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                std::sin(elevation));
}

Vec3f OrbitCamera::right() const { return forward().cross(Vec3f::UnitZ()).normalized(); }

Vec3f OrbitCamera::up() const { return right().cross(forward()); }

Mat4f OrbitCamera::view() const {
  const Vec3f f = forward(), r = right(), u = up(), e = eye();
  Mat4f m = Mat4f::Identity();
  m.block<1, 3>(0, 0) = r.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -r.dot(e);
  m(1, 3) = -u.dot(e);
  m(2, 3) = f.dot(e);
  return m;
}

Mat4f OrbitCamera::projection(float aspect) const {
  const float n = 0.02f * distance, far = 20 * distance;
  const float t = 1 / std::tan(0.5f * fov_y);
  Mat4f p = Mat4f::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (far + n) / (n - far);
  p(2, 3) = 2 * far * n / (n - far);
  p(3, 2) = -1;
  return p;
}

Vec3f OrbitCamera::on_view_plane(float x, float y, float aspect, const Vec3f& on) const {
  const float depth = (on - eye()).dot(forward());
  const float half = depth * std::tan(0.5f * fov_y);
  return eye() + depth * forward() + half * (x * aspect * right() + y * up());
}

}  // namespace sphcut::viewer
