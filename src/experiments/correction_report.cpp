// The moving-platform correction's JSON report and printed summary; see correction_report.hpp.
#include "chronoscan/experiments/correction_report.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/odometry.hpp"

namespace chronoscan::experiments {

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr int kRangeSamples = 400;

struct Range {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  void add(double v) { min = std::min(min, v), max = std::max(max, v); }
  bool empty() const { return !(max >= min); }
  json to_json() const { return empty() ? json(nullptr) : json{{"min", min}, {"max", max}}; }
};

// The smoothed roll, pitch (deg) and yaw-correction rate (deg/s), each over its samples'
// span (outside it the series are held flat).
struct Ranges {
  Range roll_deg, pitch_deg, yaw_rate_deg_s;
};

Range sampled(const cl::SmoothSeries& f, bool derivative) {
  Range g;
  const double t0 = f.t_min(), t1 = f.t_max();
  for (int i = 0; i <= kRangeSamples; ++i) {
    const double t = t0 + (t1 - t0) * i / kRangeSamples;
    g.add(kDeg * (derivative ? f.derivative(t) : f(t)));
  }
  return g;
}

Ranges smoothed_ranges(const cl::CorrectionResult& r) {
  if (r.subclouds.empty()) return {};
  return {sampled(r.roll, false), sampled(r.pitch, false), sampled(r.yaw_correction, true)};
}

json estimate_json(const cl::CorrectionResult& r, const cl::SubCloudEstimate& e) {
  const cl::VerticalityResult& v = e.tilt;
  return {{"t_begin_s", e.t_begin_s},
          {"t_mid_s", e.t_mid_s},
          {"t_end_s", e.t_end_s},
          {"points", e.points},
          {"lines", e.lines},
          {"planes", e.planes},
          {"roll_deg", kDeg * v.tilt.roll_rad},
          {"pitch_deg", kDeg * v.tilt.pitch_rad},
          {"alpha", v.alpha},
          {"cost", v.cost},
          {"planes_used", v.planes_used},
          {"planes_rejected", v.planes_rejected},
          {"roll_information", v.roll_information},
          {"pitch_information", v.pitch_information},
          {"roll_observable", v.roll_observable},
          {"pitch_observable", v.pitch_observable},
          {"yaw_matches", e.yaw_matches},
          {"yaw_correction_deg", kDeg * e.yaw_correction_rad},
          {"yaw_rate_deg_s", kDeg * e.yaw_rate_rad_s},
          {"smoothed_roll_deg", kDeg * r.roll(e.t_mid_s)},
          {"smoothed_pitch_deg", kDeg * r.pitch(e.t_mid_s)}};
}

json pose_json(const cl::Isometry3& T) {
  const cl::Vec3 rpy = cl::rpy_deg_from_rotation(T.linear());
  return {{"x_m", T.translation().x()}, {"y_m", T.translation().y()},
          {"z_m", T.translation().z()}, {"roll_deg", rpy.x()},
          {"pitch_deg", rpy.y()},       {"heading_deg", kDeg * cl::heading_rad(T.linear())}};
}

json final_pose_json(const cl::CorrectionResult& r) {
  if (r.corrected.empty()) return nullptr;
  const double t = r.corrected.times_s.back();
  const cl::Isometry3& T = r.corrected.T_world_vehicle.back();
  json j = {{"t_s", t}, {"corrected", pose_json(T)}};
  if (r.odometry.empty()) return j;
  const cl::Isometry3 O = r.odometry.at(t);
  j["odometry"] = pose_json(O);
  j["heading_change_deg"] =
      kDeg * std::remainder(cl::heading_rad(T.linear()) - cl::heading_rad(O.linear()), 2 * M_PI);
  j["position_change_m"] = (T.translation() - O.translation()).norm();
  return j;
}

std::size_t count_unobservable(const cl::CorrectionResult& r, bool roll) {
  return static_cast<std::size_t>(
      std::count_if(r.subclouds.begin(), r.subclouds.end(), [roll](const auto& e) {
        return !(roll ? e.tilt.roll_observable : e.tilt.pitch_observable);
      }));
}

std::size_t total_planes(const cl::CorrectionResult& r) {
  std::size_t n = 0;
  for (const auto& e : r.subclouds) n += e.planes;
  return n;
}

json options_json(const cl::CorrectionOptions& o) {
  return {{"tilt_smoothing", cl::smoothing_method_name(o.tilt_smoothing.method)},
          {"yaw_smoothing", cl::smoothing_method_name(o.yaw_smoothing.method)},
          {"yaw_mode", cl::yaw_mode_name(o.yaw.mode)},
          {"lambda", o.tilt.lambda},
          {"correct_tilt", o.correct_tilt},
          {"correct_yaw", o.correct_yaw},
          {"trajectory_hz", o.trajectory_hz}};
}

}  // namespace

std::string correction_report_json(const cl::CorrectionResult& r,
                                   const CorrectionReportContext& c) {
  json j;
  j["format"] = "chronoscan-correction-report";
  j["version"] = 1;
  j["inputs"] = {{"capture", c.capture},
                 {"calibration", c.calibration},
                 {"odometry", c.odometry},
                 {"output", c.output}};
  j["options"] = c.options ? options_json(*c.options) : json(nullptr);
  j["subclouds"] = r.subclouds.size();
  j["points"] = r.after.size();
  j["planes"] = total_planes(r);
  json est = json::array();
  for (const auto& e : r.subclouds) est.push_back(estimate_json(r, e));
  j["estimates"] = std::move(est);
  j["observability"] = {{"roll", r.roll_observable},
                        {"pitch", r.pitch_observable},
                        {"roll_unobservable_subclouds", count_unobservable(r, true)},
                        {"pitch_unobservable_subclouds", count_unobservable(r, false)}};
  const Ranges g = smoothed_ranges(r);
  j["ranges"] = {{"roll_deg", g.roll_deg.to_json()},
                 {"pitch_deg", g.pitch_deg.to_json()},
                 {"yaw_rate_deg_s", g.yaw_rate_deg_s.to_json()}};
  j["warnings"] = r.warnings;
  const cl::CorrectionTimings& t = r.timings;
  j["timings"] = {{"prepare_s", t.prepare_s}, {"planes_s", t.planes_s},
                  {"tilt_s", t.tilt_s},       {"yaw_s", t.yaw_s},
                  {"smooth_s", t.smooth_s},   {"reproject_s", t.reproject_s},
                  {"total_s", t.total_s}};
  j["final_pose"] = final_pose_json(r);
  return j.dump(2) + "\n";
}

std::string correction_summary(const cl::CorrectionResult& r) {
  std::string s = fmt::format("{} sub-clouds, {} planes, {} points\n", r.subclouds.size(),
                              total_planes(r), r.after.size());
  const Ranges g = smoothed_ranges(r);
  auto range = [](const Range& x, const char* unit) {
    return x.empty() ? std::string("-") : fmt::format("{:+.2f} .. {:+.2f} {}", x.min, x.max, unit);
  };
  s += fmt::format("roll {}{}, pitch {}{}, yaw slip {}\n", range(g.roll_deg, "deg"),
                   r.roll_observable ? "" : " (unobservable)", range(g.pitch_deg, "deg"),
                   r.pitch_observable ? "" : " (unobservable)", range(g.yaw_rate_deg_s, "deg/s"));
  const json fp = final_pose_json(r);
  if (fp.contains("heading_change_deg"))
    s += fmt::format("final pose: heading {:+.2f} deg and {:.3f} m from the odometry's\n",
                     fp["heading_change_deg"].get<double>(), fp["position_change_m"].get<double>());
  const cl::CorrectionTimings& t = r.timings;
  s += fmt::format(
      "time {:.3f} s (prepare {:.3f}, planes {:.3f}, tilt {:.3f}, yaw {:.3f}, smooth {:.3f}, "
      "reproject {:.3f})\n",
      t.total_s, t.prepare_s, t.planes_s, t.tilt_s, t.yaw_s, t.smooth_s, t.reproject_s);
  for (const auto& w : r.warnings) s += "warning: " + w + "\n";
  return s;
}

}  // namespace chronoscan::experiments
