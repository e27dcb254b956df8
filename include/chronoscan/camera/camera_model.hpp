// The camera: a pinhole with OpenCV's radial/tangential distortion (k1, k2, p1, p2, k3), in
// OpenCV's conventions so that intrinsics move between chronoscan, OpenCV and ROS unchanged.
// Pixel (0, 0) is the centre of the top-left pixel; the camera frame has x right, y down, z
// forward. A point X_camera = (X, Y, Z) has normalised coordinates (x, y) = (X/Z, Y/Z);
// distortion maps them to (x_d, y_d) =
//   x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
//   y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y,   r^2 = x^2 + y^2,
// and the pixel is (fx x_d + cx, fy y_d + cy). A rectified image (camera::rectify) has the
// same K and no distortion: project_rectified() is its projection.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>

#include "chronoscan/depth/camera.hpp"

namespace chronoscan::camera {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Isometry3 = Eigen::Isometry3d;

/// OpenCV's 5-coefficient model, in OpenCV's order.
struct Distortion {
  double k1 = 0, k2 = 0;  ///< radial
  double p1 = 0, p2 = 0;  ///< tangential
  double k3 = 0;          ///< radial, 6th order
  bool is_zero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

struct CameraModel {
  int width = 0, height = 0;  ///< image size, pixels
  double fx = 0, fy = 0;      ///< focal lengths, pixels
  double cx = 0, cy = 0;      ///< principal point, pixels
  Distortion dist;

  /// Empty when usable (sizes > 0, finite, fx, fy > 0); else a message naming the field
  /// ("CameraModel.fx must be > 0").
  std::string validate() const;
  Eigen::Matrix3d K() const;
  /// The undistorted pinhole with this K (the rectified image's camera).
  depth::PinholeCamera pinhole() const { return {fx, fy, cx, cy}; }
};

/// Normalised (x, y) -> distorted normalised (x_d, y_d), the formula above.
Vec2 distort_normalized(const Distortion& d, const Vec2& xy);
/// Inverse of distort_normalized by Newton iteration; exact to ~1e-12 inside the image.
Vec2 undistort_normalized(const Distortion& d, const Vec2& xy_distorted);

/// Pixel of a point in the camera frame, with distortion; nullopt when Z <= 0.
std::optional<Vec2> project(const CameraModel& camera, const Vec3& p_camera);
/// Pixel in the rectified image (no distortion); nullopt when Z <= 0.
std::optional<Vec2> project_rectified(const CameraModel& camera, const Vec3& p_camera);
/// A distorted pixel's position in the rectified image, and back.
Vec2 rectify_pixel(const CameraModel& camera, const Vec2& pixel);
Vec2 distort_pixel(const CameraModel& camera, const Vec2& rectified_pixel);
/// Unit ray (camera frame) through a pixel of the distorted image.
Vec3 pixel_ray(const CameraModel& camera, const Vec2& pixel);
/// True when the pixel lies in [-0.5, width - 0.5) x [-0.5, height - 0.5).
bool in_image(const CameraModel& camera, const Vec2& pixel);

}  // namespace chronoscan::camera
