// A dense range image as a coloured 3-D point cloud in the camera frame (x right, y down,
// z forward): pixel (u, v) with range r becomes r * ray(u, v), coloured by the image.
#pragma once

#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/depth/camera.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::depth {

/// Pixels whose range is unknown are skipped. The viewpoint of every point is the camera
/// centre (0, 0, 0). Throws std::invalid_argument when the sizes differ.
cloud::PointCloud range_to_cloud(const Image& range, const Image& image,
                                 const PinholeCamera& camera);

}  // namespace chronoscan::depth
