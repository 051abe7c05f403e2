#pragma once
// The viewer's orbit camera (z up): it circles a target at a distance, by azimuth and
// elevation; pan moves the target in the view plane, zoom the distance. No GL in here.
#include <Eigen/Dense>

namespace sphcut::viewer {

using Vec3f = Eigen::Vector3f;
using Mat4f = Eigen::Matrix4f;

struct OrbitCamera {
  Vec3f target = Vec3f::Zero();
  float distance = 5;
  float azimuth = -1.1f;    // radians, about +z from +x
  float elevation = 0.45f;  // radians above the xy plane
  float fov_y = 0.6f;       // radians

  // Frames a box: target its centre, distance so that its bounding sphere fits the view.
  void frame(const Vec3f& lo, const Vec3f& hi);
  void orbit(float d_azimuth, float d_elevation);
  // Moves the target by a fraction of the view's height (dx right, dy up).
  void pan(float dx, float dy);
  void zoom(float factor);  // distance *= factor

  Vec3f eye() const;
  Vec3f forward() const;  // unit, from the eye to the target
  Vec3f right() const;    // unit, screen right
  Vec3f up() const;       // unit, screen up
  Mat4f view() const;
  Mat4f projection(float aspect) const;
  // The world point at screen position (x, y) in [-1, 1]^2 (y up) on the plane through
  // `on` facing the camera.
  Vec3f on_view_plane(float x, float y, float aspect, const Vec3f& on) const;
};

}  // namespace sphcut::viewer
