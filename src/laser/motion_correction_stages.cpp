// The motion correction's stages (thesis sec. 4.1; motion_correction_detail.hpp): planes per
// sub-cloud, roll and pitch per sub-cloud and their smoothing, yaw slip and its smoothing,
// the corrected trajectory and the re-projected clouds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "chronoscan/common/parallel.hpp"
#include "motion_correction_detail.hpp"

namespace chronoscan::laser::detail {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;
constexpr std::size_t kProgressBatch = 16;      ///< sub-clouds between progress reports
constexpr double kYawIntegrationStep_s = 0.02;  ///< theta(t) sampled this finely
constexpr double kYawKnotSpacing_s = 0.2;       ///< and represented with these knots

unsigned thread_count(int threads) { return threads > 0 ? static_cast<unsigned>(threads) : 0u; }

std::string percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f%%", 100 * fraction);
  return buf;
}

/// The longest stretch of consecutive sub-clouds with weight 0, as "for 3.1 s (t = 4.2 ..
/// 7.3 s, 5 sub-clouds)" if it spans more than `max_gap_s`, else "".
std::string longest_gap(const std::vector<SubCloudEstimate>& subclouds,
                        const std::vector<double>& weight, double max_gap_s) {
  double best = 0, best_t0 = 0, best_t1 = 0;
  std::size_t best_n = 0;
  for (std::size_t k = 0; k < subclouds.size();) {
    if (weight[k] > 0) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e < subclouds.size() && weight[e] == 0) ++e;
    const double t0 = subclouds[k].t_begin_s, t1 = subclouds[e - 1].t_end_s;
    if (t1 - t0 > best) best = t1 - t0, best_t0 = t0, best_t1 = t1, best_n = e - k;
    k = e;
  }
  if (best <= max_gap_s) return {};
  char buf[96];
  std::snprintf(buf, sizeof buf, "for %.1f s (t = %.1f .. %.1f s, %zu sub-clouds)", best, best_t0,
                best_t1, best_n);
  return buf;
}

/// `value(t)` over [t0, t1] as a near-interpolating spline through samples every
/// kYawIntegrationStep_s.
template <class Value>
SmoothSeries dense_series(double t0_s, double t1_s, Value&& value) {
  const auto steps =
      static_cast<std::size_t>(std::max(1.0, std::ceil((t1_s - t0_s) / kYawIntegrationStep_s)));
  const double h = (t1_s - t0_s) / static_cast<double>(steps);
  std::vector<double> ts(steps + 1), v(steps + 1);
  for (std::size_t i = 0; i <= steps; ++i) {
    ts[i] = t0_s + h * static_cast<double>(i);
    v[i] = value(ts[i]);
  }
  SmoothingOptions dense;
  dense.method = SmoothingMethod::kSpline;
  dense.knot_spacing_s = kYawKnotSpacing_s;
  dense.lambda = 1e-9;
  return smooth_series(ts, v, {}, dense);
}

/// f beyond its samples' span continued along its end tangents (not held).
double continued(const SmoothSeries& f, double t_s) {
  const double end = std::clamp(t_s, f.t_min(), f.t_max());
  return f(end) + f.derivative(end) * (t_s - end);
}

/// The zero function (an axis or a correction that is not estimated).
SmoothSeries zero_series(const SmoothingOptions& options) {
  return smooth_series({}, {}, {}, options);
}

}  // namespace

void CorrectionRun::check_input() {
  const cloud::PointCloud& c = input.vehicle;
  if (!c.has_times() || c.times.size() != c.size())
    throw std::runtime_error("correct_motion: the capture's points have no times");
  if (input.subclouds.size() < 2)
    throw std::runtime_error("correct_motion: the capture has " +
                             std::to_string(input.subclouds.size()) +
                             " sub-cloud(s) (half nods); at least 2 are needed");
  const auto [lo, hi] = std::minmax_element(c.times.begin(), c.times.end());
  t0_s = *lo;
  t1_s = *hi;
  if (odometry.empty() || odometry.samples.front().t_s > t0_s || odometry.samples.back().t_s < t1_s)
    throw std::runtime_error("correct_motion: the odometry (" +
                             (odometry.empty()
                                  ? std::string("no samples")
                                  : std::to_string(odometry.samples.front().t_s) + " s to " +
                                        std::to_string(odometry.samples.back().t_s) + " s") +
                             ") does not cover the capture's points (" + std::to_string(t0_s) +
                             " s to " + std::to_string(t1_s) + " s)");
  odometry_trajectory = laser::odometry_trajectory(odometry);
  points_trajectory = odometry_trajectory;
  result.odometry = odometry_trajectory;
  result.subclouds.resize(input.subclouds.size());
  for (std::size_t k = 0; k < input.subclouds.size(); ++k) {
    const SubCloud& sub = input.subclouds[k];
    SubCloudEstimate& e = result.subclouds[k];
    e.t_begin_s = sub.t_begin_s;
    e.t_mid_s = sub.t_mid_s;
    e.t_end_s = sub.t_end_s;
  }
}

void CorrectionRun::extract_planes() {
  const std::size_t n = input.subclouds.size();
  planes.assign(n, {});
  for (std::size_t begin = 0; begin < n; begin += kProgressBatch) {
    const std::size_t end = std::min(n, begin + kProgressBatch);
    common::parallel_for(
        end - begin,
        [&](std::size_t b, std::size_t e) {
          std::vector<Vec3> points;
          std::vector<std::size_t> slice_of;
          for (std::size_t k = begin + b; k < begin + e; ++k) {
            const SubCloud& sub = input.subclouds[k];
            subcloud_points(input, sub, points_trajectory, sub.t_mid_s, points, &slice_of);
            const std::vector<Line3> lines =
                subcloud_lines(input, sub, points, slice_of, options.lines);
            planes[k] = planes_from_lines(lines, points, options.planes);
            result.subclouds[k].points = points.size();
            result.subclouds[k].lines = lines.size();
            result.subclouds[k].planes = planes[k].size();
          }
        },
        thread_count(options.threads), 1);
    common::progress(log, "correct", end, n);
  }
}

void CorrectionRun::estimate_tilts() {
  if (!options.correct_tilt) return;
  common::parallel_for(
      planes.size(),
      [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) {
          std::vector<PlaneNormal> normals;
          for (const ScanPlane& p : planes[k])
            if (p.area_m2 > 0) normals.push_back({p.normal, p.area_m2});
          result.subclouds[k].tilt = estimate_tilt(normals, options.tilt);
        }
      },
      thread_count(options.threads), 1);
}

void CorrectionRun::smooth_tilt() {
  const std::size_t n = result.subclouds.size();
  std::vector<double> t(n), roll(n), pitch(n), w_roll(n), w_pitch(n);
  std::size_t roll_missing = 0, pitch_missing = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const VerticalityResult& v = result.subclouds[k].tilt;
    t[k] = result.subclouds[k].t_mid_s;
    roll[k] = v.tilt.roll_rad;
    pitch[k] = v.tilt.pitch_rad;
    w_roll[k] = v.roll_observable ? 1.0 : 0.0;  // an unobservable axis' sample says nothing
    w_pitch[k] = v.pitch_observable ? 1.0 : 0.0;
    roll_missing += v.roll_observable ? 0 : 1;
    pitch_missing += v.pitch_observable ? 0 : 1;
  }
  const auto check_axis = [&](const char* axis, const char* normals_along, std::size_t missing,
                              bool& observable) {
    const double fraction = static_cast<double>(missing) / static_cast<double>(n);
    if (!options.correct_tilt) return;
    if (fraction <= options.max_unobservable_fraction) {
      const std::vector<double>& w = axis[0] == 'r' ? w_roll : w_pitch;
      if (const std::string gap = longest_gap(result.subclouds, w, options.max_unobservable_gap_s);
          !gap.empty())
        result.warnings.push_back(std::string(axis) + " unobservable " + gap +
                                  ": interpolated there from the sub-clouds around it");
      return;
    }
    observable = false;
    result.warnings.push_back(std::string(axis) + " unobservable in " + percent(fraction) +
                              " of sub-clouds: the vertical planes' normals lie along the " +
                              "vehicle's " + normals_along + " axis (eq. 4.7); " + axis +
                              " held at zero");  // in the result (the caller reports it once)
  };
  // Roll (about x) is seen by planes facing along y, pitch by planes facing along x.
  check_axis("roll", "x", roll_missing, result.roll_observable);
  check_axis("pitch", "y", pitch_missing, result.pitch_observable);
  const bool roll_on = options.correct_tilt && result.roll_observable;
  const bool pitch_on = options.correct_tilt && result.pitch_observable;
  result.roll = roll_on ? smooth_series(t, roll, w_roll, options.tilt_smoothing)
                        : zero_series(options.tilt_smoothing);
  result.pitch = pitch_on ? smooth_series(t, pitch, w_pitch, options.tilt_smoothing)
                          : zero_series(options.tilt_smoothing);
}

void CorrectionRun::estimate_yaw() {
  const std::size_t n = planes.size();
  std::vector<std::vector<PlaneSighting>> sightings(n);
  std::vector<double> t(n);
  // Planes farther than this from vertical after the tilt correction are not walls.
  const double limit_deg =
      options.tilt.outlier_deg > 0 ? options.tilt.outlier_deg : options.tilt.near_vertical_deg;
  const double max_z = std::sin(limit_deg * kDeg);
  for (std::size_t k = 0; k < n; ++k) {
    t[k] = result.subclouds[k].t_mid_s;
    const Eigen::Matrix3d R_level = tilt_rotation({result.roll(t[k]), result.pitch(t[k])});
    const Isometry3 T_world = odometry_trajectory.at(t[k]);
    for (const ScanPlane& p : planes[k]) {
      const Vec3 n_level = R_level * p.normal;
      if (!(std::abs(n_level.z()) <= max_z) || !(p.area_m2 > 0)) continue;
      Vec3 n_world = T_world.linear() * n_level;
      n_world.z() = 0;
      PlaneSighting s;
      s.normal = n_world.normalized();
      s.centroid = T_world * (R_level * p.centroid);
      s.offset_m = s.normal.dot(s.centroid);
      s.area_m2 = p.area_m2;
      sightings[k].push_back(s);
    }
  }
  yaw = estimate_yaw_slip(sightings, t, options.yaw);
  for (std::size_t k = 0; k < n; ++k) {
    result.subclouds[k].yaw_matches = yaw.matches[k];
    result.subclouds[k].yaw_correction_rad = yaw.correction_rad[k];
    result.subclouds[k].yaw_rate_rad_s = yaw.rate_rad_s[k];
  }
}

void CorrectionRun::smooth_yaw() {
  if (!options.correct_yaw) {
    result.yaw_correction = zero_series(options.yaw_smoothing);
    return;
  }
  const std::size_t n = yaw.t_s.size();
  std::vector<double> w(n);
  for (std::size_t k = 0; k < n; ++k) w[k] = k == 0 || yaw.matches[k] > 0 ? 1.0 : 0.0;
  const bool pairs = options.yaw.mode == YawMode::kPairs;
  if (pairs) w[0] = 0;  // omega_0 is not a measurement
  // Tracks smooth theta_k; pairs (the thesis) smooth omega_k and integrate omega(t).
  const SmoothSeries fit =
      smooth_series(yaw.t_s, pairs ? yaw.rate_rad_s : yaw.correction_rad, w, options.yaw_smoothing);
  const double ta = yaw.t_s.front(), tb = yaw.t_s.back();
  const bool extend = options.extrapolate_yaw;
  // theta(t) over the capture: beyond the first and last mid times either held or continued
  // at the end rates; then anchored at theta(t0) = 0 (the odometry's heading at the start).
  if (!pairs) {
    const double theta0 = extend ? continued(fit, t0_s) : fit(t0_s);
    result.yaw_correction = dense_series(
        t0_s, t1_s, [&](double t) { return (extend ? continued(fit, t) : fit(t)) - theta0; });
    return;
  }
  // Pairs: theta(t) = the integral of omega(t) from t0 (Simpson's rule on a fine grid), omega
  // held beyond the mid times (extrapolate_yaw) or zero there. dense_series evaluates its
  // function at increasing times, so the integral accumulates step by step.
  const auto omega = [&](double t) { return extend || (t >= ta && t <= tb) ? fit(t) : 0.0; };
  double t_prev = t0_s, theta = 0;
  result.yaw_correction = dense_series(t0_s, t1_s, [&](double t) {
    theta += (t - t_prev) / 6 * (omega(t_prev) + 4 * omega(0.5 * (t_prev + t)) + omega(t));
    t_prev = t;
    return theta;
  });
}

void CorrectionRun::integrate() {
  result.corrected = corrected_trajectory(odometry, result.roll, result.pitch,
                                          result.yaw_correction, t0_s, t1_s, options.trajectory_hz);
}

void CorrectionRun::begin_pass() {
  points_trajectory = result.corrected;
  result.warnings.clear();
  result.roll_observable = result.pitch_observable = true;
  for (SubCloudEstimate& e : result.subclouds) {
    e.tilt = {};
    e.yaw_matches = 0;
    e.yaw_correction_rad = e.yaw_rate_rad_s = 0;
  }
}

void CorrectionRun::reproject_clouds() {
  result.before = reproject(input.vehicle, odometry_trajectory, options.threads);
  result.after = reproject(input.vehicle, result.corrected, options.threads);
}

}  // namespace chronoscan::laser::detail
