// Fig. 4.6 (SVG), fig. 4.8 (PNGs) and the JSON report of the moving-platform correction, on
// a hand-made CorrectionResult (no pipeline): the SVG is well-formed XML with every series,
// the PNGs have the asked size and share one scale, the report carries the estimates.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/experiments/correction_plots.hpp"
#include "chronoscan/experiments/correction_report.hpp"
#include "chronoscan/laser/smoothing.hpp"

namespace cl = chronoscan::laser;
namespace ex = chronoscan::experiments;
using chronoscan::cloud::Vec3;
using nlohmann::json;

namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr double kHalfNod = 0.6;  // s

double true_roll(double t) { return 0.01 + 0.002 * t; }    // rad, a line: fitted exactly
double true_pitch(double t) { return -0.02 + 0.001 * t; }  // rad
double true_theta(double t) { return 0.004 * t; }          // rad: 0.23 deg/s of slip

// A 10 x 10 x 3 m room's walls (and floor), seen from the origin; the walls do not depend
// on `floor`.
chronoscan::cloud::PointCloud room(std::uint64_t seed, bool floor) {
  std::mt19937_64 rng(seed), floor_rng(seed + 1000);
  std::uniform_real_distribution<double> u(-5, 5), h(0.3, 3);
  chronoscan::cloud::PointCloud c;
  for (int i = 0; i < 4000; ++i) {
    const double a = u(rng), z = h(rng);
    switch (i % 4) {
      case 0:
        c.points.emplace_back(a, 5, z);
        break;
      case 1:
        c.points.emplace_back(a, -5, z);
        break;
      case 2:
        c.points.emplace_back(5, a, z);
        break;
      default:
        c.points.emplace_back(-5, a, z);
        break;
    }
    if (floor) c.points.emplace_back(u(floor_rng), u(floor_rng), 0.01 * (i % 3));
  }
  return c;
}

cl::Isometry3 turned(const cl::Isometry3& T, double dyaw_rad, const Vec3& shift_m) {
  cl::Isometry3 out = T;
  out.linear() = Eigen::AngleAxisd(dyaw_rad, Vec3::UnitZ()).toRotationMatrix() * T.linear();
  out.translation() += shift_m;
  return out;
}

cl::CorrectionResult hand_made(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.002);
  cl::CorrectionResult r;
  std::vector<double> t, roll, pitch, theta;
  for (std::size_t k = 0; k < n; ++k) {
    cl::SubCloudEstimate e;
    e.t_begin_s = kHalfNod * static_cast<double>(k);
    e.t_end_s = e.t_begin_s + kHalfNod;
    e.t_mid_s = e.t_begin_s + 0.5 * kHalfNod;
    e.points = 1000 + k;
    e.lines = 40;
    e.planes = 3 + k % 2;
    e.tilt.tilt.roll_rad = true_roll(e.t_mid_s) + noise(rng);
    e.tilt.tilt.pitch_rad = true_pitch(e.t_mid_s) + noise(rng);
    e.tilt.roll_observable = k % 4 != 3;  // every fourth sub-cloud sees one wall direction
    e.tilt.pitch_observable = true;
    e.yaw_matches = k == 5 ? 0 : 2;
    e.yaw_correction_rad = true_theta(e.t_mid_s);
    e.yaw_rate_rad_s = k == 0 ? 0 : 0.004;
    t.push_back(e.t_mid_s);
    roll.push_back(true_roll(e.t_mid_s));
    pitch.push_back(true_pitch(e.t_mid_s));
    theta.push_back(true_theta(e.t_mid_s));
    r.subclouds.push_back(e);
  }
  cl::SmoothingOptions poly;
  poly.method = cl::SmoothingMethod::kPolynomial;
  r.roll = cl::smooth_series(t, roll, {}, poly);
  r.pitch = cl::smooth_series(t, pitch, {}, poly);
  r.yaw_correction = cl::smooth_series(t, theta, {}, poly);
  const double t1 = kHalfNod * static_cast<double>(n);
  r.odometry = cl::straight_line_trajectory(0.5, 0, t1, 0.05);
  r.corrected = r.odometry;
  for (std::size_t i = 0; i < r.corrected.times_s.size(); ++i) {
    const double f = r.corrected.times_s[i] / t1;  // 3 deg and (0.3, 0.4) m by the end
    r.corrected.T_world_vehicle[i] =
        turned(r.odometry.T_world_vehicle[i], f * 3 / kDeg, Vec3(0.3 * f, 0.4 * f, 0));
  }
  r.after = room(seed, true);
  r.before = r.after;
  for (auto& p : r.before.points) p = Eigen::AngleAxisd(0.05, Vec3::UnitX()) * p;
  r.roll_observable = true;
  r.warnings = {"roll unobservable in 25% of sub-clouds"};
  r.timings.total_s = 0.25;
  r.timings.planes_s = 0.1;
  return r;
}

// A minimal XML well-formedness check: tags nest and close, one root element.
bool well_formed_xml(const std::string& s, std::string* why) {
  std::vector<std::string> stack;
  int roots = 0;
  for (std::size_t i = s.find('<'); i != std::string::npos; i = s.find('<', i)) {
    if (s.compare(i, 4, "<!--") == 0) {
      i = s.find("-->", i);
      if (i == std::string::npos) return *why = "unclosed comment", false;
      continue;
    }
    const std::size_t close = s.find('>', i);
    if (close == std::string::npos) return *why = "unclosed tag", false;
    if (s[i + 1] == '?' || s[i + 1] == '!') {
      i = close;
      continue;
    }
    const bool end = s[i + 1] == '/';
    const std::size_t n0 = i + (end ? 2 : 1);
    const std::size_t n1 = s.find_first_of(" \t\n/>", n0);
    const std::string name = s.substr(n0, n1 - n0);
    if (end) {
      if (stack.empty() || stack.back() != name) return *why = "mismatched </" + name + ">", false;
      stack.pop_back();
    } else if (s[close - 1] != '/') {
      if (stack.empty()) ++roots;
      stack.push_back(name);
    } else if (stack.empty()) {
      ++roots;
    }
    i = close;
  }
  if (!stack.empty()) return *why = "unclosed <" + stack.back() + ">", false;
  if (roots != 1) return *why = std::to_string(roots) + " root elements", false;
  return true;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t i = s.find(what); i != std::string::npos; i = s.find(what, i + 1)) ++n;
  return n;
}

// PNG signature and IHDR's width and height.
void expect_png(const std::string& png, int width, int height) {
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(png[at]) << 24) |
           (static_cast<unsigned char>(png[at + 1]) << 16) |
           (static_cast<unsigned char>(png[at + 2]) << 8) | static_cast<unsigned char>(png[at + 3]);
  };
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(be32(16), width);
  EXPECT_EQ(be32(20), height);
}

}  // namespace

TEST(CorrectionPlots, Fig46IsWellFormedSvgWithEverySeries) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const cl::CorrectionResult r = hand_made(8 + 4 * seed, seed);
    const std::string svg = ex::correction_svg(r);
    std::string why;
    EXPECT_TRUE(well_formed_xml(svg, &why)) << why;
    for (const char* s : {"roll [deg]", "pitch [deg]", "yaw rate [deg/s]", "time [s]",
                          "per sub-cloud", "smoothed", "(unobservable)", "(no match)"})
      EXPECT_NE(svg.find(s), std::string::npos) << s;
    EXPECT_EQ(svg.find("truth"), std::string::npos);
    // Every raw estimate is a circle: roll and pitch for each sub-cloud, yaw after the first
    // (the legend adds at most one per labelled point series).
    const std::size_t n = r.subclouds.size();
    EXPECT_GE(count(svg, "<circle"), 3 * n - 1);
    EXPECT_LE(count(svg, "<circle"), 3 * n - 1 + 5);
    // With the truth: a dashed line in each panel.
    const std::string with_truth = ex::correction_svg(r, &r.corrected);
    EXPECT_TRUE(well_formed_xml(with_truth, &why)) << why;
    EXPECT_GE(count(with_truth, ">truth<"), 3u);
  }
}

TEST(CorrectionPlots, Fig46WithoutSubcloudsStillRenders) {
  cl::CorrectionResult r;
  std::string why;
  EXPECT_TRUE(well_formed_xml(ex::correction_svg(r), &why)) << why;
}

TEST(CorrectionPlots, Fig48PicturesHaveTheSizeAndShareTheScale) {
  cl::CorrectionResult r = hand_made(10, 4);
  ex::CorrectionViewOptions o;
  o.width = 320;
  o.height = 240;
  const ex::CorrectionViews v = ex::correction_views(r, o);
  for (const std::string* png :
       {&v.plan_before, &v.plan_after, &v.oblique_before, &v.oblique_after})
    expect_png(*png, 320, 240);
  EXPECT_TRUE(v.plan_before != v.plan_after);  // (not EXPECT_NE: no PNG bytes in the log)
  EXPECT_TRUE(v.oblique_before != v.oblique_after);
  // Same cloud before and after: the same pictures (one scale, one colour ramp).
  r.before = r.after;
  const ex::CorrectionViews same = ex::correction_views(r, o);
  EXPECT_TRUE(same.plan_before == same.plan_after);
  EXPECT_TRUE(same.oblique_before == same.oblique_after);
  // The plan view leaves the floor out: the walls alone give the same picture.
  cl::CorrectionResult walls = r;
  walls.before = walls.after = room(4, false);
  const ex::CorrectionViews w = ex::correction_views(walls, o);
  EXPECT_TRUE(w.plan_after == same.plan_after);
  EXPECT_TRUE(w.oblique_after != same.oblique_after);
}

TEST(CorrectionPlots, Fig48RejectsBadOptionsAndEmptyClouds) {
  cl::CorrectionResult r = hand_made(6, 5);
  ex::CorrectionViewOptions o;
  o.clip_fraction = 0.5;
  EXPECT_NE(o.validate().find("clip_fraction"), std::string::npos);
  EXPECT_THROW(ex::correction_views(r, o), std::invalid_argument);
  r.after.points.clear();
  EXPECT_THROW(ex::correction_views(r, {}), std::invalid_argument);
}

TEST(CorrectionReport, JsonCarriesTheEstimatesObservabilityAndFinalPose) {
  for (std::uint64_t seed : {1u, 7u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const cl::CorrectionResult r = hand_made(12, seed);
    cl::CorrectionOptions opt = cl::thesis_correction_options();
    ex::CorrectionReportContext ctx;
    ctx.capture = "cap/raw.cslog";
    ctx.options = &opt;
    const json j = json::parse(ex::correction_report_json(r, ctx));
    EXPECT_EQ(j["format"], "chronoscan-correction-report");
    EXPECT_EQ(j["inputs"]["capture"], "cap/raw.cslog");
    EXPECT_EQ(j["options"]["yaw_mode"], "pairs");
    EXPECT_EQ(j["options"]["tilt_smoothing"], "polynomial");
    EXPECT_EQ(j["subclouds"], 12);
    EXPECT_EQ(j["points"], r.after.size());
    std::size_t planes = 0;
    ASSERT_EQ(j["estimates"].size(), 12u);
    for (std::size_t k = 0; k < 12; ++k) {
      const json& e = j["estimates"][k];
      const cl::SubCloudEstimate& s = r.subclouds[k];
      planes += s.planes;
      EXPECT_DOUBLE_EQ(e["roll_deg"].get<double>(), kDeg * s.tilt.tilt.roll_rad);
      EXPECT_DOUBLE_EQ(e["pitch_deg"].get<double>(), kDeg * s.tilt.tilt.pitch_rad);
      EXPECT_EQ(e["roll_observable"].get<bool>(), s.tilt.roll_observable);
      EXPECT_EQ(e["yaw_matches"], s.yaw_matches);
      EXPECT_NEAR(e["smoothed_roll_deg"].get<double>(), kDeg * true_roll(s.t_mid_s), 1e-6);
    }
    EXPECT_EQ(j["planes"], planes);
    EXPECT_EQ(j["observability"]["roll_unobservable_subclouds"], 3);
    EXPECT_EQ(j["observability"]["pitch_unobservable_subclouds"], 0);
    // The smoothed roll is the line true_roll: its range is its values at the first and last
    // sub-cloud's mid time (the samples' span).
    const double t_first = 0.5 * kHalfNod, t_last = 11.5 * kHalfNod;
    EXPECT_NEAR(j["ranges"]["roll_deg"]["min"].get<double>(), kDeg * true_roll(t_first), 1e-6);
    EXPECT_NEAR(j["ranges"]["roll_deg"]["max"].get<double>(), kDeg * true_roll(t_last), 1e-6);
    EXPECT_NEAR(j["ranges"]["yaw_rate_deg_s"]["min"].get<double>(), kDeg * 0.004, 1e-6);
    EXPECT_EQ(j["warnings"].size(), 1u);
    EXPECT_DOUBLE_EQ(j["timings"]["total_s"].get<double>(), 0.25);
    const json& fp = j["final_pose"];
    EXPECT_NEAR(fp["t_s"].get<double>(), 12 * kHalfNod, 1e-9);
    EXPECT_NEAR(fp["heading_change_deg"].get<double>(), 3, 1e-9);
    EXPECT_NEAR(fp["position_change_m"].get<double>(), 0.5, 1e-9);
    EXPECT_NEAR(
        fp["corrected"]["heading_deg"].get<double>() - fp["odometry"]["heading_deg"].get<double>(),
        3, 1e-9);
  }
}

TEST(CorrectionReport, SummaryNamesTheCountsAndWarnings) {
  cl::CorrectionResult r = hand_made(10, 2);
  r.pitch_observable = false;
  const std::string s = ex::correction_summary(r);
  EXPECT_NE(s.find("10 sub-clouds"), std::string::npos) << s;
  EXPECT_NE(s.find("35 planes"), std::string::npos) << s;
  EXPECT_NE(s.find("pitch"), std::string::npos) << s;
  EXPECT_NE(s.find("(unobservable)"), std::string::npos) << s;
  EXPECT_NE(s.find("warning: roll unobservable"), std::string::npos) << s;
  EXPECT_NE(s.find("+3.00 deg"), std::string::npos) << s;
  // An empty result (no sub-clouds, no trajectory) still gives a report.
  const json j = json::parse(ex::correction_report_json(cl::CorrectionResult{}));
  EXPECT_EQ(j["subclouds"], 0);
  EXPECT_TRUE(j["final_pose"].is_null());
  EXPECT_TRUE(j["ranges"]["roll_deg"].is_null());
}
