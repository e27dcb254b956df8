// The extrinsics' train/test reports and fig. 4.17 (thesis sec. 4.2.6); see calib_plots.hpp.
#include "chronoscan/experiments/calib_plots.hpp"

#include <fmt/core.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <tuple>

#include "chronoscan/calib/session.hpp"
#include "chronoscan/plot/svg_plot.hpp"

namespace chronoscan::experiments {

namespace cc = chronoscan::calib;
using nlohmann::json;

namespace {

constexpr const char* kTrainColour = "#0072B2";  // Okabe-Ito blue
constexpr const char* kTestColour = "#D55E00";   // Okabe-Ito vermillion

int count_poses(const std::vector<cc::Correspondence>& data) {
  std::set<int> poses;
  for (const auto& c : data) poses.insert(c.pose);
  return static_cast<int>(poses.size());
}

json set_json(const cc::ReprojectionErrors& e, int poses, std::size_t n, const Eigen::Matrix2d& c) {
  return {{"poses", poses},
          {"correspondences", n},
          {"rms_px", e.rms_px},
          {"mean_px", {e.mean_px.x(), e.mean_px.y()}},
          {"expected_sigma_px", {std::sqrt(c(0, 0)), std::sqrt(c(1, 1))}}};
}

plot::Series points_series(const std::string& label, const cc::ReprojectionErrors& e,
                           const char* colour) {
  plot::Series s;
  s.label = label;
  s.style = plot::Series::Style::kPoints;
  s.color = colour;
  s.point_radius = 2.5;
  for (const auto& v : e.error_px) {
    s.x.push_back(v.x());
    s.y.push_back(v.y());
  }
  return s;
}

plot::Series ellipse_series(const std::string& label, const Eigen::Matrix2d& cov,
                            const char* colour) {
  plot::Series s;
  s.label = label;
  s.color = colour;
  s.width = 1.5;
  for (const auto& p : sigma_ellipse(cov, cc::Vec2::Zero())) {
    s.x.push_back(p.x());
    s.y.push_back(p.y());
  }
  return s;
}

plot::Series mean_series(const std::string& label, const cc::Vec2& mean, const char* colour) {
  plot::Series s;
  s.label = label;
  s.style = plot::Series::Style::kPoints;
  s.color = colour;
  s.point_radius = 6;
  s.x = {mean.x()};
  s.y = {mean.y()};
  return s;
}

double extent_px(const cc::ReprojectionErrors& e, const Eigen::Matrix2d& cov) {
  double r = std::sqrt(std::max({cov(0, 0), cov(1, 1), 0.0}));
  for (const auto& v : e.error_px)
    if (v.allFinite()) r = std::max(r, v.cwiseAbs().maxCoeff());
  return r;
}

}  // namespace

ExtrinsicsSplit solve_train_test(const std::vector<cc::Correspondence>& all,
                                 const camera::CameraModel& camera,
                                 const cc::ExtrinsicsOptions& options, int test_poses) {
  ExtrinsicsSplit s;
  std::tie(s.train, s.test) = cc::split_train_test(all, test_poses);
  s.train_poses = count_poses(s.train);
  s.test_poses = count_poses(s.test);
  s.result = cc::solve_extrinsics(s.train, camera, options);  // Eq. (4.11)
  s.train_errors =
      cc::reprojection_errors(s.train, camera, s.result.T_camera_laser, s.result.covariance);
  s.test_errors =
      cc::reprojection_errors(s.test, camera, s.result.T_camera_laser, s.result.covariance);
  return s;
}

cc::ExtrinsicsFile extrinsics_file(const ExtrinsicsSplit& split) {
  cc::ExtrinsicsFile f = cc::make_extrinsics_file(split.result, split.train);
  if (!split.test.empty())
    f.test = cc::ExtrinsicsSetErrors{split.test_poses, split.test.size(), split.test_errors.rms_px,
                                     split.test_errors.mean_px};
  return f;
}

Eigen::Matrix2d expected_error_covariance(const cc::ReprojectionErrors& errors, double sigma_px,
                                          bool training) {
  Eigen::Matrix2d mean = Eigen::Matrix2d::Zero();
  int n = 0;
  for (const auto& c : errors.predicted_covariance)
    if (c.allFinite()) {
      mean += c;
      ++n;
    }
  if (n > 0) mean /= n;
  const Eigen::Matrix2d noise = sigma_px * sigma_px * Eigen::Matrix2d::Identity();
  Eigen::Matrix2d cov = training ? Eigen::Matrix2d(noise - mean) : Eigen::Matrix2d(noise + mean);
  // Clamp to positive semi-definite (rounding, or a sigma unrelated to the covariance).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (cov + cov.transpose()));
  const Eigen::Vector2d ev = es.eigenvalues().cwiseMax(0.0);
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

std::vector<cc::Vec2> sigma_ellipse(const Eigen::Matrix2d& cov, const cc::Vec2& centre,
                                    int segments) {
  if (segments < 3) throw std::invalid_argument("sigma_ellipse: segments must be >= 3");
  if (!cov.allFinite() || std::abs(cov(0, 1) - cov(1, 0)) > 1e-12 * (1 + cov.norm()))
    throw std::invalid_argument("sigma_ellipse: covariance must be finite and symmetric");
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  if (es.eigenvalues().minCoeff() < -1e-12 * (1 + cov.norm()))
    throw std::invalid_argument("sigma_ellipse: covariance must be positive semi-definite");
  const Eigen::Matrix2d L =
      es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::vector<cc::Vec2> out;
  out.reserve(static_cast<std::size_t>(segments) + 1);
  for (int i = 0; i <= segments; ++i) {
    const double a = 2 * M_PI * (i % segments) / segments;
    out.push_back(centre + L * cc::Vec2(std::cos(a), std::sin(a)));
  }
  return out;
}

std::string extrinsics_table(const ExtrinsicsSplit& s) {
  const cc::ExtrinsicsResult& r = s.result;
  const cc::PoseXyzRpy p = cc::to_xyz_rpy(r.T_camera_laser);
  const cc::ExtrinsicsSigmas sig = cc::extrinsics_sigmas(r.covariance);
  std::string out = fmt::format(
      "extrinsics {} in {} iterations on {} training poses ({} corners), cost {:.4g} -> {:.4g}\n",
      r.converged ? "converged" : "DID NOT CONVERGE", r.iterations, s.train_poses, s.train.size(),
      r.initial_cost, r.final_cost);
  out += fmt::format(
      "T_camera_laser: xyz [m] ({:+.4f}, {:+.4f}, {:+.4f}), rpy [deg] ({:+.3f}, {:+.3f}, "
      "{:+.3f})\n",
      p.xyz_m.x(), p.xyz_m.y(), p.xyz_m.z(), p.rpy_deg.x(), p.rpy_deg.y(), p.rpy_deg.z());
  out += fmt::format(
      "1-sigma (corner noise {:.3f} px): rotation [deg] ({:.4f}, {:.4f}, {:.4f}), translation "
      "[mm] ({:.2f}, {:.2f}, {:.2f})\n",
      r.sigma_px, sig.rotation_deg.x(), sig.rotation_deg.y(), sig.rotation_deg.z(),
      sig.translation_m.x() * 1e3, sig.translation_m.y() * 1e3, sig.translation_m.z() * 1e3);
  out +=
      "  set    poses  corners  rms [px]  mean x [px]  mean y [px]  expected 1-sigma x, y [px]\n";
  const auto row = [&](const char* name, const cc::ReprojectionErrors& e, int poses, std::size_t n,
                       bool training) {
    if (n == 0) return std::string();
    const Eigen::Matrix2d c = expected_error_covariance(e, r.sigma_px, training);
    return fmt::format(
        "  {:<5}  {:>5}  {:>7}  {:>8.3f}  {:>+11.3f}  {:>+11.3f}  {:>10.3f}, {:.3f}\n", name, poses,
        n, e.rms_px, e.mean_px.x(), e.mean_px.y(), std::sqrt(c(0, 0)), std::sqrt(c(1, 1)));
  };
  out += row("train", s.train_errors, s.train_poses, s.train.size(), true);
  out += row("test", s.test_errors, s.test_poses, s.test.size(), false);
  if (!r.converged && !r.message.empty()) out += "  solver: " + r.message + "\n";
  return out;
}

json extrinsics_summary_json(const ExtrinsicsSplit& s) {
  const cc::ExtrinsicsResult& r = s.result;
  const cc::PoseXyzRpy p = cc::to_xyz_rpy(r.T_camera_laser);
  const cc::ExtrinsicsSigmas sig = cc::extrinsics_sigmas(r.covariance);
  json j = {
      {"converged", r.converged},
      {"message", r.message},
      {"iterations", r.iterations},
      {"xyz_m", {p.xyz_m.x(), p.xyz_m.y(), p.xyz_m.z()}},
      {"rpy_deg", {p.rpy_deg.x(), p.rpy_deg.y(), p.rpy_deg.z()}},
      {"sigma_rotation_deg", {sig.rotation_deg.x(), sig.rotation_deg.y(), sig.rotation_deg.z()}},
      {"sigma_translation_m",
       {sig.translation_m.x(), sig.translation_m.y(), sig.translation_m.z()}},
      {"sigma_px", r.sigma_px},
      {"train", set_json(s.train_errors, s.train_poses, s.train.size(),
                         expected_error_covariance(s.train_errors, r.sigma_px, true))}};
  if (!s.test.empty())
    j["test"] = set_json(s.test_errors, s.test_poses, s.test.size(),
                         expected_error_covariance(s.test_errors, r.sigma_px, false));
  return j;
}

std::string reprojection_error_svg(const ExtrinsicsSplit& s) {
  const double sigma = s.result.sigma_px;
  const Eigen::Matrix2d train_cov = expected_error_covariance(s.train_errors, sigma, true);
  const Eigen::Matrix2d test_cov = expected_error_covariance(s.test_errors, sigma, false);
  plot::Figure f;
  f.title = fmt::format("Reprojection errors (fig. 4.17), test mean ({:+.3f}, {:+.3f}) px",
                        s.test_errors.mean_px.x(), s.test_errors.mean_px.y());
  f.x.label = "error x [px]";
  f.y.label = "error y [px] (image y down)";
  f.width = 694;  // with the margins, a square plot area: equal scales on x and y
  f.height = 700;
  const std::string tr =
      fmt::format("training, {} poses, rms {:.3f} px", s.train_poses, s.train_errors.rms_px);
  const std::string te =
      fmt::format("test, {} poses, rms {:.3f} px", s.test_poses, s.test_errors.rms_px);
  f.series.push_back(points_series(tr, s.train_errors, kTrainColour));
  if (!s.train.empty())
    f.series.push_back(ellipse_series("training 1-sigma", train_cov, kTrainColour));
  f.series.push_back(mean_series("training mean", s.train_errors.mean_px, kTrainColour));
  if (!s.test.empty()) {
    f.series.push_back(points_series(te, s.test_errors, kTestColour));
    f.series.push_back(ellipse_series("test 1-sigma", test_cov, kTestColour));
    f.series.push_back(mean_series("test mean", s.test_errors.mean_px, kTestColour));
  }
  const double r = 1.1 * std::max({extent_px(s.train_errors, train_cov),
                                   extent_px(s.test_errors, test_cov), 0.1});
  f.x.min = f.y.min = -r;
  f.x.max = f.y.max = r;
  return plot::render_svg(f);
}

}  // namespace chronoscan::experiments
