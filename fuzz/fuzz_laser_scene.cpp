// libFuzzer target: the nodding laser's text inputs, chosen by the first byte (mod 3):
// 0 = scene file, 1 = trajectory CSV, 2 = calibration JSON (the seed corpus uses the ASCII
// digits '0', '1', '2'). Whatever a parser accepts must format and parse back to the same
// content; failures must be the documented exception naming the source.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace cl = chronoscan::laser;

namespace {

bool starts_with(const char* what, std::string_view prefix) {
  return std::string_view(what).rfind(prefix, 0) == 0;
}

bool near(const cl::Isometry3& a, const cl::Isometry3& b) {
  return (a.translation() - b.translation()).norm() <= 1e-9 * (1 + a.translation().norm()) &&
         (a.linear() - b.linear()).norm() <= 1e-9;
}

void scene(std::string_view text) {
  cl::Scene s;
  try {
    s = cl::parse_scene(text, "fuzz");
  } catch (const cl::SceneError& e) {
    if (!starts_with(e.what(), "fuzz:")) __builtin_trap();
    return;
  }
  const cl::Scene b = cl::parse_scene(cl::format_scene(s), "again");
  if (b.name != s.name || b.planes.size() != s.planes.size() ||
      b.rectangles.size() != s.rectangles.size() || b.boxes.size() != s.boxes.size() ||
      b.cylinders.size() != s.cylinders.size())
    __builtin_trap();
  for (std::size_t i = 0; i < s.planes.size(); ++i) {
    if (std::abs(s.planes[i].normal.norm() - 1) > 1e-12) __builtin_trap();
    if ((b.planes[i].normal - s.planes[i].normal).norm() > 1e-12) __builtin_trap();
  }
  for (std::size_t i = 0; i < s.cylinders.size(); ++i)
    if (b.cylinders[i].radius != s.cylinders[i].radius) __builtin_trap();
}

void trajectory(std::string_view text) {
  cl::Trajectory t;
  try {
    t = cl::parse_trajectory_csv(text, "fuzz");
  } catch (const cl::TrajectoryError& e) {
    if (!starts_with(e.what(), "fuzz:")) __builtin_trap();
    return;
  }
  if (t.empty() || t.times_s.size() != t.T_world_vehicle.size()) __builtin_trap();
  const cl::Trajectory b = cl::parse_trajectory_csv(cl::format_trajectory_csv(t), "again");
  if (b.times_s != t.times_s) __builtin_trap();
  for (std::size_t i = 0; i < t.times_s.size(); ++i)
    if (!near(b.T_world_vehicle[i], t.T_world_vehicle[i])) __builtin_trap();
  // Interpolation stays between the samples and returns proper rotations.
  const double mid = 0.5 * t.times_s.front() + 0.5 * t.times_s.back();
  const cl::Isometry3 p = t.at(mid);
  if (!((p.linear() * p.linear().transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-9))
    __builtin_trap();
}

void calibration(std::string_view text) {
  cl::LaserCalibration c;
  try {
    c = cl::parse_calibration_json(text, "fuzz");
  } catch (const cl::CalibrationError& e) {
    if (!starts_with(e.what(), "fuzz:")) __builtin_trap();
    return;
  }
  const cl::LaserCalibration b =
      cl::parse_calibration_json(cl::format_calibration_json(c), "again");
  if (b.timing.has_value() != c.timing.has_value() ||
      b.mechanics.has_value() != c.mechanics.has_value() ||
      b.T_vehicle_nodder.has_value() != c.T_vehicle_nodder.has_value())
    __builtin_trap();
  if (c.timing && (b.timing->offset_s != c.timing->offset_s ||
                   b.timing->pairing_offset_scans != c.timing->pairing_offset_scans ||
                   b.timing->first_scan_id != c.timing->first_scan_id))
    __builtin_trap();
  if (c.mechanics && (b.mechanics->gamma_min_deg != c.mechanics->gamma_min_deg ||
                      b.mechanics->encoder_v_max != c.mechanics->encoder_v_max))
    __builtin_trap();
  if (c.T_vehicle_nodder && !near(*b.T_vehicle_nodder, *c.T_vehicle_nodder)) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      scene(text);
      break;
    case 1:
      trajectory(text);
      break;
    default:
      calibration(text);
      break;
  }
  return 0;
}
