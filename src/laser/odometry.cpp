// Wheel odometry files and planar poses (odometry.hpp; docs/laser-formats.md, "Odometry
// files"): the odometry input of the moving-platform correction (thesis sec. 4.1.3).
#include "chronoscan/laser/odometry.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/common/atomic_file.hpp"
#include "text_util.hpp"

namespace chronoscan::laser {
namespace {

using detail::num;
using detail::quote;
using detail::trim;

constexpr double kTwoPi = 2 * M_PI;
constexpr const char* kHeader = "t,x,y,yaw";
constexpr const char* kHeaderVelocities = "t,x,y,yaw,v,omega";
constexpr const char* kColumns[6] = {"t", "x", "y", "yaw", "v", "omega"};

/// Splits one CSV line at commas, trimming each field; at most `most` + 1 fields are kept
/// (enough to tell that there are too many).
std::size_t split_fields(std::string_view line, std::string_view* out, std::size_t most) {
  std::size_t n = 0, start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
    if (n <= most) out[n] = trim(line.substr(start, end - start));
    ++n;
    if (comma == std::string_view::npos) return n;
    start = comma + 1;
  }
}

/// The parser's state: the source name, the line number, the header's column count.
struct OdometryParser {
  std::string_view source;
  std::size_t line_no = 0;
  std::size_t columns = 0;  ///< 0 until the header is read; then 4 or 6
  Odometry odometry;

  [[noreturn]] void fail(const std::string& what) const {
    throw OdometryError(std::string(source) + ":" + std::to_string(line_no) + ": " + what);
  }
  void header(std::string_view line);
  void sample(std::string_view line);
  double field(std::string_view token, std::size_t column) const;
  double unwrap(double yaw) const;
};

void OdometryParser::header(std::string_view line) {
  std::string_view f[7];
  const std::size_t n = split_fields(line, f, 6);
  bool ok = n == 4 || n == 6;
  for (std::size_t i = 0; ok && i < n; ++i) ok = f[i] == kColumns[i];
  if (!ok)
    fail("expected the header '" + std::string(kHeader) + "' or '" + kHeaderVelocities +
         "', found " + quote(line));
  columns = n;
}

double OdometryParser::field(std::string_view token, std::size_t column) const {
  double v = 0;
  const common::NumberStatus status = common::parse_real(token, &v);
  const std::string name = kColumns[column];
  if (status == common::NumberStatus::kOutOfRange)
    fail(name + ": " + quote(token) + " is out of range");
  if (status == common::NumberStatus::kNotANumber)
    fail(name + ": " + quote(token) + " is not a number");
  if (status == common::NumberStatus::kNotFinite)
    fail(name + ": " + quote(token) + " is not finite");
  return v;
}

// Unwrapping: the file may wrap the heading into (-pi, pi] (or any range); in memory
// consecutive samples differ by at most pi. A value already within pi of the previous one is
// kept exactly, so formatting and parsing again gives the same numbers.
double OdometryParser::unwrap(double yaw) const {
  if (odometry.samples.empty()) return yaw;
  const double prev = odometry.samples.back().yaw_rad;
  const double d = yaw - prev;
  if (std::abs(d) <= M_PI) return yaw;
  // Both reduced first: the difference of two huge headings must not overflow.
  return prev + std::remainder(std::remainder(yaw, kTwoPi) - std::remainder(prev, kTwoPi), kTwoPi);
}

void OdometryParser::sample(std::string_view line) {
  std::string_view f[7];
  const std::size_t n = split_fields(line, f, 6);
  if (n != columns)
    fail("expected " + std::to_string(columns) + " fields, found " + std::to_string(n));
  double v[6] = {0, 0, 0, 0, NAN, NAN};
  for (std::size_t i = 0; i < n; ++i) v[i] = field(f[i], i);
  if (!odometry.samples.empty() && !(v[0] > odometry.samples.back().t_s))
    fail("t: " + num(v[0]) + " does not increase (previous " + num(odometry.samples.back().t_s) +
         ")");
  OdometrySample s;
  s.t_s = v[0];
  s.x_m = v[1];
  s.y_m = v[2];
  s.yaw_rad = unwrap(v[3]);
  s.v_mps = v[4];
  s.omega_rad_s = v[5];
  odometry.samples.push_back(s);
}

/// `a` wrapped into (-pi, pi].
double wrap_pi(double a) {
  double w = std::remainder(a, kTwoPi);
  if (w <= -M_PI) w += kTwoPi;
  if (w > M_PI) w -= kTwoPi;
  return w;
}

}  // namespace

bool Odometry::has_velocities() const {
  return !samples.empty() && std::all_of(samples.begin(), samples.end(), [](const auto& s) {
    return std::isfinite(s.v_mps) && std::isfinite(s.omega_rad_s);
  });
}

// The vehicle's forward axis is its +y (nodder.hpp): turning the vehicle frame by yaw - 90
// degrees about +z points it at heading yaw.
Isometry3 planar_pose(double x_m, double y_m, double yaw_rad) {
  Isometry3 p = Isometry3::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_rad - 0.5 * M_PI, Vec3::UnitZ()).toRotationMatrix();
  p.translation() = Vec3(x_m, y_m, 0);
  return p;
}

// The yaw of R = Rz(yaw) Ry(pitch) Rx(roll) plus 90 degrees: for a tilted pose built as
// Rz(heading - 90) Ry(pitch) Rx(roll) (platform.hpp) this is `heading` exactly.
double heading_rad(const Eigen::Matrix3d& R_world_vehicle) {
  const double yaw_deg = rpy_deg_from_rotation(R_world_vehicle).z();
  return wrap_pi(yaw_deg * M_PI / 180 + 0.5 * M_PI);
}

Trajectory odometry_trajectory(const Odometry& odometry) {
  if (odometry.empty()) throw std::invalid_argument("odometry_trajectory: empty odometry");
  Trajectory tr;
  tr.times_s.reserve(odometry.samples.size());
  tr.T_world_vehicle.reserve(odometry.samples.size());
  for (const OdometrySample& s : odometry.samples) {
    tr.times_s.push_back(s.t_s);
    tr.T_world_vehicle.push_back(planar_pose(s.x_m, s.y_m, s.yaw_rad));
  }
  return tr;
}

Odometry parse_odometry_csv(std::string_view text, std::string_view source_name) {
  OdometryParser p;
  p.source = source_name;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    const std::string_view line = trim(text.substr(pos, end - pos));
    ++p.line_no;
    pos = end + 1;
    if (!line.empty() && line.front() != '#') {
      if (p.columns == 0)
        p.header(line);
      else
        p.sample(line);
    }
    if (nl == std::string_view::npos) break;
  }
  if (p.columns == 0)
    p.fail("expected the header '" + std::string(kHeader) + "' or '" + kHeaderVelocities +
           "', found the end of the file");
  if (p.odometry.samples.empty()) p.fail("no samples");
  return std::move(p.odometry);
}

Odometry read_odometry_csv(const std::string& path) {
  return parse_odometry_csv(common::read_file_as<OdometryError>(path), path);
}

std::string format_odometry_csv(const Odometry& odometry) {
  const bool velocities = odometry.has_velocities();
  std::string out = std::string(velocities ? kHeaderVelocities : kHeader) + "\n";
  for (const OdometrySample& s : odometry.samples) {
    out += num(s.t_s) + "," + num(s.x_m) + "," + num(s.y_m) + "," + num(s.yaw_rad);
    if (velocities) out += "," + num(s.v_mps) + "," + num(s.omega_rad_s);
    out += "\n";
  }
  return out;
}

}  // namespace chronoscan::laser
