// `calib evaluate` (evaluation.hpp): each session is a SessionRun -- simulate it, run the
// locators on every pose, train both methods, score them against the truth, run the far
// starts -- and the summaries are computed from the typed session results afterwards
// (evaluation_summary.cpp).
#include "chronoscan/calib/evaluation.hpp"

#include <chrono>
#include <mutex>
#include <random>
#include <stdexcept>

#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/plane_method.hpp"
#include "chronoscan/common/parallel.hpp"
#include "evaluation_internal.hpp"
#include "simulate_internal.hpp"

namespace chronoscan::calib {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One session: simulated, observed, both methods trained and scored.
struct SessionRun {
  const CalibEvaluationOptions& e;
  std::size_t index;
  SessionResult r;
  SimulatedSession sim;
  std::vector<PoseObservation> observations;
  std::vector<BoardObservation> boards;
  std::vector<Correspondence> all;

  SessionRun(const CalibEvaluationOptions& options, std::size_t i) : e(options), index(i) {
    r.seed = e.seed + i;
  }

  void simulate() {
    const auto t0 = std::chrono::steady_clock::now();
    SessionSpec spec = e.spec;
    spec.poses = e.poses;
    spec.seed = r.seed;
    spec.chessboard = true;
    sim = simulate_session(spec);
    r.simulate_seconds = seconds_since(t0);
  }

  void observe() {
    const auto t0 = std::chrono::steady_clock::now();
    const SessionSpec& s = sim.spec;
    for (std::size_t i = 0; i < sim.poses.size(); ++i) {
      SimulatedPose& p = sim.poses[i];
      PoseObservation o = observe_pose(p.target_cloud, p.target_image, p.crop, p.seeds, s.camera,
                                       s.target, e.locator);
      o.pose = static_cast<int>(i);
      BoardObservation b = observe_board(p.board_cloud, p.board_image, p.board_crop, s.camera,
                                         s.board, e.board_ransac);
      b.pose = static_cast<int>(i);
      const std::string name = "pose " + std::to_string(i) + ": ";
      if (!o.laser.ok) r.pose_failures.push_back(name + "target laser: " + o.laser.message);
      if (!o.image.ok) r.pose_failures.push_back(name + "target image: " + o.image.message);
      if (!b.ok()) r.pose_failures.push_back(name + "chessboard: " + b.message());
      r.target_poses_found += o.ok();
      r.board_poses_found += b.ok();
      corner_errors(o, sim.truth.poses[i]);
      observations.push_back(std::move(o));
      boards.push_back(std::move(b));
      p = SimulatedPose{};  // the images and clouds are no longer needed
    }
    all = correspondences(observations);
    r.observe_seconds = seconds_since(t0);
  }

  void corner_errors(const PoseObservation& o, const PoseTruth& t) {
    for (int k = 0; k < kTargetCorners; ++k) {
      if (o.laser.ok)
        r.laser_corner_errors_m.push_back(o.laser.corners_laser[k] - t.corners_laser[k]);
      if (o.image.ok) r.image_corner_errors_px.push_back(o.image.corners_px[k] - t.corners_px[k]);
    }
  }

  std::vector<Correspondence> poses_in(int first, int end) const {
    std::vector<Correspondence> out;
    for (const Correspondence& c : all)
      if (c.pose >= first && c.pose < end) out.push_back(c);
    return out;
  }
  std::vector<PlaneObservation> planes_before(int end) const {
    std::vector<PlaneObservation> out;
    for (const BoardObservation& b : boards)
      if (b.ok() && b.pose < end) out.push_back(b.plane());
    return out;
  }

  MethodRun target(int train_poses, const Isometry3& start) const {
    ExtrinsicsOptions o;
    o.initial_T_camera_laser = start;
    const ExtrinsicsResult x = solve_extrinsics(poses_in(0, train_poses), sim.spec.camera, o);
    return scored(x.converged, x.message, x.T_camera_laser, x.covariance, train_poses);
  }
  MethodRun plane(int train_poses, const Isometry3& start) const {
    PlaneMethodOptions o;
    o.initial_T_camera_laser = start;
    const PlaneMethodResult x = solve_plane_extrinsics(planes_before(train_poses), o);
    return scored(x.converged, x.message, x.T_camera_laser, x.covariance, train_poses);
  }

  /// Against the truth; the test set (the last test_poses poses) when it is not trained on.
  MethodRun scored(bool converged, const std::string& message, const Isometry3& T,
                   const Matrix6& covariance, int train_poses) const {
    MethodRun m;
    m.converged = converged;
    m.message = message;
    if (!converged) return m;
    m.T_camera_laser = T;
    const PoseError pe = pose_error(T, sim.truth.T_camera_laser);
    m.rotation_error_deg = pe.rotation_deg;
    m.translation_error_m = pe.translation_m;
    m.mahalanobis2 = detail::mahalanobis2(pe.delta, covariance);
    for (int a = 0; a < 6; ++a)
      m.within_1sigma[a] = std::abs(pe.delta[a]) <= std::sqrt(std::max(0.0, covariance(a, a)));
    const int first_test = e.poses - e.test_poses;
    if (train_poses > first_test || e.test_poses == 0) return m;
    const std::vector<Correspondence> test = poses_in(first_test, e.poses);
    if (test.empty()) return m;
    const ReprojectionErrors re = reprojection_errors(test, sim.spec.camera, T, covariance);
    m.test_errors_px = re.error_px;
    m.test_rms_px = re.rms_px;
    m.test_mean_px = re.mean_px;
    return m;
  }

  /// A start: the truth turned by up to start_rotation_deg about a random axis and moved by
  /// up to start_translation_m per axis.
  Isometry3 far_start(std::size_t j) const {
    std::mt19937_64 rng(detail::derived_seed(e.seed, j, 11));
    std::normal_distribution<double> n(0, 1);
    std::uniform_real_distribution<double> u(0, 1), pm(-1, 1);
    const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
    const double angle = u(rng) * e.start_rotation_deg * kDeg;
    Isometry3 T = sim.truth.T_camera_laser;
    T.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * T.linear();
    T.translation() += e.start_translation_m * Vec3(pm(rng), pm(rng), pm(rng));
    return T;
  }
  bool success(const MethodRun& far, const MethodRun& good) const {
    if (!far.converged || !good.converged) return false;
    const PoseError d = pose_error(far.T_camera_laser, good.T_camera_laser);
    return d.rotation_deg <= e.success_rotation_deg && d.translation_m <= e.success_translation_m;
  }

  void solve() {
    const auto t0 = std::chrono::steady_clock::now();
    const int train = e.poses - e.test_poses;
    r.target = target(train, sim.initial_T_camera_laser);
    r.plane = plane(train, sim.initial_T_camera_laser);
    for (int p : e.pose_counts)
      r.by_pose_count.push_back(
          {target(p, sim.initial_T_camera_laser), plane(p, sim.initial_T_camera_laser)});
    const std::size_t n = static_cast<std::size_t>(e.sessions);
    for (std::size_t j = index; j < static_cast<std::size_t>(e.convergence_starts); j += n) {
      const Isometry3 start = far_start(j);
      r.starts.push_back(
          {success(target(train, start), r.target), success(plane(train, start), r.plane)});
    }
    r.solve_seconds = seconds_since(t0);
  }

  void run() {
    try {
      simulate();
    } catch (const std::runtime_error& ex) {
      r.error = ex.what();
      return;
    }
    observe();
    solve();
  }
};

}  // namespace

std::string CalibEvaluationOptions::validate() const {
  const std::string p = "CalibEvaluationOptions.";
  if (sessions < 1) return p + "sessions must be >= 1";
  if (poses < 3) return p + "poses must be >= 3";
  if (test_poses < 0 || poses - test_poses < 3)
    return p + "test_poses must be >= 0 and leave >= 3 training poses";
  for (int c : pose_counts)
    if (c < 3 || c > poses) return p + "pose_counts must each be in [3, poses]";
  if (convergence_starts < 0) return p + "convergence_starts must be >= 0";
  if (!(start_rotation_deg >= 0 && start_rotation_deg <= 180))
    return p + "start_rotation_deg must be in [0, 180]";
  if (!(start_translation_m >= 0)) return p + "start_translation_m must be >= 0";
  if (!(success_rotation_deg > 0)) return p + "success_rotation_deg must be > 0";
  if (!(success_translation_m > 0)) return p + "success_translation_m must be > 0";
  SessionSpec s = spec;
  s.poses = poses;
  if (const std::string m = s.validate(); !m.empty()) return p + "spec: " + m;
  if (const std::string m = locator.validate(); !m.empty()) return p + "locator: " + m;
  if (const std::string m = board_ransac.validate(); !m.empty()) return p + "board_ransac: " + m;
  return "";
}

CalibEvaluation evaluate_calibration_methods(const CalibEvaluationOptions& e,
                                             common::LogSink* log) {
  if (const std::string m = e.validate(); !m.empty()) throw std::invalid_argument(m);
  const auto t0 = std::chrono::steady_clock::now();
  CalibEvaluation out;
  out.options = e;
  const std::size_t n = static_cast<std::size_t>(e.sessions);
  out.sessions.resize(n);
  std::mutex m;
  std::size_t done = 0;
  common::parallel_for(
      n,
      [&](std::size_t b, std::size_t end) {
        for (std::size_t i = b; i < end; ++i) {
          SessionRun run(e, i);
          run.run();
          out.sessions[i] = std::move(run.r);
          std::lock_guard<std::mutex> lock(m);
          common::progress(log, "calib evaluate", ++done, n);
        }
      },
      e.threads, 1);
  detail::summarise(out);
  out.seconds = seconds_since(t0);
  return out;
}

}  // namespace chronoscan::calib
