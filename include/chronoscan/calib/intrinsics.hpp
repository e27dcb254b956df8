// Intrinsic calibration from chessboard images with OpenCV (Zhang's method:
// cv::findChessboardCorners, cv::cornerSubPix, cv::calibrateCamera), reporting the RMS
// reprojection error and each image's error, as `chronoscan calib intrinsics` does.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "chronoscan/calib/chessboard.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/common/log.hpp"

namespace chronoscan::calib {

struct IntrinsicsOptions {
  ChessboardSpec board;
  bool fix_k3 = true;             ///< keep k3 = 0 (OpenCV's CALIB_FIX_K3), as most rigs do
  bool fix_tangential = false;    ///< keep p1 = p2 = 0 (CALIB_ZERO_TANGENT_DIST)
  bool fix_aspect_ratio = false;  ///< fx = fy (CALIB_FIX_ASPECT_RATIO; left_intrinsics.yml's)
  std::size_t min_images = 3;     ///< boards found, at least (>= 2)
  int subpix_half_window_px = 5;  ///< cv::cornerSubPix window: (2 h + 1)^2 pixels, 1 .. 30

  std::string validate() const;  ///< empty, or names the field
};

struct IntrinsicsImage {
  std::string name;    ///< the path as given
  bool found = false;  ///< the board's corners were found
  double rms_px = 0;   ///< this image's reprojection RMS (found images only)
  std::vector<Vec2> corners_px;
};

struct IntrinsicsResult {
  bool ok = false;
  std::string message;   ///< why not, when !ok
  ChessboardSpec board;  ///< the options' board
  camera::CameraModel camera;
  double rms_px = 0;                    ///< over every found corner (OpenCV's returned RMS)
  std::vector<IntrinsicsImage> images;  ///< in the order given

  std::size_t boards_found() const;
};

/// Reads each image (PNG or JPEG, colour or grey); an unreadable image throws
/// std::runtime_error naming it, and so do images of different sizes (naming both). Boards
/// not found are reported per image; fewer than min_images found is !ok, as is a fit that
/// gives no usable camera. Throws std::invalid_argument for invalid options.
IntrinsicsResult calibrate_intrinsics(const std::vector<std::string>& image_paths,
                                      const IntrinsicsOptions& options,
                                      common::LogSink* log = nullptr);

/// The result as JSON text (K as a 3x3 list, dist, rms_px, per-image errors) + newline.
std::string intrinsics_json(const IntrinsicsResult& result);

}  // namespace chronoscan::calib
