// libFuzzer target: the wheel-odometry CSV (odometry.hpp). Whatever the parser accepts must
// hold strictly increasing finite times, unwrapped headings, and format and parse back to the
// same samples; failures must be OdometryError naming the source.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/laser/odometry.hpp"

namespace cl = chronoscan::laser;

namespace {

bool starts_with(const char* what, std::string_view prefix) {
  return std::string_view(what).rfind(prefix, 0) == 0;
}

/// Headings equal up to a whole number of turns (a step of exactly pi may unwrap either way).
bool same_heading(double a, double b) {
  return a == b || std::abs(std::remainder(a - b, 2 * M_PI)) <= 1e-9 * (1 + std::abs(a));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  cl::Odometry o;
  try {
    o = cl::parse_odometry_csv(text, "fuzz");
  } catch (const cl::OdometryError& e) {
    if (!starts_with(e.what(), "fuzz:")) __builtin_trap();
    return 0;
  }
  if (o.empty()) __builtin_trap();
  for (std::size_t i = 0; i < o.samples.size(); ++i) {
    const cl::OdometrySample& s = o.samples[i];
    if (!std::isfinite(s.t_s) || !std::isfinite(s.x_m) || !std::isfinite(s.y_m) ||
        !std::isfinite(s.yaw_rad))
      __builtin_trap();
    if (i > 0 && !(s.t_s > o.samples[i - 1].t_s)) __builtin_trap();
  }
  const cl::Odometry b = cl::parse_odometry_csv(cl::format_odometry_csv(o), "again");
  if (b.samples.size() != o.samples.size() || b.has_velocities() != o.has_velocities())
    __builtin_trap();
  for (std::size_t i = 0; i < o.samples.size(); ++i) {
    const cl::OdometrySample &s = o.samples[i], &r = b.samples[i];
    if (r.t_s != s.t_s || r.x_m != s.x_m || r.y_m != s.y_m || !same_heading(r.yaw_rad, s.yaw_rad))
      __builtin_trap();
  }
  // The trajectory of it is made of proper rotations.
  const cl::Trajectory tr = cl::odometry_trajectory(o);
  const cl::Isometry3 p = tr.at(0.5 * o.samples.front().t_s + 0.5 * o.samples.back().t_s);
  if (!((p.linear() * p.linear().transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-9))
    __builtin_trap();
  return 0;
}
