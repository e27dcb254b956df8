// Simulated scans of a known surface, for evaluation against ground truth: the samples a
// set of range sensors would return from a mesh, with their viewpoints and true normals.
#pragma once

#include <cstdint>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

struct ScanSimulationOptions {
  double noise_sigma = 0;      ///< Gaussian noise per coordinate, in model units
  std::uint64_t seed = 1;      ///< noise and viewpoint choices
  int depth_resolution = 512;  ///< z-buffer size per view for the visibility test, pixels
  double depth_tolerance = 0;  ///< visible if within this of the z-buffer; 0 = 0.5 % diagonal
};

struct SimulatedScan {
  PointCloud cloud;                ///< noisy samples with per-point viewpoints (cloud.viewpoints)
  std::vector<Vec3> true_normals;  ///< outward unit normal at each sample's true position
  std::vector<Vec3> true_points;   ///< the noiseless position of each sample
  std::vector<int> view;           ///< which viewpoint saw it
  std::size_t unseen = 0;          ///< vertices no viewpoint saw (not sampled)
};

/// Six viewpoints on the axes around the mesh, `distance` bounding-box diagonals from its
/// centre.
std::vector<Vec3> axis_viewpoints(const TriangleMesh& mesh, double distance = 1.5);

/// Samples the mesh's vertices: each vertex seen (facing and not occluded, by a
/// perspective z-buffer per viewpoint) from at least one viewpoint becomes one sample,
/// attributed to the viewpoint that sees it most head-on, with noise added.
SimulatedScan simulate_vertex_scan(const TriangleMesh& mesh, const std::vector<Vec3>& viewpoints,
                                   const ScanSimulationOptions& options);

}  // namespace chronoscan::cloud
