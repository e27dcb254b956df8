// Pictures of point clouds as PNG bytes (orthographic splats, z-buffered, coloured by
// height), for `chronoscan laser cloud --png` and the demo. No GPU, no display.
#pragma once

#include <string>
#include <vector>

#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::plot {

struct PointRenderOptions {
  int width = 900;                          ///< pixels
  int height = 600;                         ///< pixels
  cloud::Vec3 view_dir{0.55, 0.75, -0.35};  ///< camera looks along this direction
  cloud::Vec3 up{0, 0, 1};                  ///< up in the picture
  int splat = 1;                            ///< half size of each point's square, pixels
  double fill = 0.92;                       ///< fraction of the picture the points span
  /// Fixed extent (min/max of the projected picture coordinates, metres) so that several
  /// pictures share one scale; all zero = fit the points.
  double u_min = 0, u_max = 0, v_min = 0, v_max = 0;
};

/// Throws std::invalid_argument for an empty cloud or a non-positive size.
std::string render_points_png(const std::vector<cloud::Vec3>& points,
                              const PointRenderOptions& options = {});

}  // namespace chronoscan::plot
