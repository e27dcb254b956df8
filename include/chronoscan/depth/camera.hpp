// The pinhole camera of the projective model (thesis sec. 5.5.1): pixel (u, v), with (0, 0)
// the centre of the top-left pixel, looks along the unit ray n(u, v) = normalise(K^-1 (u, v, 1))
// in the camera frame (x right, y down, z forward). A range r is the distance along that
// ray; the depth is its z component, r * n_z.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products on rays
#include <string>

namespace chronoscan::depth {

struct PinholeCamera {
  double fx = 0, fy = 0;  ///< focal lengths, pixels
  double cx = 0, cy = 0;  ///< principal point, pixels

  /// Empty when usable (finite, fx, fy > 0); else why not.
  std::string validate() const;
  /// Unit ray through pixel (u, v).
  Eigen::Vector3d ray(double u, double v) const {
    const Eigen::Vector3d d((u - cx) / fx, (v - cy) / fy, 1.0);
    return d.normalized();
  }
  /// Range along the ray of (u, v) of a point at depth z.
  double range_from_depth(double u, double v, double z) const {
    const double a = (u - cx) / fx, b = (v - cy) / fy;
    return z * std::sqrt(1.0 + a * a + b * b);
  }
};

/// Reads intrinsics from a text file: "fx fy cx cy" (whitespace or commas; '#' comments),
/// or Middlebury's calib.txt form "cam0=[f 0 cx; 0 f cy; 0 0 1]". Throws std::runtime_error
/// naming the file and line when it cannot.
PinholeCamera read_intrinsics(const std::string& path);
PinholeCamera parse_intrinsics(const std::string& text, const std::string& name = "intrinsics");

}  // namespace chronoscan::depth
