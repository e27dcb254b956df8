// `chronoscan demo` stage 6: the laser-camera calibration (thesis sec. 4.2); see
// calib_stage.hpp.
#include "chronoscan/experiments/calib_stage.hpp"

#include <fmt/core.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "chronoscan/calib/colourize.hpp"
#include "chronoscan/calib/intrinsics.hpp"
#include "chronoscan/calib/plane_method.hpp"
#include "chronoscan/calib/session.hpp"
#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/parallel.hpp"
#include "chronoscan/common/text.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/experiments/calib_plots.hpp"

namespace chronoscan::experiments {

namespace cc = chronoscan::calib;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// d^T C^-1 d (chi-square with 6 degrees of freedom if C is right); NaN for a singular C.
double mahalanobis2(const cc::Matrix6& c, const Eigen::Matrix<double, 6, 1>& d) {
  const Eigen::LDLT<cc::Matrix6> ldlt(c);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().array() > 0).all()) return NAN;
  return d.dot(ldlt.solve(d));
}

json truth_json(const cc::PoseError& e, double d2) {
  return {{"rotation_error_deg", e.rotation_deg},
          {"translation_error_m", e.translation_m},
          {"mahalanobis2", std::isfinite(d2) ? json(d2) : json(nullptr)}};
}

std::vector<std::string> chessboard_images(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("left", 0) == 0 && common::ends_with_ci(name, ".jpg"))
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// OpenCV's sample stores its RMS as "avg_reprojection_error: <number>"; NaN if absent.
double reference_rms(const std::string& yml) {
  std::string text;
  try {
    text = common::read_file(yml);
  } catch (const std::runtime_error&) {
    return NAN;
  }
  const std::string key = "avg_reprojection_error:";
  const std::size_t at = text.find(key);
  if (at == std::string::npos) return NAN;
  const std::size_t end = text.find('\n', at);
  return common::parse_double(common::trim(text.substr(at + key.size(), end - at - key.size())))
      .value_or(NAN);
}

class Stage {
 public:
  Stage(const CalibStageOptions& o, common::StagedDirectory& dir, common::LogSink* log)
      : o_(o), dir_(dir), log_(log) {}

  StageReport run() {
    out_ =
        "\n== Stage 6: laser-camera calibration with the truncated-pyramid target (thesis "
        "sec. 4.2) ==\n";
    simulate();
    observe();
    solve();
    plane_method();
    colour();
    real_intrinsics();
    return {out_, j_, true};
  }

 private:
  void simulate() {
    const cc::SessionSpec& spec = o_.spec;
    const auto t0 = std::chrono::steady_clock::now();
    sim_ = cc::simulate_session(spec, log_);
    const double secs = seconds_since(t0);
    std::size_t mixed = 0;
    for (const auto& p : sim_.truth.poses) mixed += p.mixed_returns;
    out_ += fmt::format(
        "simulated a session of {} poses (seed {}) in {:.1f} s: LMS200 range noise {:.0f} mm, "
        "{} mixed returns at the board's rim; {}x{} camera, noise {:.0f} grey levels, blur "
        "{:.0f} px\n",
        spec.poses, spec.seed, secs, spec.range_sigma_m * 1e3, mixed, spec.camera.width,
        spec.camera.height, spec.image_noise_sigma, spec.blur_sigma_px);
    j_["poses"] = spec.poses;
    j_["seed"] = spec.seed;
    j_["seconds_simulation"] = secs;
  }

  void observe() {
    const auto t0 = std::chrono::steady_clock::now();
    obs_.resize(sim_.poses.size());
    const cc::SessionLocatorOptions options;
    common::parallel_for(
        obs_.size(),
        [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) {
            const cc::SimulatedPose& p = sim_.poses[i];
            obs_[i] = cc::observe_pose(p.target_cloud, p.target_image, p.crop, p.seeds,
                                       sim_.spec.camera, sim_.spec.target, options);
            obs_[i].pose = static_cast<int>(i);
          }
        },
        0, 1);
    const double secs = seconds_since(t0);
    int found = 0;
    json failures = json::array();
    for (const auto& ob : obs_) {
      if (ob.ok()) {
        ++found;
        continue;
      }
      const std::string why =
          "pose " + std::to_string(ob.pose) + ": " +
          (ob.laser.ok ? "image: " + ob.image.message : "laser: " + ob.laser.message);
      failures.push_back(why);
      common::note(log_, "calib stage: " + why);
    }
    out_ += fmt::format("target located in {} of {} poses in both sensors ({:.1f} s)\n", found,
                        obs_.size(), secs);
    j_["poses_located"] = found;
    j_["pose_failures"] = failures;
    j_["seconds_locators"] = secs;
  }

  void solve() {
    cc::ExtrinsicsOptions eo;
    eo.initial_T_camera_laser = sim_.initial_T_camera_laser;
    const auto t0 = std::chrono::steady_clock::now();
    split_ = solve_train_test(cc::correspondences(obs_), sim_.spec.camera, eo, o_.test_poses);
    const double secs = seconds_since(t0);
    if (!split_.result.converged)
      throw std::runtime_error("calib stage: the extrinsics did not converge: " +
                               split_.result.message);
    const cc::PoseError err =
        cc::pose_error(split_.result.T_camera_laser, sim_.truth.T_camera_laser);
    const double d2 = mahalanobis2(split_.result.covariance, err.delta);
    const cc::PoseError guess =
        cc::pose_error(sim_.initial_T_camera_laser, sim_.truth.T_camera_laser);
    out_ += extrinsics_table(split_);
    out_ += fmt::format(
        "against the truth: rotation {:.4f} deg, translation {:.2f} mm (rough guess: {:.2f} deg, "
        "{:.0f} mm); d^2 = {:.2f} (chi-square 6 dof: 95 % below 12.59)\n",
        err.rotation_deg, err.translation_m * 1e3, guess.rotation_deg, guess.translation_m * 1e3,
        d2);
    cc::write_extrinsics(dir_.path("calib_extrinsics.json"), extrinsics_file(split_));
    common::write_file_atomically(dir_.path("calib_errors.svg"), reprojection_error_svg(split_));
    j_["target"] = extrinsics_summary_json(split_);
    j_["target"]["truth"] = truth_json(err, d2);
    j_["seconds_extrinsics"] = secs;
  }

  // The peer on the same session: the chessboard poses matching the training poses.
  void plane_method() {
    const std::size_t train = static_cast<std::size_t>(std::max(0, o_.spec.poses - o_.test_poses));
    std::vector<cc::BoardObservation> boards(std::min(train, sim_.poses.size()));
    const auto t0 = std::chrono::steady_clock::now();
    common::parallel_for(
        boards.size(),
        [&](std::size_t b, std::size_t e) {
          for (std::size_t i = b; i < e; ++i) {
            const cc::SimulatedPose& p = sim_.poses[i];
            boards[i] = cc::observe_board(p.board_cloud, p.board_image, p.board_crop,
                                          sim_.spec.camera, sim_.spec.board, {});
            boards[i].pose = static_cast<int>(i);
          }
        },
        0, 1);
    cc::PlaneMethodOptions po;
    po.initial_T_camera_laser = sim_.initial_T_camera_laser;
    const std::vector<cc::PlaneObservation> planes = cc::plane_observations(boards);
    const cc::PlaneMethodResult r = cc::solve_plane_extrinsics(planes, po);
    const double secs = seconds_since(t0);
    if (!r.converged) {
      out_ += "plane method (chessboard): did not converge: " + r.message + "\n";
      j_["plane"] = {{"converged", false}, {"message", r.message}};
      return;
    }
    const cc::PoseError err = cc::pose_error(r.T_camera_laser, sim_.truth.T_camera_laser);
    const double d2 = mahalanobis2(r.covariance, err.delta);
    const cc::ReprojectionErrors test =
        cc::reprojection_errors(split_.test, sim_.spec.camera, r.T_camera_laser, r.covariance);
    const cc::PoseError mine =
        cc::pose_error(split_.result.T_camera_laser, sim_.truth.T_camera_laser);
    out_ += fmt::format(
        "  method               poses  rotation err [deg]  translation err [mm]  test rms [px]  "
        "test mean [px]\n"
        "  target (sec. 4.2)    {:>5}  {:>18.4f}  {:>20.2f}  {:>13.3f}  ({:+.3f}, {:+.3f})\n"
        "  plane (chessboard)   {:>5}  {:>18.4f}  {:>20.2f}  {:>13.3f}  ({:+.3f}, {:+.3f})\n",
        split_.train_poses, mine.rotation_deg, mine.translation_m * 1e3, split_.test_errors.rms_px,
        split_.test_errors.mean_px.x(), split_.test_errors.mean_px.y(), planes.size(),
        err.rotation_deg, err.translation_m * 1e3, test.rms_px, test.mean_px.x(), test.mean_px.y());
    j_["plane"] = {{"converged", true},
                   {"poses", planes.size()},
                   {"rms_m", r.rms_m},
                   {"test_rms_px", test.rms_px},
                   {"test_mean_px", {test.mean_px.x(), test.mean_px.y()}},
                   {"truth", truth_json(err, d2)}};
    j_["seconds_plane"] = secs;
  }

  // Figs. 4.14 and 4.18 on pose 0.
  void colour() {
    if (obs_.empty() || sim_.poses.empty()) return;
    const cc::SimulatedPose& p = sim_.poses[0];
    if (obs_[0].laser.ok)
      cloud::write_ply(dir_.path("calib_classified.ply"), cc::classified_cloud(obs_[0].laser));
    depth::write_png(dir_.path("calib_pose00.png"), p.target_image);
    const cc::ColourizeResult r = cc::colourize(p.target_cloud, p.target_image, sim_.spec.camera,
                                                split_.result.T_camera_laser, false, false);
    cloud::write_ply(dir_.path("calib_coloured.ply"), r.cloud);
    out_ += fmt::format(
        "coloured pose 0's capture from its image: {} of {} points in view ({} outside the "
        "image, {} behind the camera)\n",
        r.coloured, p.target_cloud.size(), r.outside, r.behind);
    j_["coloured_points"] = r.coloured;
  }

  void real_intrinsics() {
    const std::vector<std::string> images = chessboard_images(o_.chessboard_dir);
    if (images.empty()) {
      out_ += "real chessboards: none in " + o_.chessboard_dir + " (run data/fetch.sh); skipped\n";
      j_["real_intrinsics"] = nullptr;
      return;
    }
    cc::IntrinsicsOptions io;
    io.board.cols = 9;
    io.board.rows = 6;
    io.board.square_m = o_.chessboard_square_m;
    io.fix_k3 = false;  // as OpenCV's sample calibrated left_intrinsics.yml
    const auto t0 = std::chrono::steady_clock::now();
    const cc::IntrinsicsResult r = cc::calibrate_intrinsics(images, io, log_);
    const double secs = seconds_since(t0);
    std::size_t found = 0;
    for (const auto& im : r.images) found += im.found ? 1 : 0;
    if (!r.ok) {
      out_ += fmt::format("real chessboards: intrinsics failed: {}\n", r.message);
      j_["real_intrinsics"] = {{"ok", false}, {"message", r.message}};
      return;
    }
    camera::write_camera_yaml(dir_.path("calib_real_intrinsics.yaml"), r.camera,
                              camera::YamlFormat::kOpenCv);
    const camera::CameraModel& c = r.camera;
    out_ += fmt::format(
        "real chessboards (OpenCV's samples): {} of {} boards found, RMS {:.3f} px in {:.1f} s; "
        "fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f} k1 {:+.4f} k2 {:+.4f}\n",
        found, images.size(), r.rms_px, secs, c.fx, c.fy, c.cx, c.cy, c.dist.k1, c.dist.k2);
    j_["real_intrinsics"] = {{"ok", true},     {"images", images.size()},
                             {"found", found}, {"rms_px", r.rms_px},
                             {"fx", c.fx},     {"fy", c.fy},
                             {"cx", c.cx},     {"cy", c.cy},
                             {"seconds", secs}};
    const std::string ref_path = (fs::path(o_.chessboard_dir) / "left_intrinsics.yml").string();
    std::error_code ec;
    if (!fs::exists(ref_path, ec)) return;
    const camera::CameraModel ref = camera::read_camera_yaml(ref_path);
    const double ref_rms = reference_rms(ref_path);
    out_ += fmt::format(
        "  OpenCV's left_intrinsics.yml: fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f} k1 {:+.4f} k2 "
        "{:+.4f}, RMS {:.3f} px (it fixes fx = fy)\n",
        ref.fx, ref.fy, ref.cx, ref.cy, ref.dist.k1, ref.dist.k2, ref_rms);
    j_["real_intrinsics"]["reference"] = {
        {"fx", ref.fx},
        {"fy", ref.fy},
        {"cx", ref.cx},
        {"cy", ref.cy},
        {"rms_px", std::isfinite(ref_rms) ? json(ref_rms) : json(nullptr)}};
  }

  const CalibStageOptions& o_;
  common::StagedDirectory& dir_;
  common::LogSink* log_;
  std::string out_;
  json j_;
  cc::SimulatedSession sim_;
  std::vector<cc::PoseObservation> obs_;
  ExtrinsicsSplit split_;
};

}  // namespace

std::string CalibStageOptions::validate() const {
  if (const std::string m = spec.validate(); !m.empty()) return m;
  if (test_poses < 0) return "CalibStageOptions.test_poses must be >= 0";
  if (spec.poses - test_poses < 3)
    return "CalibStageOptions.test_poses must leave >= 3 of spec.poses for training";
  if (!(chessboard_square_m > 0)) return "CalibStageOptions.chessboard_square_m must be > 0";
  return "";
}

StageReport run_calib_stage(const CalibStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log) {
  if (const std::string m = o.validate(); !m.empty()) throw std::invalid_argument(m);
  return Stage(o, dir, log).run();
}

}  // namespace chronoscan::experiments
