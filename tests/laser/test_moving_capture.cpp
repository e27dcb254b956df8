// Captures from the moving platform (moving_capture.hpp): the true calibration and the
// point-time axis agree with the simulator's clock (generate_points with the truth
// reproduces the noise-free points to the range noise), the platform follows the spec, and
// the directory holds the odometry and the truth beside write_capture()'s files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <utility>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/moving_capture.hpp"
#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "support/temp_dir.hpp"

namespace cl = chronoscan::laser;

namespace {

cl::CaptureSpec short_spec(std::uint64_t seed) {
  cl::CaptureSpec s;
  s.scene = "town";
  s.seconds = 3;
  s.seed = seed;
  return s;
}

const std::vector<double>& extra(const chronoscan::cloud::PointCloud& c, const std::string& name) {
  for (const auto& e : c.extra)
    if (e.name == name) return e.values;
  throw std::runtime_error("no extra property " + name);
}

}  // namespace

TEST(MovingCapture, TrueCalibrationReproducesTheTruePoints) {
  const cl::CaptureSpec spec = short_spec(4);
  cl::PlatformSpec platform;
  platform.speed_mps = 1;  // fast, so that a time error would show
  const cl::MovingCapture m = cl::simulate_moving_capture(spec, platform);
  ASSERT_TRUE(m.calibration.timing && m.calibration.mechanics && m.calibration.T_vehicle_nodder);
  EXPECT_EQ(m.calibration.timing->first_scan_id, m.capture.truth.first_scan_id);
  EXPECT_EQ(m.calibration.timing->pairing_offset_scans, m.capture.truth.pairing_offset_scans);
  const chronoscan::cloud::PointCloud cloud =
      cl::generate_points(m.capture.log, m.calibration, {}, &m.platform.truth);
  const cl::TruePoints& tp = m.capture.points;
  std::map<std::pair<std::uint32_t, std::uint16_t>, std::size_t> index;
  for (std::size_t i = 0; i < tp.points.size(); ++i) index[{tp.scan_id[i], tp.beam[i]}] = i;
  const std::vector<double>& sid = extra(cloud, "scan_id");
  const std::vector<double>& beam = extra(cloud, "beam");
  double sq = 0, across_sq = 0, worst_dt = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const auto it =
        index.find({static_cast<std::uint32_t>(sid[i]), static_cast<std::uint16_t>(beam[i])});
    ASSERT_NE(it, index.end());
    const std::size_t j = it->second;
    if (tp.mixed[j]) continue;
    const cl::Vec3 ray = (tp.points[j] - tp.origins[j]).normalized();
    const cl::Vec3 d = cloud.points[i] - tp.points[j];
    sq += d.squaredNorm();
    across_sq += (d - d.dot(ray) * ray).squaredNorm();  // what a pose or time error moves
    worst_dt = std::max(worst_dt, std::abs(cloud.times[i] - tp.times_s[j]));
    ++n;
  }
  ASSERT_GT(n, 20000u);
  const double rms = std::sqrt(sq / static_cast<double>(n));
  EXPECT_GT(rms, 0.8 * spec.range_sigma_m);
  EXPECT_LT(rms, 1.2 * spec.range_sigma_m);
  EXPECT_LT(std::sqrt(across_sq / static_cast<double>(n)), 0.004);
  EXPECT_LT(worst_dt, 1e-4);  // s: the lower envelope's bias only
}

TEST(MovingCapture, PlatformFollowsTheSpec) {
  cl::CaptureSpec spec = short_spec(6);
  spec.seconds = 1;
  const cl::MovingCapture m = cl::simulate_moving_capture(spec, cl::PlatformSpec{});
  const cl::Trajectory& truth = m.platform.truth;
  EXPECT_LE(truth.times_s.front(), -1);
  EXPECT_GE(truth.times_s.back(), spec.seconds + 1);
  EXPECT_LT(truth.times_s.back(), spec.seconds + 1.1);  // seconds taken from the spec
  ASSERT_TRUE(m.options.trajectory);
  EXPECT_EQ(m.options.trajectory->times_s, truth.times_s);
  // The capture's poses are the platform's truth at the revolutions' starts.
  for (std::size_t k = 0; k < m.capture.poses.times_s.size(); k += 25)
    EXPECT_TRUE(
        m.capture.poses.T_world_vehicle[k].isApprox(truth.at(m.capture.poses.times_s[k]), 1e-12));
  EXPECT_EQ(m.capture.truth.scene, "town");
  // The seed comes from the spec too; an explicit platform seed wins.
  cl::CaptureSpec other = spec;
  other.seed = 7;
  const cl::MovingCapture b = cl::simulate_moving_capture(other, cl::PlatformSpec{});
  EXPECT_GT((b.platform.truth.at(1).translation() - truth.at(1).translation()).norm(), 1e-3);
  cl::PlatformSpec seeded;
  seeded.seed = 6;
  seeded.seconds = 1;
  const cl::MovingCapture c = cl::simulate_moving_capture(other, seeded);
  EXPECT_TRUE(c.platform.truth.at(1).isApprox(truth.at(1), 1e-12));
  cl::PlatformSpec too_short;
  too_short.seconds = 0.02;  // + margin_s: short of 1 s + encoder_lead_s
  EXPECT_THROW(cl::simulate_moving_capture(spec, too_short), std::invalid_argument);
}

TEST(MovingCapture, DirectoryHoldsOdometryAndTruth) {
  cl::CaptureSpec spec = short_spec(2);
  spec.seconds = 1.5;
  const cl::MovingCapture m = cl::simulate_moving_capture(spec, cl::PlatformSpec{});
  chronoscan::testing::TempDir tmp("moving-capture");
  const std::string dir = tmp.file("cap");
  cl::write_moving_capture(dir, m, spec);
  namespace fs = std::filesystem;
  for (const char* f :
       {"raw.cslog", "truth.json", "truth_points.ply", "truth_poses.csv", "scene.txt",
        "odometry.csv", "truth_trajectory.csv", "truth_calibration.json"})
    EXPECT_TRUE(fs::is_regular_file(fs::path(dir) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(dir) / "capture"));
  const cl::Odometry odo = cl::read_odometry_csv(dir + "/odometry.csv");
  ASSERT_EQ(odo.samples.size(), m.platform.odometry.samples.size());
  EXPECT_EQ(odo.samples.back().yaw_rad, m.platform.odometry.samples.back().yaw_rad);
  EXPECT_TRUE(odo.has_velocities());
  const cl::Trajectory tr = cl::read_trajectory_csv(dir + "/truth_trajectory.csv");
  EXPECT_EQ(tr.times_s, m.platform.truth.times_s);
  const cl::LaserCalibration cal = cl::read_calibration(dir + "/truth_calibration.json");
  ASSERT_TRUE(cal.timing);
  EXPECT_EQ(cal.timing->first_scan_id, m.calibration.timing->first_scan_id);
  EXPECT_EQ(cal.timing->capture_fingerprint, m.calibration.timing->capture_fingerprint);
  // All or nothing: a directory that cannot be made leaves nothing behind.
  const std::string bad = tmp.file("missing/cap");
  try {
    cl::write_moving_capture(bad, m, spec);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(bad, 0), 0u) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.file("missing")));
}
