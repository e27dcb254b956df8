// Test support: chessboard images seen by a known camera (with distortion), rendered by
// tracing each sub-pixel sample's ray to the board plane: an oracle independent of
// camera::render for the intrinsic calibration's tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "chronoscan/calib/chessboard.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib::test {

namespace cc = chronoscan::calib;
namespace cam = chronoscan::camera;
using chronoscan::depth::Image;

/// A pose of the board in front of the camera: tilts about x and y, a roll, and where the
/// board's centre lands (camera frame, metres).
struct BoardView {
  double tilt_x_rad, tilt_y_rad, roll_rad;
  cc::Vec3 centre_camera;
};

/// Renders chessboard images by tracing each sub-pixel sample's ray (camera::pixel_ray, so
/// with the camera's distortion) to the board plane: `ss` x `ss` samples per pixel, then
/// Gaussian noise of `noise_sigma` grey levels. The rays depend on the camera only and are
/// traced once for every view.
class BoardRenderer {
 public:
  BoardRenderer(const cam::CameraModel& camera, const cc::ChessboardSpec& board, int ss)
      : camera_(camera), board_(board), ss_(ss) {
    rays_.reserve(static_cast<std::size_t>(camera.width) * camera.height * ss * ss);
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        for (int j = 0; j < ss; ++j) {
          for (int i = 0; i < ss; ++i) {
            const cc::Vec2 px(x - 0.5 + (i + 0.5) / ss, y - 0.5 + (j + 0.5) / ss);
            rays_.push_back(cam::pixel_ray(camera, px));
          }
        }
      }
    }
  }

  Image render(const BoardView& v, double noise_sigma, std::mt19937_64& rng) const {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(v.tilt_x_rad, cc::Vec3::UnitX()) *
                               Eigen::AngleAxisd(v.tilt_y_rad, cc::Vec3::UnitY()) *
                               Eigen::AngleAxisd(v.roll_rad, cc::Vec3::UnitZ()))
                                  .toRotationMatrix();
    const double s = board_.square_m;
    const cc::Vec3 centre_board((board_.cols - 1) * s / 2, (board_.rows - 1) * s / 2, 0);
    const cc::Vec3 t = v.centre_camera - R * centre_board;  // p_camera = R p_board + t
    const cc::Vec3 n = R.col(2);
    Image im(camera_.width, camera_.height, 1);
    std::normal_distribution<double> noise(0, noise_sigma);
    std::size_t k = 0;
    for (int y = 0; y < camera_.height; ++y) {
      for (int x = 0; x < camera_.width; ++x) {
        double sum = 0;
        for (int q = 0; q < ss_ * ss_; ++q, ++k) {
          const cc::Vec3& r = rays_[k];
          const double lambda = n.dot(t) / n.dot(r);
          sum += shade(R.transpose() * (lambda * r - t));
        }
        const double v_grey = sum / (ss_ * ss_) + (noise_sigma > 0 ? noise(rng) : 0.0);
        im.at(x, y) = static_cast<float>(std::round(std::clamp(v_grey, 0.0, 255.0)));
      }
    }
    return im;
  }

 private:
  /// Grey level of a point of the board plane (board frame).
  double shade(const cc::Vec3& p) const {
    const double s = board_.square_m, m = board_.margin_squares * s;
    if (p.x() < -s - m || p.y() < -s - m || p.x() > board_.cols * s + m ||
        p.y() > board_.rows * s + m) {
      return 60;  // the wall behind
    }
    const int i = static_cast<int>(std::floor(p.x() / s));
    const int j = static_cast<int>(std::floor(p.y() / s));
    if (i < -1 || j < -1 || i >= board_.cols || j >= board_.rows) return 230;  // margin
    return (i + j) % 2 == 0 ? 25 : 230;
  }

  cam::CameraModel camera_;
  cc::ChessboardSpec board_;
  int ss_;
  std::vector<cc::Vec3> rays_;
};

}  // namespace chronoscan::calib::test
