// Spherical k-means (Dhillon and Modha), exactly as Algorithm 7, app. E, with the argmax of
// the cosine similarity (the header explains the listing's arg min).
#include "chronoscan/calib/spherical_kmeans.hpp"

#include <stdexcept>

namespace chronoscan::calib {

SphericalKMeansResult spherical_kmeans(const std::vector<Eigen::Vector3d>& vectors,
                                       const std::vector<Eigen::Vector3d>& initial_centres,
                                       int max_iterations) {
  if (initial_centres.empty())
    throw std::invalid_argument("spherical_kmeans needs at least one initial centre");
  if (max_iterations < 1)
    throw std::invalid_argument("spherical_kmeans: max_iterations must be >= 1");
  std::vector<Eigen::Vector3d> x(vectors.size());
  for (std::size_t j = 0; j < x.size(); ++j) {
    const double n = vectors[j].norm();
    x[j] = n > 0 ? Eigen::Vector3d(vectors[j] / n) : Eigen::Vector3d::Zero();
  }
  SphericalKMeansResult r;
  r.centres.resize(initial_centres.size());
  for (std::size_t i = 0; i < r.centres.size(); ++i) {  // M <- M^0
    const double n = initial_centres[i].norm();
    if (!(n > 0)) throw std::invalid_argument("spherical_kmeans: an initial centre is zero");
    r.centres[i] = initial_centres[i] / n;
  }
  const std::size_t k = r.centres.size();
  std::vector<int> old;  // Theta <- {}
  while (r.iterations < max_iterations) {
    ++r.iterations;
    old = r.assignment;  // Theta_old <- Theta
    // Assign each point to the closest centre: the largest x_j^T mu_i (ties: lowest i).
    r.assignment.assign(x.size(), 0);
    for (std::size_t j = 0; j < x.size(); ++j) {
      double best = x[j].dot(r.centres[0]);
      for (std::size_t i = 1; i < k; ++i) {
        const double c = x[j].dot(r.centres[i]);
        if (c > best) {
          best = c;
          r.assignment[j] = static_cast<int>(i);
        }
      }
    }
    // Recompute the centres: mu_i <- mean(Theta_i) / |mean(Theta_i)| (eq. E.3); a centre
    // without members (or with a zero mean) keeps its direction.
    std::vector<Eigen::Vector3d> sum(k, Eigen::Vector3d::Zero());
    for (std::size_t j = 0; j < x.size(); ++j) sum[r.assignment[j]] += x[j];
    double objective = 0;
    for (std::size_t i = 0; i < k; ++i) {
      const double n = sum[i].norm();
      if (n > 0) r.centres[i] = sum[i] / n;
      objective += sum[i].dot(r.centres[i]);
    }
    r.objective.push_back(objective);
    if (r.assignment == old) {  // until Theta_old = Theta
      r.converged = true;
      break;
    }
  }
  return r;
}

}  // namespace chronoscan::calib
