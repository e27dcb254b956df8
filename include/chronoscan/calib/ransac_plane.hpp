// RANSAC plane extraction (thesis sec. 4.2.3, after Fischler and Bolles): the plane with the
// greatest support, its supporters removed, then the next, and so on. A point supports a
// plane when its perpendicular distance is below the threshold. Each plane is refined by a
// least-squares fit to its inliers.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace chronoscan::calib {

struct RansacPlaneOptions {
  double threshold_m = 0.03;     ///< support distance
  int iterations = 400;          ///< hypotheses per plane
  std::size_t min_inliers = 30;  ///< a plane with less support ends the extraction
  int max_planes = 6;
  std::uint64_t seed = 1;

  std::string validate() const;  ///< empty, or names the field
};

/// n . x = offset, n unit.
struct PlaneFit {
  Eigen::Vector3d normal{0, 0, 1};
  double offset = 0;                 ///< metres
  std::vector<std::size_t> inliers;  ///< indices into the input
  double rms_m = 0;                  ///< of the inliers' distances
};

/// The best-supported plane among `points[indices]` (all points if `indices` is empty), or
/// nullopt when fewer than min_inliers support any hypothesis.
std::optional<PlaneFit> ransac_plane(const std::vector<Eigen::Vector3d>& points,
                                     const std::vector<std::size_t>& indices,
                                     const RansacPlaneOptions& options);
/// Iterative extraction: planes in order of support. Throws std::invalid_argument for
/// invalid options.
std::vector<PlaneFit> extract_planes(const std::vector<Eigen::Vector3d>& points,
                                     const RansacPlaneOptions& options);
/// Least-squares plane (smallest eigenvector of the scatter) through points[indices].
PlaneFit fit_plane(const std::vector<Eigen::Vector3d>& points,
                   const std::vector<std::size_t>& indices);

}  // namespace chronoscan::calib
