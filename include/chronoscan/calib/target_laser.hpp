// Locating the target in laser data (thesis sec. 4.2.3): the user's rough crop box;
// iterative RANSAC planes; point normals from chronoscan::cloud over a large neighbourhood,
// flipped towards the sensor; spherical k-means (Algorithm 7, app. E) seeded from the RANSAC
// planes; the ~5 deg gate; the front/back split by a further RANSAC; and the wireframe model
// fitted by Levenberg-Marquardt (Ceres) on eq. (4.12). Our addition: every cropped point is
// then re-assigned to the fitted model face it lies on and the model refitted until the labels
// settle, from the thesis's fit and from a start on the board plane (the better wins): at a
// nodding laser's density (scan lines ~8 cm apart at 3 m) few normals of the small sides pass
// the gate. The result is the target's pose T_laser_target and its 8 corners in the laser frame.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/calib/ransac_plane.hpp"
#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/common/log.hpp"

namespace chronoscan::calib {

/// An axis-aligned box in the laser frame (metres); min < max componentwise.
struct CropBox {
  Vec3 min{-1, -1, -1};
  Vec3 max{1, 1, 1};
  bool contains(const Vec3& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};
/// "xmin,ymin,zmin,xmax,ymax,zmax" (metres); throws std::invalid_argument naming `field`.
CropBox parse_crop_box(const std::string& text, const std::string& field = "--crop");

struct TargetLaserOptions {
  CropBox crop;                 ///< the user's rough box around the target
  Vec3 sensor_origin{0, 0, 0};  ///< laser frame; normals are flipped towards it
  RansacPlaneOptions ransac;    ///< the iterative RANSAC of the first step
  int normal_neighbours = 40;   ///< k of the normals' neighbourhood ("large", sec. 4.2.3)
  double gate_deg = 5;          ///< normals further than this from their centre are dropped
  int kmeans_max_iterations = 100;
  std::size_t min_plane_points = 20;  ///< each of the 6 planes needs this many points (final)
  std::size_t min_gated_points = 5;   ///< each of the 5 directions needs this many after the
                                      ///< gate, and the front and back planes as many, for
                                      ///< the first fit
  // Our addition, not the thesis's: after the first fit of eq. (4.12) every cropped point is
  // re-assigned to the fitted model face it lies on and the model refitted, until the labels
  // settle (target_laser_refine.cpp).
  int refine_rounds = 4;         ///< at most this many re-assignments; 0 = the thesis's only
  double refine_sigmas = 3;      ///< a point joins a face within this many fit RMS of it
  double edge_margin_m = 0.015;  ///< and this far inside the face's edges
  double max_rms_m = 0.03;       ///< a final fit with a larger point-to-plane RMS is refused
  int max_iterations = 100;      ///< of the model fit
  std::uint64_t seed = 1;        ///< RANSAC's sampling
  double merge_deg = 10;         ///< RANSAC normals closer than this give one k-means seed
  Vec3 up_hint{0, 0, 1};         ///< laser frame: roughly the target's up (its y axis), to tell
                                 ///< top/bottom from left/right; the target may be rolled
                                 ///< about its front normal by up to about 45 deg from it

  std::string validate() const;  ///< empty, or names the field
};

struct TargetLaserResult {
  bool ok = false;
  std::string message;  ///< why not, when !ok ("crop box holds 0 points", "target seen
                        ///< edge-on: only 3 of 5 plane directions found")
  Isometry3 T_laser_target = Isometry3::Identity();
  std::array<Vec3, kTargetCorners> corners_laser{};  ///< model corners in the laser frame
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  ///< of the pose's [rotation vector (rad), translation (m)] from J^T J at the optimum
  std::array<std::size_t, kTargetPlanes> plane_points{};  ///< points kept per plane
  std::size_t cropped_points = 0, ransac_planes = 0, gated_out = 0;
  double rms_m = 0;    ///< point-to-plane RMS of eq. (4.12) at the optimum
  int iterations = 0;  ///< of the model fit
  /// The cropped points, each with its label (TargetPlane as int, -1 = discarded).
  std::vector<Vec3> points;
  std::vector<int> labels;
};

/// Throws std::invalid_argument for invalid options or model; every data-dependent failure
/// (empty crop, edge-on target, too few points on a plane, no convergence) is !ok + message.
TargetLaserResult locate_target_in_laser(const cloud::PointCloud& cloud_laser,
                                         const TargetModel& model,
                                         const TargetLaserOptions& options,
                                         common::LogSink* log = nullptr);

/// The classified points as a cloud coloured by plane (for the fig. 4.14 picture / PLY):
/// front red, back blue, top green, bottom yellow, left magenta, right cyan, discarded grey.
cloud::PointCloud classified_cloud(const TargetLaserResult& result);

/// The pose [rotation vector (rad), translation (m)] of T_laser_target.
using TargetPose = Eigen::Matrix<double, 6, 1>;
TargetPose pose_vector(const Isometry3& T_laser_target);
Isometry3 pose_isometry(const TargetPose& pose);

/// Each corner's error as F xi with xi ~ N(0, I6) shared by the pose's 8 corners: F =
/// (d corner / d pose) L, L L^T = result.covariance (the parametrisation of pose_vector).
/// Zero factors when the covariance is zero or not positive definite.
std::array<Eigen::Matrix<double, 3, 6>, kTargetCorners> corner_error_factors(
    const TargetLaserResult& result);

/// One residual of eq. (4.12): (R n) . (x - R c - T) for the laser point x assigned to the
/// model plane (c, n), R and T from `pose`, and (if `jacobian` is given) its derivative with
/// respect to the pose, by Ceres' automatic differentiation: the cost the fit minimises.
double target_fit_residual(const TargetPose& pose, const ModelPlane& plane, const Vec3& x_laser,
                           Eigen::Matrix<double, 1, 6>* jacobian = nullptr);

}  // namespace chronoscan::calib
