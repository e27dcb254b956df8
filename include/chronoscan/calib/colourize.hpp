// Colouring a laser point cloud from a camera image (thesis sec. 4.2.6, fig. 4.18): each
// point is moved into the camera frame by the extrinsics (eq. 4.10, X_C = R X_L + T),
// projected into the image and given the colour of the image there (bilinear).
#pragma once

#include <cstddef>

#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib {

struct ColourizeResult {
  cloud::PointCloud cloud;   ///< laser frame, every input attribute kept, colours set
  std::size_t coloured = 0;  ///< points that landed in the image
  std::size_t outside = 0;   ///< in front of the camera, but outside the image
  std::size_t behind = 0;    ///< Z_camera <= 0
};

/// The grey that points without a colour get when they are kept.
inline constexpr cloud::Rgb kUncolouredGrey{128, 128, 128};

/// `image` is RGB or grey, 0-255 (a grey pixel gives r = g = b), the camera's size. With
/// `rectified_image` the projection is the undistorted pinhole (camera::project_rectified),
/// else the full model with distortion (camera::project). Points behind the camera or outside
/// the image are dropped, or kept with kUncolouredGrey when `keep_uncoloured`. Throws
/// std::invalid_argument for an invalid camera, image, cloud or transform, or an image whose
/// size is not the camera's.
ColourizeResult colourize(const cloud::PointCloud& cloud_laser, const depth::Image& image,
                          const camera::CameraModel& camera, const Isometry3& T_camera_laser,
                          bool rectified_image, bool keep_uncoloured);

}  // namespace chronoscan::calib
