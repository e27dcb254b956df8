// Internal to the calib module: the stages of locate_target_in_laser (thesis sec. 4.2.3) and
// their state, one member function each (target_laser.cpp, target_laser_roles.cpp).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "chronoscan/calib/spherical_kmeans.hpp"
#include "chronoscan/calib/target_laser.hpp"

namespace chronoscan::calib::detail {

/// The order of Roles::side.
inline constexpr TargetPlane kSideRoles[4] = {TargetPlane::kTop, TargetPlane::kBottom,
                                              TargetPlane::kLeft, TargetPlane::kRight};

/// The refinement's floor on the fit RMS that scales its distance gate, m.
inline constexpr double kMinSigmaM = 0.003;
/// The board start's stand-in for a fit RMS: its first gate is 3 x this, m.
inline constexpr double kStartSigmaM = 0.02;

/// The model's faces for the refinement (target_laser_refine.cpp): which face a point (target
/// frame) lies on.
struct FaceGeometry {
  std::array<std::array<Vec3, 4>, kTargetPlanes> faces;
  std::array<ModelPlane, kTargetPlanes> planes;
  std::array<Vec3, 4> base;  ///< where the pyramid stands on the board
  explicit FaceGeometry(const TargetModel& model);
  /// The nearest face (TargetPlane as int) within max_distance_m of p whose polygon holds p's
  /// projection at least margin_m inside its edges (the board: outside the base by as much),
  /// or -1.
  int face_of(const Vec3& p_target, double max_distance_m, double margin_m) const;
};

/// Which k-means cluster is which direction of the target.
struct Roles {
  int front = -1;                           ///< the front and back planes' shared direction
  std::array<int, 4> side{-1, -1, -1, -1};  ///< top, bottom, left, right
};

struct Locator {
  const TargetModel& model;
  const TargetLaserOptions& options;
  common::LogSink* log;

  TargetLaserResult result{};
  std::vector<Vec3> points{};      ///< the cropped points (laser frame)
  std::vector<PlaneFit> planes{};  ///< the iterative RANSAC's
  std::vector<Vec3> normals{};     ///< per point, towards the sensor
  SphericalKMeansResult kmeans{};
  std::vector<int> cluster_of{};      ///< per point: its cluster after the gate, -1 = dropped
  std::vector<std::size_t> counts{};  ///< points per cluster after the gate
  Roles roles{};
  std::vector<int> labels{};  ///< per point: TargetPlane, -1 = discarded

  bool fail(const std::string& message);  ///< sets !ok + message, notes it; false
  bool crop(const cloud::PointCloud& cloud_laser);
  bool ransac();
  bool estimate_normals();
  bool cluster();
  /// Rebuilds the seeds round the one that best explains the others as the front/back
  /// direction: it, the four sides (RANSAC's where within 15 deg of the model's, else the
  /// model's), then the seeds more than 20 deg from all five (other planes in the crop).
  void complete_seeds(std::vector<Vec3>& seeds, const std::vector<std::size_t>& support) const;
  /// The model's four side normals (top, bottom, left, right) in the laser frame for the
  /// front/back direction `front` and the up hint.
  std::array<Vec3, 4> model_sides(const Vec3& front) const;
  bool gate();
  bool assign_roles();  ///< the 5 directions: front/back, then the 4 inclined ones
  bool split_front_back();
  bool first_fit();  ///< eq. (4.12) on the thesis's classification
  /// Eq. (4.12) on `labels` from `start`: result's pose, covariance, rms, iterations.
  bool fit(const Isometry3& start);
  bool refine();
  /// Our addition: a start for the refinement from the largest RANSAC plane (the board): the
  /// target's z along its normal, y along the up hint, the origin under the centroid of the
  /// points in front of it (the pyramid).
  bool board_start();
  std::size_t assigned() const;  ///< labelled points  ///< our addition: re-assign to the fitted
                                 ///< faces and refit (refine.cpp)
  bool finish();
  std::string plane_counts();  ///< counts labels into result.plane_points; " front 12 ..."  ///<
                               ///< every plane has min_plane_points; the corners
};

}  // namespace chronoscan::calib::detail
