// Comparing reconstructed surfaces: area-weighted sampling of meshes, symmetric Chamfer
// and Hausdorff distances and normal errors between two sampled surfaces.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct SurfaceComparison {
  double chamfer_mean = 0;  ///< symmetric: mean of the two directed mean distances (m)
  double hausdorff = 0;     ///< max of the two directed maxima (m)
  double a_to_b_mean = 0, b_to_a_mean = 0;  ///< mean distance from a sample to the other set (m)
  double a_to_b_max = 0, b_to_a_max = 0;    ///< directed Hausdorff distances (m)
  double a_to_b_p95 = 0;                    ///< 95 % quantile of the a-to-b distances (m)
  /// Median over the nearest-neighbour pairs of both directions whose two points have
  /// normals of the signed (orientation-sensitive) angle between the normals, in degrees
  /// [0, 180]: a flipped normal counts 180. Empty if no pair has both normals.
  std::optional<double> normal_error_median_deg;
  /// The same, orientation ignored (angle between the lines, [0, 90]).
  std::optional<double> normal_error_unsigned_median_deg;
  std::size_t samples_a = 0, samples_b = 0;
};

/// n points on the mesh, area-weighted (uniform over its surface), reproducible for a seed
/// (std::mt19937_64 with an explicit conversion to [0, 1)). With `normals`, the unit face
/// normal (counter-clockwise orientation) of each point's triangle. Throws
/// std::invalid_argument if the mesh is invalid or n > 0 and its area is 0.
std::vector<Vec3> sample_surface(const TriangleMesh& mesh, std::size_t n, std::uint64_t seed,
                                 std::vector<Vec3>* normals = nullptr);

/// Nearest-neighbour distances both ways (kd-trees, in parallel). A normals array is empty
/// or one per point. Throws std::invalid_argument for an empty point set or a normals array
/// of the wrong size.
SurfaceComparison compare_surfaces(const std::vector<Vec3>& points_a,
                                   const std::vector<Vec3>& normals_a,
                                   const std::vector<Vec3>& points_b,
                                   const std::vector<Vec3>& normals_b, unsigned threads = 0);

/// Exact Euclidean distance from q to the nearest point of the mesh's triangles (brute
/// force, O(triangles)); +infinity for a mesh without triangles. For tests and small meshes.
double point_to_mesh_distance(const Vec3& q, const TriangleMesh& mesh);

/// Exact distance from q to triangle (a, b, c) (degenerate triangles included).
double point_to_triangle_distance(const Vec3& q, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace chronoscan::cloud
