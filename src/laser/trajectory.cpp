// Vehicle trajectories: interpolation, the straight-line generator and the CSV format
// (docs/laser-formats.md, "Trajectory files").
#include "chronoscan/laser/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "chronoscan/common/atomic_file.hpp"
#include "text_util.hpp"

namespace chronoscan::laser {
namespace {

using detail::num;
using detail::quote;
using detail::trim;

constexpr const char* kCsvHeader = "t_s,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg";

[[noreturn]] void fail_at(std::string_view source, std::size_t line, const std::string& what) {
  throw TrajectoryError(std::string(source) + ":" + std::to_string(line) + ": " + what);
}

}  // namespace

Isometry3 Trajectory::at(double t_s) const {
  if (times_s.empty()) throw std::invalid_argument("Trajectory::at: empty trajectory");
  if (times_s.size() != T_world_vehicle.size())
    throw std::invalid_argument("Trajectory::at: times and poses differ in number");
  if (std::isnan(t_s)) throw std::invalid_argument("Trajectory::at: t is NaN");
  if (t_s <= times_s.front()) return T_world_vehicle.front();
  if (t_s >= times_s.back()) return T_world_vehicle.back();
  // times_s[k] <= t < times_s[k + 1]
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(times_s.begin(), times_s.end(), t_s) -
                               times_s.begin()) -
      1;
  const double t0 = times_s[k], t1 = times_s[k + 1];
  double num = t_s - t0, den = t1 - t0;
  if (!std::isfinite(den)) {  // times of opposite sign near the limits of a double
    num = 0.5 * t_s - 0.5 * t0;
    den = 0.5 * t1 - 0.5 * t0;
  }
  const double a = std::clamp(num / den, 0.0, 1.0);
  const Isometry3& p0 = T_world_vehicle[k];
  const Isometry3& p1 = T_world_vehicle[k + 1];
  const Eigen::Quaterniond q0(p0.linear()), q1(p1.linear());
  Isometry3 out = Isometry3::Identity();
  out.linear() = q0.slerp(a, q1).normalized().toRotationMatrix();
  out.translation() = (1 - a) * p0.translation() + a * p1.translation();
  return out;
}

Trajectory straight_line_trajectory(double speed_mps, double t0_s, double t1_s, double step_s) {
  if (!std::isfinite(speed_mps) || !std::isfinite(t0_s) || !std::isfinite(t1_s))
    throw std::invalid_argument("straight_line_trajectory: speed and times must be finite");
  if (!(step_s > 0) || !std::isfinite(step_s))
    throw std::invalid_argument("straight_line_trajectory: step must be > 0");
  if (!(t1_s >= t0_s)) throw std::invalid_argument("straight_line_trajectory: t1 < t0");
  const double steps = std::floor((t1_s - t0_s) / step_s + 1e-9);
  if (steps > 1e8) throw std::invalid_argument("straight_line_trajectory: too many samples");
  const auto n = static_cast<std::size_t>(steps);
  Trajectory tr;
  tr.times_s.reserve(n + 2);
  for (std::size_t k = 0; k <= n; ++k) {
    const double t = k == 0 ? t0_s : std::min(t1_s, t0_s + static_cast<double>(k) * step_s);
    if (!tr.times_s.empty() && !(t > tr.times_s.back())) continue;
    tr.times_s.push_back(t);
  }
  // Cover the whole interval even when the step does not divide it.
  if (tr.times_s.back() < t1_s) tr.times_s.push_back(t1_s);
  tr.T_world_vehicle.reserve(tr.times_s.size());
  for (double t : tr.times_s) {
    Isometry3 p = Isometry3::Identity();
    p.translation() = Vec3(0, speed_mps * (t - t0_s), 0);
    tr.T_world_vehicle.push_back(p);
  }
  return tr;
}

Trajectory parse_trajectory_csv(std::string_view text, std::string_view source_name) {
  std::size_t line_no = 0;
  auto fail = [&](const std::string& what) { fail_at(source_name, line_no, what); };
  static const char* columns[7] = {"t_s", "x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg"};
  Trajectory tr;
  bool have_header = false;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = trim(text.substr(pos, end - pos));
    ++line_no;
    pos = end + 1;
    if (!line.empty() && line.front() != '#') {
      if (!have_header) {
        if (line != kCsvHeader)
          fail("expected the header '" + std::string(kCsvHeader) + "', found " + quote(line));
        have_header = true;
      } else {
        double v[7];
        std::size_t field = 0, start = 0;
        for (;;) {
          const std::size_t comma = line.find(',', start);
          const std::string_view tok = trim(line.substr(
              start, comma == std::string_view::npos ? line.size() - start : comma - start));
          if (field >= 7) fail("more than 7 fields");
          const common::NumberStatus status = common::parse_real(tok, &v[field]);
          if (status == common::NumberStatus::kOutOfRange)
            fail(std::string(columns[field]) + ": " + quote(tok) + " is out of range");
          if (status == common::NumberStatus::kNotANumber)
            fail(std::string(columns[field]) + ": " + quote(tok) + " is not a number");
          if (status == common::NumberStatus::kNotFinite)
            fail(std::string(columns[field]) + ": " + quote(tok) + " is not finite");
          ++field;
          if (comma == std::string_view::npos) break;
          start = comma + 1;
        }
        if (field != 7) fail("expected 7 fields, found " + std::to_string(field));
        if (!tr.times_s.empty() && !(v[0] > tr.times_s.back()))
          fail("t_s: " + num(v[0]) + " does not increase (previous " + num(tr.times_s.back()) +
               ")");
        Isometry3 p = Isometry3::Identity();
        p.linear() = pose_from_xyz_rpy(Vec3::Zero(), Vec3(v[4], v[5], v[6])).linear();
        p.translation() = Vec3(v[1], v[2], v[3]);
        tr.times_s.push_back(v[0]);
        tr.T_world_vehicle.push_back(p);
      }
    }
    if (nl == std::string_view::npos) break;
  }
  if (!have_header)
    fail("expected the header '" + std::string(kCsvHeader) + "', found the end of the file");
  if (tr.times_s.empty()) fail("no poses");
  return tr;
}

Trajectory read_trajectory_csv(const std::string& path) {
  return parse_trajectory_csv(common::read_file_as<TrajectoryError>(path), path);
}

std::string format_trajectory_csv(const Trajectory& trajectory) {
  std::string out = std::string(kCsvHeader) + "\n";
  const std::size_t n = std::min(trajectory.times_s.size(), trajectory.T_world_vehicle.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Isometry3& p = trajectory.T_world_vehicle[i];
    const Vec3 rpy = rpy_deg_from_rotation(p.linear());
    const Vec3 t = p.translation();
    out += num(trajectory.times_s[i]) + "," + num(t.x()) + "," + num(t.y()) + "," + num(t.z()) +
           "," + num(rpy.x()) + "," + num(rpy.y()) + "," + num(rpy.z()) + "\n";
  }
  return out;
}

}  // namespace chronoscan::laser
