// Point clouds from a moving platform (thesis sec. 4.1): the options, the thesis's
// configuration and the pipeline's driver, which runs the stages of
// motion_correction_stages.cpp in order and times them.
#include "chronoscan/laser/motion_correction.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "motion_correction_detail.hpp"

namespace chronoscan::laser {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// "prefix." + a nested options' message, without its own "SomethingOptions." head.
std::string nested(const std::string& prefix, const std::string& message) {
  if (message.empty()) return message;
  std::string_view m = message;
  const std::size_t dot = m.find('.');
  const std::size_t space = m.find(' ');
  if (dot != std::string_view::npos && dot < space && dot >= 7 && m.substr(dot - 7, 7) == "Options")
    m.remove_prefix(dot + 1);
  return prefix + "." + std::string(m);
}

std::string validate_points(const PointOptions& p) {
  if (!(std::isfinite(p.min_range_m) && p.min_range_m >= 0)) return "min_range_m must be >= 0";
  if (!(std::isfinite(p.max_range_m) && p.max_range_m > p.min_range_m))
    return "max_range_m must be > min_range_m";
  if (!std::isfinite(p.time_shift_s)) return "time_shift_s must be finite";
  if (p.threads < 0) return "threads must be >= 0";
  return "";
}

}  // namespace

std::string CorrectionOptions::validate() const {
  const std::pair<const char*, std::string> parts[] = {
      {"points", validate_points(points)},
      {"subclouds", subclouds.validate()},
      {"lines", lines.validate()},
      {"planes", planes.validate()},
      {"tilt", tilt.validate()},
      {"yaw", yaw.validate()},
      {"tilt_smoothing", tilt_smoothing.validate()},
      {"yaw_smoothing", yaw_smoothing.validate()},
  };
  for (const auto& [prefix, message] : parts)
    if (!message.empty()) return nested(prefix, message);
  if (!(std::isfinite(trajectory_hz) && trajectory_hz > 0)) return "trajectory_hz must be > 0";
  if (!(max_unobservable_fraction >= 0 && max_unobservable_fraction <= 1))
    return "max_unobservable_fraction must be in [0, 1]";
  if (!(max_unobservable_gap_s > 0)) return "max_unobservable_gap_s must be > 0";
  if (passes < 1 || passes > 10) return "passes must be in [1, 10]";
  if (threads < 0) return "threads must be >= 0";
  return "";
}

CorrectionOptions thesis_correction_options() {
  CorrectionOptions o;
  o.tilt_smoothing.method = SmoothingMethod::kPolynomial;
  o.tilt_smoothing.degree = 4;
  o.yaw_smoothing.method = SmoothingMethod::kPolynomial;
  o.yaw_smoothing.degree = 4;
  o.yaw.mode = YawMode::kPairs;
  o.tilt.lambda = 1;
  o.passes = 1;
  return o;
}

CorrectionResult correct_motion(const MotionInput& input, const Odometry& odometry,
                                const CorrectionOptions& options, common::LogSink* log_sink) {
  if (const std::string m = options.validate(); !m.empty())
    throw std::invalid_argument("CorrectionOptions." + m);
  const Clock::time_point start = Clock::now();
  detail::CorrectionRun run{input, odometry, options, log_sink, {}, {}, {}, 0, 0, {}, {}};
  CorrectionTimings& timing = run.result.timings;
  run.check_input();
  common::note(log_sink, "correct: " + std::to_string(input.subclouds.size()) + " sub-clouds, " +
                             std::to_string(input.vehicle.size()) + " points");
  for (std::size_t pass = 0; pass < options.passes; ++pass) {
    if (pass > 0) run.begin_pass();
    Clock::time_point stage = Clock::now();
    run.extract_planes();
    timing.planes_s += seconds_since(stage);
    stage = Clock::now();
    run.estimate_tilts();
    timing.tilt_s += seconds_since(stage);
    stage = Clock::now();
    run.smooth_tilt();
    timing.smooth_s += seconds_since(stage);
    stage = Clock::now();
    if (options.correct_yaw) run.estimate_yaw();
    timing.yaw_s += seconds_since(stage);
    stage = Clock::now();
    run.smooth_yaw();
    run.integrate();
    timing.smooth_s += seconds_since(stage);
  }
  const Clock::time_point stage = Clock::now();
  run.reproject_clouds();
  timing.reproject_s = seconds_since(stage);
  timing.total_s = seconds_since(start);
  return std::move(run.result);
}

CorrectionResult correct_capture(const RawLog& log, const LaserCalibration& calibration,
                                 const Odometry& odometry, const CorrectionOptions& options,
                                 common::LogSink* log_sink) {
  if (const std::string m = options.validate(); !m.empty())
    throw std::invalid_argument("CorrectionOptions." + m);
  const Clock::time_point start = Clock::now();
  PointOptions points = options.points;
  if (points.threads == 0) points.threads = options.threads;
  const MotionInput input = prepare_motion_input(log, calibration, points, options.subclouds);
  const double prepare_s = seconds_since(start);
  common::note(log_sink, "correct: " + std::to_string(input.vehicle.size()) + " points in " +
                             std::to_string(input.subclouds.size()) + " half nods");
  CorrectionResult result = correct_motion(input, odometry, options, log_sink);
  result.timings.prepare_s = prepare_s;
  result.timings.total_s += prepare_s;
  return result;
}

}  // namespace chronoscan::laser
