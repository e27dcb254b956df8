// Roll and pitch of one sub-cloud from its near-vertical planes (thesis sec. 4.1.1, eqs.
// 4.3-4.7), minimised by Nelder-Mead like the thesis's fminsearch.
#include "chronoscan/laser/verticality.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "chronoscan/common/nelder_mead.hpp"

namespace chronoscan::laser {

namespace {
constexpr double kDegToRad = M_PI / 180.0;
}  // namespace

Eigen::Matrix3d tilt_rotation(const Tilt& tilt) {
  return (Eigen::AngleAxisd(tilt.pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(tilt.roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

// Eq. (4.7).
double regulariser_alpha(const std::vector<PlaneNormal>& planes) {
  double sy = 0, sx = 0;
  for (const PlaneNormal& p : planes) {
    sy += p.area_m2 * std::abs(p.normal.y());
    sx += p.area_m2 * std::abs(p.normal.x());
  }
  if (sx == 0 && sy == 0) return 0.5;
  return 2 / M_PI * std::atan2(sy, sx);
}

// Eq. (4.4) with eq. (4.6): (R n).z = -n.x sin(pitch) + cos(pitch) (n.y sin(roll) + n.z cos(roll)).
double verticality_cost(const std::vector<PlaneNormal>& planes, const Tilt& tilt, double alpha,
                        double lambda) {
  const double sr = std::sin(tilt.roll_rad), cr = std::cos(tilt.roll_rad);
  const double sp = std::sin(tilt.pitch_rad), cp = std::cos(tilt.pitch_rad);
  double num = 0, den = 0;
  for (const PlaneNormal& p : planes) {
    const Vec3& n = p.normal;
    const double z = -n.x() * sp + cp * (n.y() * sr + n.z() * cr);
    num += p.area_m2 * z * z;
    den += p.area_m2;
  }
  const double data = den > 0 ? num / den : 0.0;
  const double w = (1 - alpha) * tilt.roll_rad * tilt.roll_rad +
                   alpha * tilt.pitch_rad * tilt.pitch_rad;  // eq. (4.6)
  return data + lambda * w;
}

std::string VerticalityOptions::validate() const {
  if (!std::isfinite(near_vertical_deg) || !(near_vertical_deg > 0) || near_vertical_deg > 90) {
    return "VerticalityOptions.near_vertical_deg must be in (0, 90]";
  }
  if (!std::isfinite(lambda) || lambda < 0) {
    return "VerticalityOptions.lambda must be finite and >= 0";
  }
  if (!std::isfinite(outlier_deg) || outlier_deg < 0 || outlier_deg > 90) {
    return "VerticalityOptions.outlier_deg must be in [0, 90]";
  }
  if (!std::isfinite(min_information) || min_information < 0 || min_information > 1) {
    return "VerticalityOptions.min_information must be in [0, 1]";
  }
  return {};
}

namespace {

// Angle of the plane with normal n (unit) from vertical after the rotation R.
double off_vertical_rad(const Eigen::Matrix3d& R, const Vec3& n) {
  return std::asin(std::min(1.0, std::abs((R * n).z())));
}

// The usable near-vertical planes: finite, positive area, non-zero normal (made unit),
// within near_vertical_deg of vertical.
std::vector<PlaneNormal> near_vertical(const std::vector<PlaneNormal>& planes,
                                       const VerticalityOptions& options) {
  std::vector<PlaneNormal> out;
  const double max_rad = options.near_vertical_deg * kDegToRad;
  for (const PlaneNormal& p : planes) {
    const double norm = p.normal.norm();
    if (!std::isfinite(norm) || !(norm > 0) || !std::isfinite(p.area_m2) || !(p.area_m2 > 0)) {
      continue;
    }
    const PlaneNormal unit{p.normal / norm, p.area_m2};
    if (off_vertical_rad(Eigen::Matrix3d::Identity(), unit.normal) <= max_rad) out.push_back(unit);
  }
  return out;
}

// Eq. (4.5): Nelder-Mead from (0, 0), with alpha (eq. 4.7) over `planes`.
void fit(const std::vector<PlaneNormal>& planes, double lambda, VerticalityResult& r) {
  r.alpha = regulariser_alpha(planes);
  const auto cost = [&](const std::vector<double>& x) {
    return verticality_cost(planes, Tilt{x[0], x[1]}, r.alpha, lambda);
  };
  common::NelderMeadOptions nm;
  nm.initial_step = 0.02;  // rad, about 1 degree
  nm.x_tolerance = 1e-10;  // rad
  nm.f_tolerance = 1e-16;
  const common::NelderMeadResult m = common::nelder_mead(cost, {0.0, 0.0}, nm);
  r.tilt = Tilt{m.x[0], m.x[1]};
  r.cost = m.value;
  r.iterations += m.iterations;
}

// Drops the plane furthest from vertical after the fit if it is beyond outlier_deg; true if
// one was dropped. One at a time: a gross outlier drags the first fit, so that good planes
// may look bad until it is gone.
bool reject_worst(std::vector<PlaneNormal>& planes, const Tilt& tilt, double outlier_deg) {
  const Eigen::Matrix3d R = tilt_rotation(tilt);
  std::size_t worst = 0;
  double worst_rad = -1;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const double a = off_vertical_rad(R, planes[i].normal);
    if (a > worst_rad) worst_rad = a, worst = i;
  }
  if (!(worst_rad > outlier_deg * kDegToRad)) return false;
  planes.erase(planes.begin() + static_cast<std::ptrdiff_t>(worst));
  return true;
}

// sum A n_y^2 / sum A (roll) and sum A n_x^2 / sum A (pitch), and the flags.
void information(const std::vector<PlaneNormal>& planes, double min_information,
                 VerticalityResult& r) {
  double sa = 0, sy = 0, sx = 0;
  for (const PlaneNormal& p : planes) {
    sa += p.area_m2;
    sy += p.area_m2 * p.normal.y() * p.normal.y();
    sx += p.area_m2 * p.normal.x() * p.normal.x();
  }
  r.roll_information = sa > 0 ? sy / sa : 0.0;
  r.pitch_information = sa > 0 ? sx / sa : 0.0;
  r.roll_observable = sa > 0 && r.roll_information >= min_information;
  r.pitch_observable = sa > 0 && r.pitch_information >= min_information;
}

}  // namespace

VerticalityResult estimate_tilt(const std::vector<PlaneNormal>& planes,
                                const VerticalityOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  VerticalityResult r;
  std::vector<PlaneNormal> used = near_vertical(planes, options);
  if (used.empty()) return r;
  fit(used, options.lambda, r);
  // At most half of the planes are outliers: beyond that there is no majority to trust.
  const std::size_t max_rejected = options.outlier_deg > 0 ? used.size() / 2 : 0;
  while (r.planes_rejected < max_rejected && reject_worst(used, r.tilt, options.outlier_deg)) {
    ++r.planes_rejected;
    fit(used, options.lambda, r);
  }
  r.planes_used = used.size();
  information(used, options.min_information, r);
  return r;
}

}  // namespace chronoscan::laser
