// Tangent-plane estimation (thesis sec. 2.3.1-2.3.2, 2.5.1, app. A): an orthogonal
// least-squares plane fit (PCA of the neighbourhood covariance) to the k nearest points of
// every sample, giving the plane centre o_i, an unoriented unit normal n_i and the surface
// variation sigma_k (eq. 2.1), with optional adaptive growth of k and outlier flags.
// Orientation is a separate step: see orientation.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct NormalOptions {
  std::size_t k = 30;      ///< neighbourhood size, points, the sample itself included (sec. 2.3.1)
  bool adaptive = false;   ///< grow k while the fit is poorly conditioned (sec. 2.3.2)
  std::size_t k_max = 60;  ///< adaptive: largest neighbourhood, points
  std::size_t k_step = 8;  ///< adaptive: growth per step, points
  double max_variation = 0.05;  ///< adaptive: target surface variation sigma_k (eq. 2.1), [0, 1/3]
  std::size_t patience = 4;     ///< adaptive: stop after sigma_k rose this many steps running,
                                ///< keeping the k with the smallest sigma_k seen; 1 = the
                                ///< thesis (stop at the first rise), which noise stops early
  bool drop_outliers = false;   ///< keep_mask() drops status 1 and 2 points (sec. 2.5.1)
  double max_centroid_offset = 2.0;  ///< status 2 when |x_i - o_i| > this many RMS radii
                                     ///< of the neighbourhood about o_i (sec. 2.5.1)
  double min_sight_cos = -0.5;       ///< with viewpoints: a neighbour x_j is left out of
                                     ///< the fit of x_i when s_i . s_j < this, s = unit
                                     ///< direction from the point to its sensor (the far
                                     ///< side of a thin part); -1 = never, in [-1, 1]
  std::size_t sight_overfetch = 2;   ///< with viewpoints: query this many times k (or k_max)
                                     ///< neighbours, so that k remain after the sight test
  unsigned threads = 0;              ///< 0 = all cores

  /// Empty when usable; otherwise a message naming the first bad field.
  std::string validate() const;
};

/// Status codes of TangentPlanes::status.
enum TangentPlaneStatus : std::uint8_t {
  kPlaneOk = 0,          ///< well-conditioned fit (or adaptive growth stopped by curvature)
  kPlaneNeedsMoreK = 1,  ///< adaptive only: sigma_k > max_variation even at k_max
  kPlaneOutlier = 2,     ///< the sample is far from its neighbourhood centroid
  kPlaneDegenerate = 3,  ///< fewer than 3 points, or all neighbours coincident / collinear
};

/// One tangent plane Tp(x_i) per input point, in input order.
struct TangentPlanes {
  std::vector<Vec3> centres;          ///< o_i: centroid of the neighbourhood used
  std::vector<Vec3> normals;          ///< unit, unoriented until orient_normals; never NaN
  std::vector<float> variation;       ///< sigma_k = l0 / (l0 + l1 + l2), eq. (2.1); 1/3 if
                                      ///< all neighbours coincide
  std::vector<std::uint16_t> k_used;  ///< neighbourhood size of the fit kept
  std::vector<std::uint8_t> status;   ///< TangentPlaneStatus: 0 ok, 1 needs more than
                                      ///< k_max, 2 far from centroid, 3 too few / degenerate
  std::size_t dropped = 0;            ///< points keep_mask() removes
  bool drop_outliers = false;         ///< copied from the options: keep_mask() removes status
                                      ///< 1 and 2 as well as 3
  std::size_t size() const { return centres.size(); }
};

/// Fits a tangent plane to every point of `points`, whose neighbours are found in `tree`
/// (built over the same vector). For each point the k_max (adaptive) or k nearest points
/// are queried once; adaptive mode evaluates prefixes of that list k, k + k_step, ...
/// Throws std::invalid_argument if options.validate() is not empty, if the tree indexes
/// a different number of points, or for more than 65535 neighbours.
TangentPlanes estimate_tangent_planes(const std::vector<Vec3>& points, const KdTree& tree,
                                      const NormalOptions& options);

/// The same with the sensor positions: `viewpoints` is empty, one for every point, or one
/// per point (v_i; non-finite or at the point = unknown, such a point passes every test).
/// Neighbourhoods then hold only points seen from the same side of the surface
/// (options.min_sight_cos): two sides of a part thinner than the neighbourhood, scanned
/// from opposite sides, no longer share one plane fit whose normal lies along the part
/// instead of across it. Not in the thesis, which fits planes to positions only (sec. 2.3.1).
/// Throws as above, and for a viewpoints size other than 0, 1 or points.size().
TangentPlanes estimate_tangent_planes(const std::vector<Vec3>& points, const KdTree& tree,
                                      const NormalOptions& options,
                                      const std::vector<Vec3>& viewpoints);

/// Which points to keep: status 0 always, status 3 never, status 1 and 2 unless the planes
/// were estimated with drop_outliers. Its false count equals planes.dropped.
std::vector<bool> keep_mask(const TangentPlanes& planes);

}  // namespace chronoscan::cloud
