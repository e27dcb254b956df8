// Synthetic laser-camera rigs for the extrinsics' tests (thesis sec. 4.2.5-4.2.6): seeded
// random T_camera_laser (~10 deg, 0.1-0.3 m) and poses of the target's 8 corners 2-4 m in
// front of a 640x480 camera, with Gaussian pixel noise.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "chronoscan/calib/extrinsics.hpp"

namespace chronoscan::calib::test_rig {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kChi2Six95 = 12.5916;  // chi-square, 6 dof, 0.95 quantile

inline camera::CameraModel test_camera() {
  camera::CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = 520;
  c.fy = 515;
  c.cx = 322;
  c.cy = 241;
  return c;
}

inline Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double max_angle_rad) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
  return Eigen::AngleAxisd(max_angle_rad * u(rng), axis).toRotationMatrix();
}

// A rig: the laser ~10 deg and 0.1-0.3 m from the camera.
inline Isometry3 random_rig(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> length(0.1, 0.3);
  Isometry3 T = Isometry3::Identity();
  std::uniform_real_distribution<double> angle(8 * kPi / 180, 12 * kPi / 180);
  const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
  T.linear() = Eigen::AngleAxisd(angle(rng), axis).toRotationMatrix();
  T.translation() = length(rng) * Vec3(n(rng), n(rng), n(rng)).normalized();
  return T;
}

struct Session {
  Isometry3 truth;
  std::vector<Correspondence> data;  // noisy pixels
  std::vector<Vec2> exact_pixel;     // noise-free
};

// 8 corners of a truncated pyramid (front 0.4 x 0.3 at 0.2 m above a 0.8 x 0.6 base), placed
// 2-4 m in front of the camera, tilted up to 35 deg, wholly inside the image.
inline Session random_session(std::uint64_t seed, int poses = 18, double sigma_px = 0.3) {
  std::mt19937_64 rng(seed);
  Session s;
  s.truth = random_rig(rng);
  const camera::CameraModel cam = test_camera();
  const std::array<Vec3, 8> model = {
      Vec3(-0.2, 0.15, 0.2), Vec3(0.2, 0.15, 0.2), Vec3(0.2, -0.15, 0.2), Vec3(-0.2, -0.15, 0.2),
      Vec3(-0.4, 0.3, 0),    Vec3(0.4, 0.3, 0),    Vec3(0.4, -0.3, 0),    Vec3(-0.4, -0.3, 0)};
  std::uniform_real_distribution<double> depth(2, 4), u(-1, 1);
  std::normal_distribution<double> unit(0, 1);
  for (int pose = 0; pose < poses;) {
    const double z = depth(rng);
    const Vec3 centre(u(rng) * 0.45 * z * cam.width / (2 * cam.fx),
                      u(rng) * 0.45 * z * cam.height / (2 * cam.fy), z);
    // Target z axis towards the camera (-z of the camera), tilted.
    Eigen::Matrix3d R_target = Eigen::AngleAxisd(kPi, Vec3::UnitX()).toRotationMatrix();
    R_target = random_rotation(rng, 35 * kPi / 180) * R_target;
    std::vector<Correspondence> corners;
    std::vector<Vec2> exact;
    bool inside = true;
    for (int k = 0; k < 8; ++k) {
      const Vec3 p_camera = R_target * model[k] + centre;
      const Vec2 px(cam.fx * p_camera.x() / p_camera.z() + cam.cx,
                    cam.fy * p_camera.y() / p_camera.z() + cam.cy);
      inside =
          inside && px.x() > 5 && px.y() > 5 && px.x() < cam.width - 5 && px.y() < cam.height - 5;
      Correspondence c;
      c.point_laser = s.truth.inverse() * p_camera;
      c.pixel = px + sigma_px * Vec2(unit(rng), unit(rng));
      c.pose = pose;
      c.corner = k;
      corners.push_back(c);
      exact.push_back(px);
    }
    if (!inside) continue;
    s.data.insert(s.data.end(), corners.begin(), corners.end());
    s.exact_pixel.insert(s.exact_pixel.end(), exact.begin(), exact.end());
    ++pose;
  }
  return s;
}

inline Isometry3 perturbed(const Isometry3& T, std::mt19937_64& rng, double max_angle_rad,
                           double max_offset_m) {
  std::uniform_real_distribution<double> u(-max_offset_m, max_offset_m);
  Isometry3 out = T;
  out.linear() = random_rotation(rng, max_angle_rad) * T.linear();
  out.translation() += Vec3(u(rng), u(rng), u(rng));
  return out;
}

inline ExtrinsicsOptions options_from(const Isometry3& guess) {
  ExtrinsicsOptions o;
  o.initial_T_camera_laser = guess;
  return o;
}

inline double mahalanobis_sq(const PoseError& e, const Matrix6& covariance) {
  return e.delta.dot(covariance.ldlt().solve(e.delta));
}

}  // namespace chronoscan::calib::test_rig
