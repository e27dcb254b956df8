// Line extraction (thesis sec. 4.1.1) on real SICK scans: MRPT's rawlogs from Debian's
// mrpt-common, converted by data/mrpt_scans (MRPT's own reader) when data/fetch.sh runs.
// The bounds are the measured figures (docs/laser-formats.md, "2D scan files") with room
// for another platform's rounding, not for a different behaviour.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/scan_log_2d.hpp"

namespace cl = chronoscan::laser;

namespace {

std::filesystem::path mrpt_dir() {
  const char* env = std::getenv("CHRONOSCAN_DATA_DIR");
  const std::filesystem::path root =
      env ? std::filesystem::path(env)
          : std::filesystem::path(__FILE__).parent_path().parent_path().parent_path() / "data" /
                "cache";
  return root / "real" / "mrpt";
}

/// The odometry's planar pose at t (linear between samples; clamped at the ends).
Eigen::Vector3d pose_at(const cl::Odometry& odo, double t) {
  const auto& s = odo.samples;
  std::size_t i = 1;
  while (i + 1 < s.size() && s[i].t_s < t) ++i;
  const double u = std::clamp((t - s[i - 1].t_s) / (s[i].t_s - s[i - 1].t_s), 0.0, 1.0);
  return Eigen::Vector3d(s[i - 1].x_m + u * (s[i].x_m - s[i - 1].x_m),
                         s[i - 1].y_m + u * (s[i].y_m - s[i - 1].y_m),
                         s[i - 1].yaw_rad + u * (s[i].yaw_rad - s[i - 1].yaw_rad));
}

/// Median over consecutive scans driven straight (yaw change < 0.01 rad, step > 5 cm) of the
/// decrease of the range straight ahead (< 15 m) over the odometry's step; NaN if < 5 pairs.
double straight_ahead_ratio(const cl::ScanLog2D& log, const cl::Odometry& odo) {
  std::vector<double> ratios;
  for (std::size_t k = 1; k < log.scans.size(); ++k) {
    const double a = log.scans[k - 1].ranges_m[180], b = log.scans[k].ranges_m[180];
    if (!(a > 0 && b > 0 && a < 15)) continue;
    const Eigen::Vector3d p = pose_at(odo, log.scans[k - 1].t_s),
                          q = pose_at(odo, log.scans[k].t_s);
    const double step_m = std::hypot(q.x() - p.x(), q.y() - p.y());
    if (std::abs(q.z() - p.z()) < 0.01 && step_m > 0.05) ratios.push_back((a - b) / step_m);
  }
  if (ratios.size() < 5) return NAN;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  return ratios[ratios.size() / 2];
}

struct Expected {
  const char* name;
  std::size_t scans, points, odometry_samples;
  double lines_min, lines_max;  ///< mean lines per scan
  double inlier_fraction_min;
};

void check_log(const Expected& e) {
  SCOPED_TRACE(e.name);
  const std::filesystem::path dir = mrpt_dir();
  const std::filesystem::path scans = dir / (std::string(e.name) + ".scans.csv");
  if (!std::filesystem::exists(scans))
    GTEST_SKIP() << "run data/fetch.sh (needs libmrpt-obs-dev) to test on real SICK scans ("
                 << scans << ")";
  const cl::ScanLog2D log = cl::read_scan_log_csv(scans.string());
  ASSERT_EQ(log.scans.size(), e.scans);
  for (const cl::Scan2D& s : log.scans) {
    ASSERT_EQ(s.ranges_m.size(), 361u);  // SICK LMS at 0.5 degrees over 180
    EXPECT_NEAR(s.angle_step_rad * 360, M_PI, 1e-6);
    EXPECT_NEAR(s.angle_min_rad, -M_PI / 2, 1e-6);
  }
  EXPECT_EQ(log.scans.front().t_s, 0);

  const cl::LineExtractionStats st = cl::evaluate_line_extraction(log, cl::LineOptions{});
  EXPECT_EQ(st.points, e.points);
  EXPECT_GE(st.lines_per_scan_mean, e.lines_min);
  EXPECT_LE(st.lines_per_scan_mean, e.lines_max);
  EXPECT_LE(st.lines_per_scan_p95, 24);
  EXPECT_GE(st.inlier_fraction, e.inlier_fraction_min);
  // The residuals are the SICK's noise (about 1 cm, ranges in whole centimetres), not a
  // band filled by clutter: the band is 3 cm + 0.2 % of the range.
  EXPECT_GT(st.residual_rms_m, 0.005);
  EXPECT_LT(st.residual_rms_m, 0.016);
  EXPECT_LT(st.residual_p50_m, 0.01);
  EXPECT_LT(st.residual_p95_m, 0.032);
  EXPECT_GT(st.line_length_p50_m, 0.5);

  // The odometry the converter wrote: the robot's path in the scans' clock.
  const cl::Odometry odo =
      cl::read_odometry_csv((dir / (std::string(e.name) + ".odometry.csv")).string());
  ASSERT_EQ(odo.samples.size(), e.odometry_samples);
  EXPECT_LT(odo.samples.front().t_s, 2.0);
  EXPECT_NEAR(odo.samples.back().t_s, log.scans.back().t_s, 2.0);
  double path_m = 0;
  for (std::size_t i = 1; i < odo.samples.size(); ++i)
    path_m += std::hypot(odo.samples[i].x_m - odo.samples[i - 1].x_m,
                         odo.samples[i].y_m - odo.samples[i - 1].y_m);
  const double speed_mps = path_m / (odo.samples.back().t_s - odo.samples.front().t_s);
  EXPECT_GT(speed_mps, 0.1);  // the robot moves, at an indoor robot's speed
  EXPECT_LT(speed_mps, 2.0);
  // The odometry and the scans agree: driving straight, the range straight ahead (beam 180)
  // shrinks by the distance the odometry says the robot moved.
  const double ratio = straight_ahead_ratio(log, odo);
  EXPECT_GT(ratio, 0.8);
  EXPECT_LT(ratio, 1.25);
}

TEST(ScanLinesRealData, TelecomFacultyLoop) {
  // 2006-01ENE-21-SENA_Telecom Faculty_one_loop_only.rawlog: a large hall and corridors,
  // with columns, people and furniture (clutter). Measured: 8.97 lines per scan, 62.9 %
  // inliers, 12.7 mm RMS.
  check_log({"telecom_faculty", 225, 71913, 224, 7, 11, 0.58});
}

TEST(ScanLinesRealData, UwbLocalizationRoom) {
  // uwb_ro-localization_demo.rawlog: a lab room. Measured: 9.97 lines per scan, 86.3 %
  // inliers, 10.5 mm RMS.
  check_log({"uwb_localization", 343, 123405, 342, 8, 12, 0.8});
}

}  // namespace
