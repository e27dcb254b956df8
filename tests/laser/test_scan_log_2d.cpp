// 2D scan logs (docs/laser-formats.md, "2D scan files"): the parser on good and hostile
// text, the round trip, the points of a scan, and line extraction over a log.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/laser/scan_log_2d.hpp"

namespace cl = chronoscan::laser;
using cl::Vec2;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string error_of(const std::string& text) {
  try {
    cl::parse_scan_log_csv(text, "scans.csv");
  } catch (const cl::ScanLogError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(ScanLog2D, RejectsHostileInput) {
  struct Case {
    const char* text;
    const char* message;  ///< expected in the error, after "scans.csv:"
  };
  const Case cases[] = {
      {"", "scans.csv:1: no scans"},
      {"# only a comment\n\n", "scans.csv:3: no scans"},
      {"t,angle_min,angle_step,n,ranges\n", "no scans"},
      {"t,angle,step\n0,0,0.1,1,1\n", "scans.csv:1: expected the header"},
      {"0,0,0.1,3,1,2\n", "scans.csv:1: n = 3 but only 2 ranges follow"},
      {"0,0,0.1,2,1,2,3\n", "n = 2 but more ranges follow"},
      {"0,0,0.1\n", "missing n"},
      {"0,0\n", "missing angle_step"},
      {"nan,0,0.1,1,1\n", "t: 'nan' is not finite"},
      {"0,inf,0.1,1,1\n", "angle_min: 'inf' is not finite"},
      {"0,0,0.1,2,1,-inf\n", "range 1: '-inf' is not finite"},
      {"0,0,0.1,1,1e39\n", "range 0: 9.9999999999999994e+38 is out of range"},
      {"0,0,0.1,1,1e999\n", "range 0: '1e999' is out of range"},
      {"0,0,0.1,99999999999999,1\n", "n: 99999999999999 must be in [1, 100000]"},
      {"0,0,0.1,99999999999999999999999,1\n", "n: '99999999999999999999999' is not an integer"},
      {"0,0,0.1,0\n", "n: 0 must be in"},
      {"0,0,0.1,-3,1\n", "n: -3 must be in"},
      {"0,0,0.1,2.5,1,1\n", "n: '2.5' is not an integer"},
      {"0,0,-0.1,2,1,1\n", "angle_step: -0.10000000000000001 must be > 0"},
      {"0,0,0,2,1,1\n", "angle_step: 0 must be > 0"},
      {"0,1e300,0.1,1,1\n", "within 1000 rad"},
      {"0,0,1e299,100,1,1\n", "within 1000 rad"},
      {"0,,0.1,1,1\n", "angle_min: '' is not a number"},
      {"0,0,0.1,1,abc\n", "range 0: 'abc' is not a number"},
      {"1,0,0.1,1,1\n# fine\n0.5,0,0.1,1,1\n", "scans.csv:3: t: 0.5 decreases (previous 1)"},
      {"0,0,0.1,1,1\nt,angle_min,angle_step,n\n", "scans.csv:2: t: 't' is not a number"},
      {"0x10,0,0.1,1,1\n", "t: '0x10' is not a number"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string e = error_of(c.text);
    EXPECT_EQ(e.rfind("scans.csv:", 0), 0u) << e;
    EXPECT_NE(e.find(c.message), std::string::npos) << e;
  }
}

TEST(ScanLog2D, AcceptsCommentsHeaderSpacesAndCrlf) {
  const cl::ScanLog2D log = cl::parse_scan_log_csv(
      "# from a rawlog\r\n"
      "t,angle_min,angle_step,n,r0,...,r(n-1)\r\n"
      "\r\n"
      " 0.5 , -1.5 , 0.25 , 3 , 1.5 , 0 , -1 \r\n"
      "# a comment between scans\n"
      "0.5,0,1e-2,1,80\n",  // equal times are allowed
      "x");
  ASSERT_EQ(log.scans.size(), 2u);
  EXPECT_EQ(log.scans[0].t_s, 0.5);
  EXPECT_EQ(log.scans[0].angle_min_rad, -1.5);
  EXPECT_EQ(log.scans[0].angle_step_rad, 0.25);
  EXPECT_EQ(log.scans[0].ranges_m, (std::vector<float>{1.5f, 0.0f, -1.0f}));
  EXPECT_EQ(log.scans[1].ranges_m, std::vector<float>{80.0f});
  // The header is optional.
  EXPECT_EQ(cl::parse_scan_log_csv("0,0,0.1,1,2", "x").scans.size(), 1u);
}

TEST(ScanLog2D, FormatParsesBackExactly) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    cl::ScanLog2D log;
    double t = 1e9 * u(rng);
    for (int k = 0; k < 1 + trial % 5; ++k) {
      cl::Scan2D s;
      t += std::abs(u(rng)) * (k % 2);  // some equal stamps
      s.t_s = t;
      s.angle_min_rad = 3 * u(rng);
      s.angle_step_rad = 1e-3 + std::abs(u(rng)) * 0.02;
      const int n = 1 + static_cast<int>(std::abs(u(rng)) * 400);
      for (int i = 0; i < n; ++i)
        s.ranges_m.push_back(static_cast<float>(i % 7 == 0 ? 0 : std::abs(u(rng)) * 81));
      log.scans.push_back(s);
    }
    const cl::ScanLog2D back = cl::parse_scan_log_csv(cl::format_scan_log_csv(log), "again");
    ASSERT_EQ(back.scans.size(), log.scans.size());
    for (std::size_t k = 0; k < log.scans.size(); ++k) {
      EXPECT_EQ(back.scans[k].t_s, log.scans[k].t_s);
      EXPECT_EQ(back.scans[k].angle_min_rad, log.scans[k].angle_min_rad);
      EXPECT_EQ(back.scans[k].angle_step_rad, log.scans[k].angle_step_rad);
      EXPECT_EQ(back.scans[k].ranges_m, log.scans[k].ranges_m);
    }
  }
}

TEST(ScanLog2D, ReadNamesTheFile) {
  const std::string path = "/nonexistent/dir/scans.csv";
  try {
    cl::read_scan_log_csv(path);
    FAIL() << "no exception";
  } catch (const cl::ScanLogError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(ScanLog2D, ScanPointsAtTheBeamAngles) {
  cl::Scan2D s;
  s.angle_min_rad = -kPi / 2;
  s.angle_step_rad = kPi / 2;
  s.ranges_m = {2, 0, 3, -1, 90};  // beams at -90, 0, 90, 180, 270 degrees
  std::vector<std::size_t> beams{42};
  const std::vector<Vec2> p = cl::scan_points(s, 80, &beams);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NEAR((p[0] - Vec2(0, -2)).norm(), 0, 1e-12);
  EXPECT_NEAR((p[1] - Vec2(0, 3)).norm(), 0, 1e-12);
  EXPECT_EQ(beams, (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(cl::scan_points(s, 100).size(), 3u);  // 90 m is in range now
  EXPECT_EQ(cl::scan_points(s, 2.5).size(), 1u);
}

/// Scans of a rectangular room 8 x 6 m seen from (1, 0.5) inside it, 0.5 degree beams over
/// 180 degrees, Gaussian range noise `sigma_m`.
cl::ScanLog2D room_log(std::size_t scans, double sigma_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, sigma_m);
  cl::ScanLog2D log;
  for (std::size_t k = 0; k < scans; ++k) {
    cl::Scan2D s;
    s.t_s = 0.2 * static_cast<double>(k);
    s.angle_min_rad = -kPi / 2;
    s.angle_step_rad = kPi / 360;
    for (int i = 0; i < 361; ++i) {
      const double a = s.angle_min_rad + i * s.angle_step_rad;
      const double c = std::cos(a), d = std::sin(a);
      double r = INFINITY;  // walls x = 3, x = -5, y = 2.5, y = -3.5 around the scanner
      if (c > 1e-9) r = std::min(r, 3 / c);
      if (c < -1e-9) r = std::min(r, -5 / c);
      if (d > 1e-9) r = std::min(r, 2.5 / d);
      if (d < -1e-9) r = std::min(r, -3.5 / d);
      s.ranges_m.push_back(static_cast<float>(r + noise(rng)));
    }
    log.scans.push_back(s);
  }
  return log;
}

TEST(ScanLog2D, LineExtractionStatsOfARoom) {
  const double sigma = 0.01;
  const cl::ScanLog2D log = room_log(6, sigma, 11);
  const cl::LineExtractionStats st = cl::evaluate_line_extraction(log, cl::LineOptions{});
  EXPECT_EQ(st.scans, 6u);
  EXPECT_EQ(st.points, 6u * 361);
  // The half-plane ahead sees three walls: x = 3 and both side walls.
  EXPECT_EQ(st.lines, 18u);
  EXPECT_EQ(st.lines_per_scan_mean, 3);
  EXPECT_EQ(st.lines_per_scan_p50, 3);
  EXPECT_EQ(st.lines_per_scan_p95, 3);
  EXPECT_GT(st.inlier_fraction, 0.97);
  // Perpendicular residuals: range noise seen obliquely, so at most sigma.
  EXPECT_LT(st.residual_rms_m, sigma * 1.05);
  EXPECT_GT(st.residual_rms_m, sigma * 0.3);
  EXPECT_LT(st.residual_p50_m, st.residual_p95_m);
  EXPECT_GT(st.line_length_p50_m, 2.5);
  EXPECT_GE(st.seconds, 0);
  EXPECT_NEAR(st.microseconds_per_scan, st.seconds * 1e6 / 6, 1e-9);
  // Noise-free: the residuals vanish, but for the few returns of the other wall at a corner
  // that lie in the band (an inlier is what lies in the band).
  const auto exact = cl::evaluate_line_extraction(room_log(1, 0, 1), cl::LineOptions{});
  EXPECT_LT(exact.residual_p50_m, 1e-6);
  EXPECT_LT(exact.residual_rms_m, 0.005);
  // Only in-range returns count.
  EXPECT_LT(cl::evaluate_line_extraction(log, {}, 4.0).points, st.points);

  const std::string json = cl::line_stats_json(st);
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
  for (const char* key :
       {"\"scans\": 6", "\"points\": 2166", "\"lines\": 18", "\"lines_per_scan_mean\"",
        "\"inlier_fraction\"", "\"residual_rms_m\"", "\"residual_p95_m\"", "\"line_length_p50_m\"",
        "\"microseconds_per_scan\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;

  cl::LineOptions bad;
  bad.min_points = 0;
  EXPECT_THROW(cl::evaluate_line_extraction(log, bad), std::invalid_argument);
  EXPECT_EQ(cl::evaluate_line_extraction({}, {}).scans, 0u);
}

}  // namespace
