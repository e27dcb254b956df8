// Iterative RANSAC plane extraction (thesis sec. 4.2.3, fig. 4.11; Fischler and Bolles): the
// best-supported plane, its supporters removed, the next, and so on.
#include "chronoscan/calib/ransac_plane.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>
#include <stdexcept>

namespace chronoscan::calib {

namespace {

/// Indices of the points of `pool` within threshold of n . x = d.
std::vector<std::size_t> supporters(const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<std::size_t>& pool, const Eigen::Vector3d& n,
                                    double d, double threshold) {
  std::vector<std::size_t> out;
  for (std::size_t i : pool)
    if (std::abs(n.dot(points[i]) - d) < threshold) out.push_back(i);
  return out;
}

std::size_t count_supporters(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<std::size_t>& pool, const Eigen::Vector3d& n,
                             double d, double threshold) {
  std::size_t count = 0;
  for (std::size_t i : pool)
    if (std::abs(n.dot(points[i]) - d) < threshold) ++count;
  return count;
}

/// A different seed for each plane of the extraction (a splitmix64 step).
std::uint64_t mix(std::uint64_t seed, std::uint64_t k) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (k + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

std::string RansacPlaneOptions::validate() const {
  if (!std::isfinite(threshold_m) || !(threshold_m > 0))
    return "RansacPlaneOptions.threshold_m must be finite and > 0";
  if (iterations < 1) return "RansacPlaneOptions.iterations must be >= 1";
  if (min_inliers < 3) return "RansacPlaneOptions.min_inliers must be >= 3";
  if (max_planes < 1) return "RansacPlaneOptions.max_planes must be >= 1";
  return {};
}

PlaneFit fit_plane(const std::vector<Eigen::Vector3d>& points,
                   const std::vector<std::size_t>& indices) {
  std::vector<std::size_t> all;
  const std::vector<std::size_t>* idx = &indices;
  if (indices.empty()) {
    all.resize(points.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    idx = &all;
  }
  if (idx->size() < 3) throw std::invalid_argument("fit_plane needs at least 3 points");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i : *idx) mean += points.at(i);
  mean /= static_cast<double>(idx->size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (std::size_t i : *idx) {
    const Eigen::Vector3d q = points[i] - mean;
    scatter += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  PlaneFit fit;
  fit.normal = eig.eigenvectors().col(0).normalized();  // smallest eigenvalue first
  fit.offset = fit.normal.dot(mean);
  fit.inliers = *idx;
  double se = 0;
  for (std::size_t i : *idx) {
    const double r = fit.normal.dot(points[i]) - fit.offset;
    se += r * r;
  }
  fit.rms_m = std::sqrt(se / static_cast<double>(idx->size()));
  return fit;
}

std::optional<PlaneFit> ransac_plane(const std::vector<Eigen::Vector3d>& points,
                                     const std::vector<std::size_t>& indices,
                                     const RansacPlaneOptions& options) {
  const std::string problem = options.validate();
  if (!problem.empty()) throw std::invalid_argument(problem);
  std::vector<std::size_t> pool = indices;
  if (pool.empty()) {
    pool.resize(points.size());
    for (std::size_t i = 0; i < pool.size(); ++i) pool[i] = i;
  }
  if (pool.size() < options.min_inliers || pool.size() < 3) return std::nullopt;
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<std::size_t> pick(0, pool.size() - 1);
  std::size_t best_count = 0;
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0;
  for (int it = 0; it < options.iterations; ++it) {
    const std::size_t a = pick(rng), b = pick(rng), c = pick(rng);
    if (a == b || b == c || a == c) continue;
    const Eigen::Vector3d& p = points[pool[a]];
    const Eigen::Vector3d n = (points[pool[b]] - p).cross(points[pool[c]] - p);
    const double len = n.norm();
    if (!(len > 1e-12)) continue;  // collinear sample
    const Eigen::Vector3d u = n / len;
    const std::size_t count = count_supporters(points, pool, u, u.dot(p), options.threshold_m);
    if (count > best_count) {
      best_count = count;
      best_n = u;
      best_d = u.dot(p);
    }
  }
  if (best_count < options.min_inliers || best_count < 3) return std::nullopt;
  // Refine: least squares to the supporters, then the supporters of the refined plane.
  std::vector<std::size_t> in = supporters(points, pool, best_n, best_d, options.threshold_m);
  PlaneFit fit = fit_plane(points, in);
  for (int round = 0; round < 2; ++round) {
    std::vector<std::size_t> again =
        supporters(points, pool, fit.normal, fit.offset, options.threshold_m);
    if (again.size() < 3 || again == fit.inliers) break;
    fit = fit_plane(points, again);
  }
  if (fit.inliers.size() < options.min_inliers) return std::nullopt;
  return fit;
}

std::vector<PlaneFit> extract_planes(const std::vector<Eigen::Vector3d>& points,
                                     const RansacPlaneOptions& options) {
  const std::string problem = options.validate();
  if (!problem.empty()) throw std::invalid_argument(problem);
  std::vector<std::size_t> remaining(points.size());
  for (std::size_t i = 0; i < remaining.size(); ++i) remaining[i] = i;
  std::vector<PlaneFit> planes;
  std::vector<char> taken(points.size(), 0);
  while (static_cast<int>(planes.size()) < options.max_planes &&
         remaining.size() >= options.min_inliers && remaining.size() >= 3) {
    RansacPlaneOptions o = options;
    o.seed = mix(options.seed, planes.size());
    std::optional<PlaneFit> fit = ransac_plane(points, remaining, o);
    if (!fit) break;
    for (std::size_t i : fit->inliers) taken[i] = 1;
    std::vector<std::size_t> rest;
    rest.reserve(remaining.size() - fit->inliers.size());
    for (std::size_t i : remaining)
      if (!taken[i]) rest.push_back(i);
    remaining.swap(rest);
    planes.push_back(std::move(*fit));
  }
  return planes;
}

}  // namespace chronoscan::calib
