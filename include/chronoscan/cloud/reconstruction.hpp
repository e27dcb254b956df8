// The whole Hoppe pipeline as the thesis extends it (ch. 2): tangent planes with adaptive
// neighbourhoods, consistent orientation with viewpoint pseudo-nodes, the signed distance
// with the rho + delta cut-off, and marching cubes.
#pragma once

#include <functional>
#include <string>

#include "chronoscan/cloud/marching_cubes.hpp"
#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/cloud/orientation.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/cloud/signed_distance.hpp"

namespace chronoscan::cloud {

struct ReconstructionOptions {
  NormalOptions normals;
  OrientOptions orientation;
  SdfOptions sdf;
  MarchingCubesOptions marching_cubes;
  /// Use the cloud's own normals (as given, assumed oriented) instead of estimating them;
  /// the tangent-plane centres are then the points themselves.
  bool use_input_normals = false;
  std::string validate() const;
};

struct ReconstructionResult {
  TriangleMesh mesh;
  TangentPlanes planes;  ///< centres and oriented normals actually used
  OrientSummary orientation;
  DensityNoise density_noise;  ///< rho and delta used
  MarchingCubesSummary marching_cubes;
  double seconds_normals = 0, seconds_orientation = 0, seconds_mesh = 0;
};

/// Runs the pipeline. `progress` (optional) is called with a stage name before each stage.
/// Throws std::invalid_argument for invalid options or a cloud that does not validate,
/// and for use_input_normals without normals.
ReconstructionResult reconstruct_surface(
    const PointCloud& cloud, const ReconstructionOptions& options,
    const std::function<void(const std::string&)>& progress = {});

}  // namespace chronoscan::cloud
