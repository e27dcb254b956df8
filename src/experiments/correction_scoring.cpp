// Scoring a moving-platform correction against the simulator's truth (issue 16, "What it
// must show"): attitude and heading errors of a trajectory, and the crispness of the cloud it
// re-projects (distance of each point to the true surface it came from).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

#include "chronoscan/experiments/correction_evaluation.hpp"
#include "chronoscan/laser/scene.hpp"

namespace chronoscan::experiments {
namespace {

double wrap_deg(double a) {
  a = std::remainder(a, 360.0);  // [-180, 180]
  return a;
}

std::uint64_t point_key(double scan_id, double beam) {
  return (static_cast<std::uint64_t>(scan_id) << 16) | static_cast<std::uint64_t>(beam);
}

const cloud::ExtraProperty* find_property(const cloud::PointCloud& c, const char* name) {
  for (const cloud::ExtraProperty& e : c.extra)
    if (e.name == name && e.values.size() == c.size()) return &e;
  return nullptr;
}

}  // namespace

MethodScore score_trajectory(const laser::Trajectory& estimate, const laser::Trajectory& truth,
                             double seconds, double grid_hz) {
  if (estimate.empty() || truth.empty())
    throw std::invalid_argument("score_trajectory: empty trajectory");
  if (!(seconds > 0) || !(grid_hz > 0))
    throw std::invalid_argument("score_trajectory: seconds and grid_hz must be > 0");
  MethodScore s;
  const auto n = static_cast<std::size_t>(std::floor(seconds * grid_hz + 1e-9)) + 1;
  double roll2 = 0, pitch2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = std::min(seconds, static_cast<double>(k) / grid_hz);
    const laser::Vec3 e = laser::rpy_deg_from_rotation(estimate.at(t).linear());
    const laser::Vec3 g = laser::rpy_deg_from_rotation(truth.at(t).linear());
    const double dr = wrap_deg(e.x() - g.x()), dp = wrap_deg(e.y() - g.y());
    roll2 += dr * dr;
    pitch2 += dp * dp;
  }
  s.roll_rms_deg = std::sqrt(roll2 / static_cast<double>(n));
  s.pitch_rms_deg = std::sqrt(pitch2 / static_cast<double>(n));
  const laser::Vec3 e = laser::rpy_deg_from_rotation(estimate.at(seconds).linear());
  const laser::Vec3 g = laser::rpy_deg_from_rotation(truth.at(seconds).linear());
  s.yaw_final_abs_deg = std::abs(wrap_deg(e.z() - g.z()));
  return s;
}

SurfaceTruth surface_truth(const cloud::PointCloud& vehicle, const laser::TruePoints& truth,
                           const laser::Scene& scene, double max_range_m) {
  const cloud::ExtraProperty* sid = find_property(vehicle, "scan_id");
  const cloud::ExtraProperty* beam = find_property(vehicle, "beam");
  if (!sid || !beam)
    throw std::invalid_argument("surface_truth: the cloud has no scan_id/beam properties");
  std::unordered_map<std::uint64_t, std::size_t> index;
  index.reserve(truth.points.size());
  for (std::size_t j = 0; j < truth.points.size(); ++j)
    index.emplace(point_key(truth.scan_id[j], truth.beam[j]), j);
  SurfaceTruth s;
  s.scored.assign(vehicle.size(), 0);
  s.point.assign(vehicle.size(), laser::Vec3::Zero());
  s.normal.assign(vehicle.size(), laser::Vec3::Zero());
  for (std::size_t i = 0; i < vehicle.size(); ++i) {
    const auto it = index.find(point_key(sid->values[i], beam->values[i]));
    if (it == index.end()) continue;
    const std::size_t j = it->second;
    if (truth.mixed[j] || truth.true_range_m[j] > max_range_m) continue;
    const laser::Vec3 ray = truth.points[j] - truth.origins[j];
    const double r = ray.norm();
    if (!(r > 1e-6)) continue;
    const std::optional<laser::RayHit> hit =
        laser::raycast_hit(scene, truth.origins[j], ray / r, r + 0.05, 1e-6);
    if (!hit) continue;
    s.scored[i] = 1;
    s.point[i] = truth.points[j];
    s.normal[i] = hit->normal.normalized();
    ++s.points;
  }
  return s;
}

SurfaceScore score_surface(const cloud::PointCloud& world, const SurfaceTruth& truth) {
  if (world.size() != truth.scored.size())
    throw std::invalid_argument("score_surface: the cloud has " + std::to_string(world.size()) +
                                " points, the truth " + std::to_string(truth.scored.size()));
  SurfaceScore s;
  double surface2 = 0, point2 = 0;
  for (std::size_t i = 0; i < world.size(); ++i) {
    if (!truth.scored[i]) continue;
    const laser::Vec3 d = world.points[i] - truth.point[i];
    const double along = d.dot(truth.normal[i]);
    surface2 += along * along;
    point2 += d.squaredNorm();
    ++s.points;
  }
  if (s.points == 0) {
    s.surface_rms_m = s.point_rms_m = NAN;
    return s;
  }
  s.surface_rms_m = std::sqrt(surface2 / static_cast<double>(s.points));
  s.point_rms_m = std::sqrt(point2 / static_cast<double>(s.points));
  return s;
}

Quantiles quantiles(std::vector<double> values) {
  Quantiles q;
  if (values.empty()) {
    q.p50 = q.p95 = q.mean = NAN;
    return q;
  }
  std::sort(values.begin(), values.end());
  const auto at = [&values](double p) {
    const double x = p * static_cast<double>(values.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(x));
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    return values[lo] + (x - static_cast<double>(lo)) * (values[hi] - values[lo]);
  };
  q.p50 = at(0.5);
  q.p95 = at(0.95);
  double sum = 0;
  for (double v : values) sum += v;
  q.mean = sum / static_cast<double>(values.size());
  return q;
}

}  // namespace chronoscan::experiments
