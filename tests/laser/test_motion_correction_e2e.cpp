// The moving-platform correction end to end (thesis sec. 4.1): simulated captures from the
// skid-steer platform (moving_capture.hpp) corrected with the true calibration and the
// robot's odometry, scored against the simulator's truth: in the "town" roll, pitch and the
// final heading must come out far better than the odometry's; in the "canyon" (walls facing
// +-x only) roll is unobservable (eq. 4.7) and must be flagged, not guessed.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "chronoscan/laser/motion_correction.hpp"
#include "chronoscan/laser/moving_capture.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

struct Errors {
  double roll_rms_deg = 0, pitch_rms_deg = 0, yaw_final_deg = 0;
};

/// Attitude errors against the truth over [0, seconds] at 20 Hz; heading error at the end.
Errors errors(const cl::Trajectory& estimate, const cl::Trajectory& truth, double seconds) {
  Errors e;
  int n = 0;
  for (double t = 0; t <= seconds + 1e-9; t += 0.05, ++n) {
    const cl::Vec3 a = cl::rpy_deg_from_rotation(estimate.at(t).linear());
    const cl::Vec3 b = cl::rpy_deg_from_rotation(truth.at(t).linear());
    e.roll_rms_deg += std::pow(std::remainder(a.x() - b.x(), 360.0), 2);
    e.pitch_rms_deg += std::pow(std::remainder(a.y() - b.y(), 360.0), 2);
  }
  e.roll_rms_deg = std::sqrt(e.roll_rms_deg / n);
  e.pitch_rms_deg = std::sqrt(e.pitch_rms_deg / n);
  const double dh =
      cl::heading_rad(estimate.at(seconds).linear()) - cl::heading_rad(truth.at(seconds).linear());
  e.yaw_final_deg = std::abs(std::remainder(dh, 2 * 3.14159265358979323846)) / kDeg;
  return e;
}

double rms_distance(const chronoscan::cloud::PointCloud& a,
                    const chronoscan::cloud::PointCloud& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a.points[i] - b.points[i]).squaredNorm();
  return std::sqrt(s / static_cast<double>(a.size()));
}

struct SimRun {
  cl::MovingCapture capture;
  cl::MotionInput input;
  double seconds = 0;
};

std::unique_ptr<SimRun> simulate(const std::string& scene, std::uint64_t seed, double seconds,
                                 const cl::PlatformSpec& platform = {}) {
  auto run = std::make_unique<SimRun>();
  cl::CaptureSpec spec;
  spec.scene = scene;
  spec.seconds = seconds;
  spec.seed = seed;
  run->capture = cl::simulate_moving_capture(spec, platform);
  run->input = cl::prepare_motion_input(run->capture.capture.log, run->capture.calibration);
  run->seconds = seconds;
  return run;
}

class CountingLog : public chronoscan::common::CollectingLog {
 public:
  void progress(std::string_view, std::size_t done, std::size_t total) override {
    ++calls;
    last_done = done;
    last_total = total;
  }
  std::size_t calls = 0, last_done = 0, last_total = 0;
};

class TownCorrection : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = simulate("town", 2003, 8).release(); }
  static void TearDownTestSuite() {
    delete run_;
    run_ = nullptr;
  }
  static SimRun* run_;
};
SimRun* TownCorrection::run_ = nullptr;

}  // namespace

TEST_F(TownCorrection, RollPitchAndYawFarBetterThanTheOdometry) {
  SCOPED_TRACE("town, seed 2003, 8 s");
  const SimRun& r = *run_;
  CountingLog log;
  const cl::CorrectionResult result =
      cl::correct_motion(r.input, r.capture.platform.odometry, {}, &log);
  const cl::Trajectory& truth = r.capture.platform.truth;
  const Errors odo = errors(result.odometry, truth, r.seconds);
  const Errors cor = errors(result.corrected, truth, r.seconds);
  RecordProperty("roll_rms_deg", std::to_string(cor.roll_rms_deg));
  RecordProperty("yaw_final_deg", std::to_string(cor.yaw_final_deg));
  EXPECT_GT(odo.roll_rms_deg, 1.0);  // the run does roll, pitch and slip
  EXPECT_GT(odo.pitch_rms_deg, 1.0);
  EXPECT_GT(odo.yaw_final_deg, 3.0);
  EXPECT_LT(cor.roll_rms_deg, 0.3 * odo.roll_rms_deg);
  EXPECT_LT(cor.pitch_rms_deg, 0.3 * odo.pitch_rms_deg);
  EXPECT_LT(cor.yaw_final_deg, 0.25 * odo.yaw_final_deg);
  EXPECT_TRUE(result.roll_observable);
  EXPECT_TRUE(result.pitch_observable);
  EXPECT_TRUE(result.warnings.empty());
  // theta(t) is anchored at the capture's start (the odometry's heading there).
  EXPECT_NEAR(result.yaw_correction(result.corrected.times_s.front()), 0.0, 1e-4);
  EXPECT_LT((result.corrected.T_world_vehicle.front().translation() -
             result.odometry.at(result.corrected.times_s.front()).translation())
                .norm(),
            1e-9);

  // The per-sub-cloud estimates, the yaw tracks and the clouds.
  ASSERT_EQ(result.subclouds.size(), r.input.subclouds.size());
  ASSERT_GE(result.subclouds.size(), 10u);
  std::size_t matched = 0;
  for (const cl::SubCloudEstimate& e : result.subclouds) {
    EXPECT_GT(e.planes, 3u);
    EXPECT_LE(e.t_begin_s, e.t_mid_s);
    EXPECT_LE(e.t_mid_s, e.t_end_s);
    matched += e.yaw_matches > 0 ? 1 : 0;
  }
  EXPECT_GE(matched, result.subclouds.size() - 1);
  ASSERT_EQ(result.before.size(), r.input.vehicle.size());
  ASSERT_EQ(result.after.size(), r.input.vehicle.size());
  // Oracle: the same points by the true trajectory; the corrected cloud is much closer.
  const auto ideal = cl::reproject(r.input.vehicle, truth);
  EXPECT_LT(rms_distance(result.after, ideal), 0.3 * rms_distance(result.before, ideal));
  EXPECT_GT(result.timings.total_s, 0.0);
  EXPECT_GE(result.timings.total_s, result.timings.planes_s + result.timings.reproject_s);
  EXPECT_FALSE(log.lines.empty());
  EXPECT_GT(log.calls, 0u);
  EXPECT_EQ(log.last_done, log.last_total);
}

TEST_F(TownCorrection, SwitchesAndTheThesisConfiguration) {
  const SimRun& r = *run_;
  const cl::Odometry& odo = r.capture.platform.odometry;
  cl::CorrectionOptions off;
  off.correct_tilt = false;
  off.correct_yaw = false;
  off.passes = 1;
  const cl::CorrectionResult plain = cl::correct_motion(r.input, odo, off);
  const cl::Trajectory odo_traj = cl::odometry_trajectory(odo);
  for (std::size_t j = 0; j < plain.corrected.times_s.size(); j += 37) {
    const double t = plain.corrected.times_s[j];
    SCOPED_TRACE("t = " + std::to_string(t));
    const cl::Isometry3& T = plain.corrected.T_world_vehicle[j];
    EXPECT_LT((T.linear() - odo_traj.at(t).linear()).norm(), 1e-9);
    EXPECT_LT((T.translation() - odo_traj.at(t).translation()).norm(), 1e-9);
    EXPECT_EQ(plain.roll(t), 0.0);
    EXPECT_EQ(plain.yaw_correction(t), 0.0);
  }
  // The thesis's configuration (one pass, pairs, degree-4 polynomials) still corrects a
  // short run, if less well than the defaults.
  const cl::CorrectionResult thesis =
      cl::correct_motion(r.input, odo, cl::thesis_correction_options());
  const Errors e = errors(thesis.corrected, r.capture.platform.truth, r.seconds);
  const Errors o = errors(thesis.odometry, r.capture.platform.truth, r.seconds);
  EXPECT_LT(e.roll_rms_deg, 0.8 * o.roll_rms_deg);
  EXPECT_LT(e.yaw_final_deg, 0.5 * o.yaw_final_deg);
}

// The canyon's walls face +-x; driving along y, roll (about x) moves none of their normals:
// eq. (4.7) gives alpha = 0, roll_information = 0 in every sub-cloud. Roll must be reported
// unobservable and held at zero; pitch, which the walls do observe, is still corrected.
TEST(MotionCorrection, CanyonFlagsRollAsUnobservable) {
  cl::PlatformSpec platform;
  platform.turn_rate_deg_s = 1;  // straight along the corridor
  platform.arena_radius_m = 40;
  const auto run = simulate("canyon", 2011, 6, platform);
  // Through correct_capture: the log and calibration as a user has them.
  const cl::CorrectionResult result = cl::correct_capture(
      run->capture.capture.log, run->capture.calibration, run->capture.platform.odometry);
  EXPECT_GT(result.timings.prepare_s, 0.0);
  EXPECT_EQ(result.after.size(), run->input.vehicle.size());
  EXPECT_FALSE(result.roll_observable);
  EXPECT_TRUE(result.pitch_observable);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_EQ(result.warnings[0].rfind("roll unobservable in ", 0), 0u) << result.warnings[0];
  for (const cl::SubCloudEstimate& e : result.subclouds) {
    EXPECT_FALSE(e.tilt.roll_observable);
    EXPECT_LT(e.tilt.alpha, 0.05);
  }
  for (double t = 0; t < 6; t += 0.5) EXPECT_EQ(result.roll(t), 0.0);
  const Errors odo = errors(result.odometry, run->capture.platform.truth, 6);
  const Errors cor = errors(result.corrected, run->capture.platform.truth, 6);
  EXPECT_LT(cor.pitch_rms_deg, 0.3 * odo.pitch_rms_deg);
  EXPECT_NEAR(cor.roll_rms_deg, odo.roll_rms_deg, 1e-6);  // held at zero, as the odometry
  // When the axis is not held at zero, the stretch without roll information is named.
  cl::CorrectionOptions loose;
  loose.max_unobservable_fraction = 1;
  const cl::CorrectionResult named =
      cl::correct_motion(run->input, run->capture.platform.odometry, loose);
  EXPECT_TRUE(named.roll_observable);
  ASSERT_EQ(named.warnings.size(), 1u);
  EXPECT_EQ(named.warnings[0].rfind("roll unobservable for ", 0), 0u) << named.warnings[0];
  loose.max_unobservable_gap_s = 100;
  EXPECT_TRUE(
      cl::correct_motion(run->input, run->capture.platform.odometry, loose).warnings.empty());
}
