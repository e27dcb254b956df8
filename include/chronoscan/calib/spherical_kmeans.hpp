// Spherical k-means (Dhillon and Modha; Algorithm 7, app. E): clusters unit vectors by
// cosine similarity. Each vector goes to the centre with the largest dot product (the
// thesis's listing writes arg min of x^T mu, a slip: the closest centre in the cosine sense
// has the largest x^T mu), and each centre becomes the normalised mean of its members (eq.
// E.3), until the assignment no longer changes.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace chronoscan::calib {

struct SphericalKMeansResult {
  std::vector<Eigen::Vector3d> centres;  ///< unit
  std::vector<int> assignment;           ///< per input vector, index into centres
  int iterations = 0;
  bool converged = false;  ///< the assignment was stable before max_iterations
  /// The objective sum_j x_j . mu_{A_j} (sum of cosines to the own centre) after each
  /// iteration's centre update; never decreases (app. E).
  std::vector<double> objective;
};

/// `vectors` must be unit (they are normalised if not); a centre that loses all its members
/// keeps its previous direction. Throws std::invalid_argument when `initial_centres` is
/// empty or max_iterations < 1.
SphericalKMeansResult spherical_kmeans(const std::vector<Eigen::Vector3d>& vectors,
                                       const std::vector<Eigen::Vector3d>& initial_centres,
                                       int max_iterations = 100);

}  // namespace chronoscan::calib
