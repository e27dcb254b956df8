// Hoppe's signed distance function from tangent planes (thesis sec. 2.4-2.5): the
// perpendicular distance to the tangent plane whose centre is nearest (Eq. 2.4), undefined
// beyond the rho-density + delta-noise cutoff of sec. 2.5.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct SdfOptions {
  double rho = 0;      ///< rho-density (m), sec. 2.5; 0 = take DensityNoise::rho
  double delta = 0;    ///< delta-noise (m), sec. 2.5; 0 = take DensityNoise::delta
  bool cutoff = true;  ///< undefined where the projection of q onto the nearest plane is
                       ///< >= rho + delta from its centre (sec. 2.5); off reproduces the
                       ///< honeycomb of Fig. 2.11
  /// Empty if rho and delta are finite and >= 0; otherwise a message.
  std::string validate() const;
};

/// rho-density and delta-noise of a set of tangent planes (sec. 2.5), in metres.
struct DensityNoise {
  double rho = 0;
  double delta = 0;
};

/// Estimates rho and delta from the data (sec. 2.5).
///
/// rho: by definition every sphere of radius rho centred on S holds a sample, i.e. rho is
/// the covering radius of the samples on S: the largest distance from a point of S to its
/// nearest sample, reached at the vertices of the samples' Voronoi cells restricted to S.
/// Those vertices lie about one neighbour spacing from a sample: for a square lattice of
/// spacing s the covering radius is s/sqrt(2) and a sample's 4th nearest neighbour is at s;
/// for a hexagonal one s/sqrt(3) and s; for uniform random sampling of density L the 95 %
/// quantile of the empty-disc radius is 0.98/sqrt(L) and of the 4th neighbour distance
/// 1.57/sqrt(L). The estimate is therefore the 95 % quantile over centres of the distance to
/// the 4th nearest other centre: an upper bound of the covering radius by a factor 1.4-1.7
/// on these samplings, which errs on the safe side (an underestimate cuts holes into the
/// surface between samples; an overestimate only widens the cutoff).
///
/// delta: by definition |e_i| <= delta for the noise e_i of every raw sample. Only the
/// component along the normal is observable (tangential noise is indistinguishable from
/// sampling) and only it moves the zero set, so the estimate is the 95 % quantile over the
/// raw samples x of |(x - o_j) . n_j| with o_j the centre nearest to x (centre_tree must
/// index `centres`). For Gaussian noise of standard deviation sigma along the normal this is
/// about 1.96 sigma. 0 if `points` is empty. The 95 % quantiles (rather than maxima) keep
/// single outliers from setting either quantity.
///
/// Throws std::invalid_argument if centres is empty, the sizes of centres and normals or
/// of centres and the tree differ.
DensityNoise estimate_density_noise(const std::vector<Vec3>& centres,
                                    const std::vector<Vec3>& normals,
                                    const std::vector<Vec3>& points, const KdTree& centre_tree,
                                    unsigned threads = 0);

/// f(q) = (q - o_i) . n_i for the tangent plane whose centre o_i is nearest to q (Eq. 2.4);
/// positive in front of the surface (on the side the normals point to), negative behind.
/// Copies the planes and owns a kd-tree over the centres; cheap to copy (shared, immutable
/// state); evaluation is const and thread-safe.
class SignedDistance {
 public:
  /// Uses options.rho (options.delta) where > 0, else dn.rho (dn.delta). Throws
  /// std::invalid_argument if centres is empty, the sizes differ, a centre or normal is
  /// not finite, a normal is not of unit length (|1 - |n|| > 1e-6), options are invalid,
  /// dn holds a negative or non-finite value, or the cutoff is on and rho + delta <= 0.
  SignedDistance(const std::vector<Vec3>& centres, const std::vector<Vec3>& normals,
                 const SdfOptions& options, DensityNoise dn);

  /// Eq. (2.4), or nullopt where undefined (cutoff). `nearest`, if given, receives o_i's index.
  std::optional<double> operator()(const Vec3& q, std::uint32_t* nearest = nullptr) const;
  /// Batch form: values[j] = f(queries[j]), NaN where undefined.
  void evaluate(const Vec3* queries, std::size_t n, double* values) const;

  double rho() const;
  double delta() const;
  bool cutoff() const;
  double cutoff_radius() const { return rho() + delta(); }  ///< rho + delta
  std::size_t size() const;
  const std::vector<Vec3>& centres() const;
  const std::vector<Vec3>& normals() const;
  const KdTree& tree() const;

 private:
  struct State;
  std::shared_ptr<const State> s_;
};

}  // namespace chronoscan::cloud
