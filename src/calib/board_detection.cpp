// The peer's observations (Zhang and Pless 2004): the chessboard's plane in the camera frame
// from its detected corners (OpenCV: findChessboardCorners, cornerSubPix, solvePnP with the
// full camera model) and its plane in the laser frame (RANSAC in the user's crop box, then
// least squares on the inliers).
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "chronoscan/calib/plane_method.hpp"
#include "pose_covariance.hpp"

namespace chronoscan::calib {

namespace {

// 0-255 float grey or RGB -> 8-bit grey, rounded and clamped.
cv::Mat to_grey_8u(const depth::Image& image) {
  const depth::Image grey = image.channels == 1 ? image : depth::to_grey(image);
  cv::Mat out(grey.height, grey.width, CV_8UC1);
  for (int y = 0; y < grey.height; ++y) {
    auto* row = out.ptr<unsigned char>(y);
    for (int x = 0; x < grey.width; ++x) {
      const float v = grey.at(x, y);
      row[x] =
          static_cast<unsigned char>(std::isfinite(v) ? std::clamp(std::lround(v), 0L, 255L) : 0L);
    }
  }
  return out;
}

// cornerSubPix's half window: below half the smallest corner spacing, 2 .. 11 pixels.
int subpixel_half_window(const std::vector<cv::Point2f>& corners, const ChessboardSpec& board) {
  double spacing = 1e9;
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c + 1 < board.cols; ++c) {
      const std::size_t i = static_cast<std::size_t>(r * board.cols + c);
      spacing = std::min(spacing, static_cast<double>(cv::norm(corners[i] - corners[i + 1])));
    }
  }
  return std::clamp(static_cast<int>(0.4 * spacing), 2, 11);
}

}  // namespace

BoardInImage locate_board_in_image(const depth::Image& image, const camera::CameraModel& camera,
                                   const ChessboardSpec& board) {
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = board.validate(); !why.empty()) throw std::invalid_argument(why);
  BoardInImage out;
  if (const std::string why = image.validate(); !why.empty() || image.empty()) {
    out.message = "unusable image: " + (why.empty() ? std::string("empty") : why);
    return out;
  }
  if (image.width != camera.width || image.height != camera.height) {
    out.message = "image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                  " but the camera model is " + std::to_string(camera.width) + "x" +
                  std::to_string(camera.height);
    return out;
  }
  const cv::Mat grey = to_grey_8u(image);
  const cv::Size pattern(board.cols, board.rows);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(grey, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    out.message = "no " + std::to_string(board.cols) + "x" + std::to_string(board.rows) +
                  " chessboard found in the image";
    return out;
  }
  const int half = subpixel_half_window(corners, board);
  cv::cornerSubPix(grey, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  std::vector<cv::Point3f> object;
  for (const Vec3& p : board_points(board)) {
    object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
  }
  const cv::Matx33d K(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(camera.dist.k1, camera.dist.k2, camera.dist.p1, camera.dist.p2,
                                camera.dist.k3);
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, corners, K, dist, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) {
    out.message = "solvePnP failed on the detected chessboard corners";
    return out;
  }
  std::vector<cv::Point2f> projected;
  cv::projectPoints(object, rvec, tvec, K, dist, projected);
  double sum_sq = 0;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const cv::Point2f d = corners[i] - projected[i];
    sum_sq += static_cast<double>(d.dot(d));
  }
  out.reprojection_rms_px = std::sqrt(sum_sq / static_cast<double>(corners.size()));
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.T_camera_board.linear()(r, c) = R(r, c);
    out.T_camera_board.translation()(r) = tvec.at<double>(r);
  }
  // The board's z points into the board; its plane's normal towards the camera is -z.
  const Vec3 origin = out.T_camera_board.translation();
  Vec3 normal = -out.T_camera_board.linear().col(2);
  if (normal.dot(origin) > 0) normal = -normal;  // the camera (0) on the normal's side
  out.normal_camera = normal;
  out.offset_m = normal.dot(origin);
  if (!out.T_camera_board.matrix().allFinite() || !(origin.z() > 0)) {
    out.message = "solvePnP gave a board pose that is not in front of the camera";
    return out;
  }
  out.ok = true;
  return out;
}

BoardInLaser locate_board_in_laser(const cloud::PointCloud& cloud_laser, const CropBox& crop,
                                   const RansacPlaneOptions& ransac) {
  if (const std::string why = ransac.validate(); !why.empty()) throw std::invalid_argument(why);
  BoardInLaser out;
  std::vector<std::size_t> inside;
  for (std::size_t i = 0; i < cloud_laser.points.size(); ++i) {
    if (cloud_laser.points[i].allFinite() && crop.contains(cloud_laser.points[i])) {
      inside.push_back(i);
    }
  }
  if (inside.size() < std::max<std::size_t>(3, ransac.min_inliers)) {
    out.message = "crop box holds " + std::to_string(inside.size()) + " points (need >= " +
                  std::to_string(std::max<std::size_t>(3, ransac.min_inliers)) + ")";
    return out;
  }
  const auto plane = ransac_plane(cloud_laser.points, inside, ransac);
  if (!plane) {
    out.message = "no plane in the crop box has " + std::to_string(ransac.min_inliers) +
                  " supporters within " + std::to_string(ransac.threshold_m) + " m";
    return out;
  }
  const PlaneFit refit = fit_plane(cloud_laser.points, plane->inliers);  // least squares
  out.normal_laser = refit.normal;
  out.offset_m = refit.offset;
  if (out.offset_m > 0) {  // n towards the laser at the origin: n . x = d < 0
    out.normal_laser = -out.normal_laser;
    out.offset_m = -out.offset_m;
  }
  out.points.reserve(refit.inliers.size());
  for (std::size_t i : refit.inliers) out.points.push_back(cloud_laser.points[i]);
  out.ok = true;
  return out;
}

}  // namespace chronoscan::calib
