// Rectification (thesis sec. 4.2.4: "first the image is rectified using the intrinsic
// calibration parameters of the camera", so that the target's edges are straight lines):
// the undistorted image with the same K and size. Each output pixel samples the distorted
// image bilinearly at distort_pixel() of its centre; output pixels whose source lies outside
// the image ([-0.5, width - 0.5) x [-0.5, height - 0.5), edge pixels extended to the border)
// are 0. Any channel count.
#pragma once

#include <vector>

#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::camera {

/// Where each rectified pixel samples the distorted image: computed once per camera and
/// shared by all its images.
struct RectifyMap {
  int width = 0, height = 0;    ///< pixels, of both images
  std::vector<float> source_x;  ///< per output pixel (row-major): distorted-image x, pixels;
  std::vector<float> source_y;  ///< NaN where the source is outside the image
};

/// Throws std::invalid_argument for an invalid camera (CameraModel::validate()).
RectifyMap make_rectify_map(const CameraModel& camera);
/// Throws std::invalid_argument if the image's size differs from the map's or the image is
/// inconsistent (depth::Image::validate()).
depth::Image apply(const RectifyMap& map, const depth::Image& distorted);
/// make_rectify_map + apply.
depth::Image rectify(const depth::Image& distorted, const CameraModel& camera);

}  // namespace chronoscan::camera
