// Intrinsic calibration from chessboard images (Zhang's method, as OpenCV implements it):
// corners by cv::findChessboardCorners + cv::cornerSubPix, the camera by cv::calibrateCamera,
// each image's error by cv::projectPoints. The camera that the thesis's extrinsic calibration
// (sec. 4.2.4) rectifies its images with.
#include "chronoscan/calib/intrinsics.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "chronoscan/depth/image_io.hpp"

namespace chronoscan::calib {

namespace {

/// A 0-255 float image (grey or RGB) as 8-bit grey.
cv::Mat to_grey_u8(const depth::Image& image) {
  const depth::Image grey = depth::to_grey(image);
  cv::Mat out(grey.height, grey.width, CV_8UC1);
  for (int y = 0; y < grey.height; ++y) {
    auto* row = out.ptr<unsigned char>(y);
    for (int x = 0; x < grey.width; ++x) {
      const float v = grey.at(x, y);
      row[x] = static_cast<unsigned char>(
          std::lround(std::isfinite(v) ? std::clamp(v, 0.f, 255.f) : 0.f));
    }
  }
  return out;
}

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

/// The calibration's state, stage by stage: detect (every image), fit, score.
struct Calibration {
  const IntrinsicsOptions& options;
  common::LogSink* log;
  IntrinsicsResult result;
  cv::Size image_size{0, 0};
  std::string first_name;  ///< the image that set image_size
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::size_t> found_index;  ///< result.images index of each found board
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;

  void detect(const std::string& path, std::size_t i, std::size_t n);
  bool fit();
  void score();
};

void Calibration::detect(const std::string& path, std::size_t i, std::size_t n) {
  const cv::Mat grey = to_grey_u8(depth::read_image(path));  // throws naming the file
  if (image_size.width == 0) {
    image_size = grey.size();
    first_name = path;
  } else if (grey.size() != image_size) {
    throw std::runtime_error(path + ": image is " + size_text(grey.size()) + " pixels but " +
                             first_name + " is " + size_text(image_size) +
                             " (all images must come from one camera at one size)");
  }
  IntrinsicsImage im;
  im.name = path;
  const cv::Size pattern(options.board.cols, options.board.rows);
  std::vector<cv::Point2f> corners;
  im.found = cv::findChessboardCorners(grey, pattern, corners,
                                       cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (im.found) {
    const int h = options.subpix_half_window_px;
    cv::cornerSubPix(grey, corners, cv::Size(h, h), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-3));
    for (const auto& c : corners) im.corners_px.emplace_back(c.x, c.y);
    std::vector<cv::Point3f> object;
    for (const Vec3& p : board_points(options.board)) {
      object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()));
    }
    object_points.push_back(std::move(object));
    image_points.push_back(std::move(corners));
    found_index.push_back(result.images.size());
  }
  if (!im.found) common::note(log, path + ": no " + size_text(pattern) + " board found");
  result.images.push_back(std::move(im));
  common::progress(log, "chessboard images", i + 1, n);
}

bool Calibration::fit() {
  if (object_points.size() < options.min_images) {
    result.message = std::to_string(object_points.size()) + " of " +
                     std::to_string(result.images.size()) + " images show a " +
                     std::to_string(options.board.cols) + "x" + std::to_string(options.board.rows) +
                     " board; IntrinsicsOptions.min_images is " +
                     std::to_string(options.min_images);
    return false;
  }
  int flags = 0;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;  // ratio of K's fx / fy
  K = cv::Mat::eye(3, 3, CV_64F);
  dist = cv::Mat::zeros(5, 1, CV_64F);
  try {
    result.rms_px =
        cv::calibrateCamera(object_points, image_points, image_size, K, dist, rvecs, tvecs, flags);
  } catch (const cv::Exception& e) {
    result.message = std::string("cv::calibrateCamera failed: ") + e.what();
    return false;
  }
  camera::CameraModel& cam = result.camera;
  cam.width = image_size.width;
  cam.height = image_size.height;
  cam.fx = K.at<double>(0, 0);
  cam.fy = K.at<double>(1, 1);
  cam.cx = K.at<double>(0, 2);
  cam.cy = K.at<double>(1, 2);
  cam.dist = {dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3),
              dist.at<double>(4)};
  if (const std::string m = cam.validate(); !m.empty() || !std::isfinite(result.rms_px)) {
    result.message = "the fit gave no usable camera (" + (m.empty() ? "RMS not finite" : m) +
                     "); are the boards seen from varied angles?";
    return false;
  }
  return true;
}

void Calibration::score() {
  for (std::size_t b = 0; b < object_points.size(); ++b) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[b], rvecs[b], tvecs[b], K, dist, projected);
    double sum_sq = 0;
    for (std::size_t j = 0; j < projected.size(); ++j) {
      const cv::Point2f d = projected[j] - image_points[b][j];
      sum_sq += static_cast<double>(d.x) * d.x + static_cast<double>(d.y) * d.y;
    }
    result.images[found_index[b]].rms_px = std::sqrt(sum_sq / projected.size());
  }
}

}  // namespace

std::string IntrinsicsOptions::validate() const {
  if (std::string m = board.validate(); !m.empty()) return "IntrinsicsOptions.board: " + m;
  if (min_images < 2) return "IntrinsicsOptions.min_images must be >= 2";
  if (subpix_half_window_px < 1 || subpix_half_window_px > 30) {
    return "IntrinsicsOptions.subpix_half_window_px must be in 1 .. 30";
  }
  return "";
}

std::size_t IntrinsicsResult::boards_found() const {
  std::size_t n = 0;
  for (const auto& im : images) n += im.found ? 1 : 0;
  return n;
}

IntrinsicsResult calibrate_intrinsics(const std::vector<std::string>& image_paths,
                                      const IntrinsicsOptions& options, common::LogSink* log) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  Calibration c{options, log, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}};
  c.result.board = options.board;
  for (std::size_t i = 0; i < image_paths.size(); ++i)
    c.detect(image_paths[i], i, image_paths.size());
  c.result.ok = c.fit();
  if (c.result.ok) c.score();
  return c.result;
}

std::string intrinsics_json(const IntrinsicsResult& result) {
  using nlohmann::json;
  const camera::CameraModel& c = result.camera;
  const camera::Distortion& d = c.dist;
  json j;
  j["ok"] = result.ok;
  if (!result.ok) j["message"] = result.message;
  j["K"] = json::array({json::array({c.fx, 0.0, c.cx}), json::array({0.0, c.fy, c.cy}),
                        json::array({0.0, 0.0, 1.0})});
  j["dist"] = json::array({d.k1, d.k2, d.p1, d.p2, d.k3});
  j["rms_px"] = result.rms_px;
  j["image_width"] = c.width;
  j["image_height"] = c.height;
  j["board"] = {{"cols", result.board.cols},
                {"rows", result.board.rows},
                {"square_m", result.board.square_m}};
  j["images"] = json::array();
  for (const auto& im : result.images) {
    json e{{"name", im.name}, {"found", im.found}};
    e["rms_px"] = im.found && result.ok ? json(im.rms_px) : json(nullptr);
    j["images"].push_back(std::move(e));
  }
  j["boards_found"] = result.boards_found();
  return j.dump(2) + "\n";
}

}  // namespace chronoscan::calib
