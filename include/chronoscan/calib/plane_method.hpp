// The peer: plane-correspondence extrinsics with a chessboard (Zhang and Pless 2004; what
// Autoware's and ACFR's camera-lidar tools implement). Each pose gives the board's plane in
// the camera frame (from its detected corners by solvePnP) and the laser points on the board
// (RANSAC in a crop box); R, T make every laser point lie on the camera's plane:
//   n_c . (R x_L + T) = d_c.
// Initialised in closed form (normals by SVD, translation by least squares) or from a rough
// guess, then refined by Levenberg-Marquardt on the point-to-plane distances.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "chronoscan/calib/chessboard.hpp"
#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/target_laser.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib {

/// The board seen by the camera: its plane n . X = d in the camera frame (n towards the
/// camera) and the pose found by solvePnP.
struct BoardInImage {
  bool ok = false;
  std::string message;
  Vec3 normal_camera{0, 0, -1};
  double offset_m = 0;
  Isometry3 T_camera_board = Isometry3::Identity();
  double reprojection_rms_px = 0;
};
/// Finds the chessboard (cv::findChessboardCorners + cornerSubPix) in a *distorted* RGB or
/// grey image and solves its pose with the full camera model.
BoardInImage locate_board_in_image(const depth::Image& image, const camera::CameraModel& camera,
                                   const ChessboardSpec& board);

/// The board seen by the laser: the RANSAC plane of the points in the crop box.
struct BoardInLaser {
  bool ok = false;
  std::string message;
  Vec3 normal_laser{0, 0, 1};
  double offset_m = 0;
  std::vector<Vec3> points;  ///< the plane's inliers
};
BoardInLaser locate_board_in_laser(const cloud::PointCloud& cloud_laser, const CropBox& crop,
                                   const RansacPlaneOptions& ransac);

struct PlaneObservation {
  Vec3 normal_camera;   ///< unit
  double offset_m = 0;  ///< n . X_camera = offset
  std::vector<Vec3> points_laser;
};

struct PlaneMethodOptions {
  std::optional<Isometry3> initial_T_camera_laser;  ///< none = closed-form initialisation
  int max_iterations = 200;
  std::string validate() const;
};

struct PlaneMethodResult {
  bool converged = false;
  std::string message;
  Isometry3 T_camera_laser = Isometry3::Identity();
  Matrix6 covariance = Matrix6::Zero();  ///< same parametrisation as ExtrinsicsResult
  double rms_m = 0;                      ///< point-to-plane residual RMS
  int iterations = 0;
};

/// Needs >= 3 observations with normals spanning all three directions (no two of them
/// parallel and not all in one pencil) and >= 3 laser points each; otherwise !converged +
/// message. Throws std::invalid_argument for invalid options. The residual sigma is
/// sqrt(sum r^2 / (N - 6)) over the N laser points.
PlaneMethodResult solve_plane_extrinsics(const std::vector<PlaneObservation>& observations,
                                         const PlaneMethodOptions& options);

/// The closed-form initialisation alone (after Zhang and Pless; Unnikrishnan and Hebert): the
/// laser plane of each observation by least squares, its normal turned towards the laser's
/// origin (both sensors see the board's front); R aligns the laser normals with the camera's
/// (Kabsch, by SVD); T from the least squares of n_c . T = d_c - n_c . R c_l over the laser
/// points' centroids c_l. converged = false + message for the degenerate cases above; rms_m is
/// the point-to-plane RMS at the closed form; covariance stays zero.
PlaneMethodResult plane_closed_form(const std::vector<PlaneObservation>& observations);

}  // namespace chronoscan::calib
