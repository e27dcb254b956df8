// k-nearest-neighbour and radius search in 3D (appendix B), on nanoflann's kd-tree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

/// Neighbour lists of every point, flat: point i's neighbours are
/// indices[i*k .. i*k + count[i]), nearest first, with their squared distances.
struct NeighbourGraph {
  std::size_t k = 0;
  std::vector<std::uint32_t> indices;
  std::vector<float> sq_dists;
  std::vector<std::uint32_t> count;  ///< < k only when the cloud has fewer than k + 1 points
  std::size_t size() const { return count.size(); }
  const std::uint32_t* neighbours(std::size_t i) const { return indices.data() + i * k; }
  const float* distances(std::size_t i) const { return sq_dists.data() + i * k; }
};

/// Point indices sorted by the Morton (Z-curve) code of their positions, ties by index.
/// Visiting queries in this order keeps consecutive kd-tree searches in the same nodes.
std::vector<std::uint32_t> morton_order(const std::vector<Vec3>& points);

class KdTree {
 public:
  /// Indexes `points`, which must outlive the tree and not change while it is used.
  /// Throws std::invalid_argument for more than 2^32 - 1 points or a leaf size of 0.
  explicit KdTree(const std::vector<Vec3>& points, std::size_t leaf_size = 16);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  std::size_t size() const;
  const std::vector<Vec3>& points() const;

  /// The k nearest points to q (fewer if the cloud is smaller), nearest first; returns
  /// how many were written. Equal distances are listed in index order; which of several
  /// points tied at the k-th distance are returned is unspecified. Thread-safe (const).
  std::size_t knn(const Vec3& q, std::size_t k, std::uint32_t* indices, double* sq_dists) const;
  void knn(const Vec3& q, std::size_t k, std::vector<std::uint32_t>* indices,
           std::vector<double>* sq_dists) const;
  /// The nearest point (size() must be > 0); its squared distance in *sq_dist if given.
  std::uint32_t nearest(const Vec3& q, double* sq_dist = nullptr) const;
  /// All points within `radius` of q (distance <= radius) as (index, squared distance),
  /// nearest first. Returns their number.
  std::size_t radius(const Vec3& q, double radius,
                     std::vector<std::pair<std::uint32_t, double>>* out) const;

  /// The k nearest other points of every indexed point, in parallel (0 = all cores).
  NeighbourGraph knn_graph(std::size_t k, unsigned threads = 0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::cloud
