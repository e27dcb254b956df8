// Reconstructing point clouds (thesis sec. 4.1.3): the corrected trajectory of eq. (4.9) --
// the odometry's increments re-integrated with the heading corrected by theta(t), roll(t)
// and pitch(t) applied -- and the re-projection of every point at its own time.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/common/parallel.hpp"
#include "chronoscan/laser/motion_correction.hpp"

namespace chronoscan::laser {
namespace {

/// The odometry's planar pose at any time: position and (unwrapped) heading interpolated
/// linearly between samples, held outside them.
struct OdometryInterpolator {
  const std::vector<OdometrySample>& s;

  void at(double t, double& x, double& y, double& yaw) const {
    if (t <= s.front().t_s || s.size() == 1) return set(s.front(), x, y, yaw);
    if (t >= s.back().t_s) return set(s.back(), x, y, yaw);
    const auto it = std::upper_bound(s.begin(), s.end(), t,
                                     [](double v, const OdometrySample& o) { return v < o.t_s; });
    const OdometrySample& b = *it;
    const OdometrySample& a = *(it - 1);
    const double u = (t - a.t_s) / (b.t_s - a.t_s);
    x = a.x_m + u * (b.x_m - a.x_m);
    y = a.y_m + u * (b.y_m - a.y_m);
    yaw = a.yaw_rad + u * (b.yaw_rad - a.yaw_rad);
  }
  static void set(const OdometrySample& o, double& x, double& y, double& yaw) {
    x = o.x_m;
    y = o.y_m;
    yaw = o.yaw_rad;
  }
};

/// The output times: t0, t0 + 1/hz, ..., and t1.
std::vector<double> output_times(double t0_s, double t1_s, double hz) {
  std::vector<double> t;
  const auto steps = static_cast<std::size_t>(std::floor((t1_s - t0_s) * hz + 1e-9));
  for (std::size_t j = 0; j <= steps; ++j) t.push_back(t0_s + static_cast<double>(j) / hz);
  if (t.back() < t1_s - 1e-9 / hz) t.push_back(t1_s);
  return t;
}

/// Trajectory::at's interpolation (lerp, slerp; held outside) with the rotations converted to
/// quaternions once and the segment found from the previous one's index (points come in
/// time order): re-projection's inner loop.
struct PoseInterpolator {
  const Trajectory& trajectory;
  std::vector<Eigen::Quaterniond> q;

  explicit PoseInterpolator(const Trajectory& t) : trajectory(t) {
    q.reserve(t.T_world_vehicle.size());
    for (const Isometry3& T : t.T_world_vehicle) q.emplace_back(T.linear());
  }
  /// `hint`: the segment of the previous call (updated).
  Isometry3 at(double t_s, std::size_t& hint) const {
    const std::vector<double>& ts = trajectory.times_s;
    if (!(t_s > ts.front())) return trajectory.T_world_vehicle.front();
    if (t_s >= ts.back()) return trajectory.T_world_vehicle.back();
    std::size_t k = std::min(hint, ts.size() - 2);
    if (!(ts[k] <= t_s && t_s < ts[k + 1])) {
      if (k + 2 < ts.size() && ts[k + 1] <= t_s && t_s < ts[k + 2])
        ++k;
      else
        k = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t_s) - ts.begin()) - 1;
    }
    hint = k;
    const double a = std::clamp((t_s - ts[k]) / (ts[k + 1] - ts[k]), 0.0, 1.0);
    Isometry3 out = Isometry3::Identity();
    out.linear() = q[k].slerp(a, q[k + 1]).normalized().toRotationMatrix();
    out.translation() = (1 - a) * trajectory.T_world_vehicle[k].translation() +
                        a * trajectory.T_world_vehicle[k + 1].translation();
    return out;
  }
};

}  // namespace

// Eq. (4.9): x_hat(t) = integral of dx_v(tau) (+) [0 0 theta(tau)]: each increment of the
// odometry's position turned by the correction at its middle, integrated over the odometry's
// samples and the output times (both are breakpoints, so the piecewise-linear odometry is
// integrated exactly up to theta's variation within an interval).
Trajectory corrected_trajectory(const Odometry& odometry, const SmoothSeries& roll,
                                const SmoothSeries& pitch, const SmoothSeries& yaw_correction,
                                double t0_s, double t1_s, double hz) {
  if (odometry.empty()) throw std::invalid_argument("corrected_trajectory: empty odometry");
  if (!(std::isfinite(hz) && hz > 0))
    throw std::invalid_argument("corrected_trajectory: hz must be > 0");
  if (!(std::isfinite(t0_s) && std::isfinite(t1_s) && t0_s <= t1_s))
    throw std::invalid_argument("corrected_trajectory: need finite t0_s <= t1_s");
  const OdometryInterpolator odo{odometry.samples};
  const std::vector<double> out_t = output_times(t0_s, t1_s, hz);
  Trajectory traj;
  traj.times_s.reserve(out_t.size());
  traj.T_world_vehicle.reserve(out_t.size());
  double x = 0, y = 0, yaw = 0;
  odo.at(t0_s, x, y, yaw);
  double prev_t = t0_s, prev_x = x, prev_y = y;  // the odometry at the previous breakpoint
  double cx = x, cy = y;                         // the corrected position
  auto sample = std::upper_bound(odometry.samples.begin(), odometry.samples.end(), t0_s,
                                 [](double v, const OdometrySample& o) { return v < o.t_s; });
  for (const double t_out : out_t) {
    // Breakpoints up to t_out: the odometry samples before it, then t_out itself.
    for (;;) {
      const bool from_sample = sample != odometry.samples.end() && sample->t_s < t_out;
      const double t = from_sample ? sample->t_s : t_out;
      if (t > prev_t) {
        odo.at(t, x, y, yaw);
        const double theta = yaw_correction(0.5 * (prev_t + t));
        const double dx = x - prev_x, dy = y - prev_y;
        cx += std::cos(theta) * dx - std::sin(theta) * dy;
        cy += std::sin(theta) * dx + std::cos(theta) * dy;
        prev_t = t;
        prev_x = x;
        prev_y = y;
      }
      if (!from_sample) break;
      ++sample;
    }
    odo.at(t_out, x, y, yaw);
    Isometry3 T = planar_pose(cx, cy, yaw + yaw_correction(t_out));
    T.linear() = T.linear() * tilt_rotation({roll(t_out), pitch(t_out)});
    traj.times_s.push_back(t_out);
    traj.T_world_vehicle.push_back(T);
  }
  return traj;
}

cloud::PointCloud reproject(const cloud::PointCloud& vehicle, const Trajectory& trajectory,
                            int threads) {
  if (!vehicle.has_times() || vehicle.times.size() != vehicle.size())
    throw std::invalid_argument("reproject: the points need times");
  if (trajectory.empty() || trajectory.times_s.size() != trajectory.T_world_vehicle.size())
    throw std::invalid_argument("reproject: empty trajectory");
  const PoseInterpolator poses(trajectory);
  const bool viewpoints = vehicle.viewpoints.size() == vehicle.size();
  const bool normals = vehicle.normals.size() == vehicle.size();
  cloud::PointCloud out;  // the attributes that move are written once, by the loop
  out.points.resize(vehicle.size());
  if (viewpoints) out.viewpoints.resize(vehicle.size());
  if (normals) out.normals.resize(vehicle.size());
  out.colors = vehicle.colors;
  out.times = vehicle.times;
  out.extra = vehicle.extra;
  common::parallel_for(
      vehicle.size(),
      [&](std::size_t b, std::size_t e) {
        std::size_t hint = 0;
        for (std::size_t i = b; i < e; ++i) {
          const Isometry3 T = poses.at(vehicle.times[i], hint);
          out.points[i] = T * vehicle.points[i];
          if (viewpoints) out.viewpoints[i] = T * vehicle.viewpoints[i];
          if (normals) out.normals[i] = T.linear() * vehicle.normals[i];
        }
      },
      threads > 0 ? static_cast<unsigned>(threads) : 0u, 4096);
  return out;
}

}  // namespace chronoscan::laser
