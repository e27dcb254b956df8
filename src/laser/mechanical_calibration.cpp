// Mechanical calibration, thesis sec. 3.3.1 (docs/laser.md, "Mechanical calibration").
#include "chronoscan/laser/mechanical_calibration.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

namespace chronoscan::laser {

namespace {
constexpr double kDeg = M_PI / 180.0;

struct Line {
  double cy = 0, cz = 0;  // a point on it (the centroid)
  double dy = 1, dz = 0;  // unit direction
  double distance(double y, double z) const { return std::abs((y - cy) * dz - (z - cz) * dy); }
};

// Weighted total least squares through the points (weights empty = all 1); *sse = the
// weighted sum of squared distances.
Line fit_line(const std::vector<double>& y, const std::vector<double>& z, double* sse,
              const std::vector<double>& w = {}) {
  const std::size_t n = y.size();
  Line l;
  if (n < 2) {
    if (sse) *sse = 0;
    return l;
  }
  auto wt = [&](std::size_t i) { return w.empty() ? 1.0 : w[i]; };
  double sw = 0, my = 0, mz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sw += wt(i);
    my += wt(i) * y[i];
    mz += wt(i) * z[i];
  }
  my /= sw;
  mz /= sw;
  double syy = 0, szz = 0, syz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = y[i] - my, b = z[i] - mz;
    syy += wt(i) * a * a;
    szz += wt(i) * b * b;
    syz += wt(i) * a * b;
  }
  // Eigen decomposition of [[syy, syz], [syz, szz]] in closed form.
  const double tr = syy + szz, det = syy * szz - syz * syz;
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double small = 0.5 * tr - disc, large = 0.5 * tr + disc;
  if (sse) *sse = std::max(0.0, small);
  // Eigenvector of the large eigenvalue: (syz, large - syy) and (large - szz, syz) both are;
  // take the better conditioned one (the first degenerates for a horizontal line).
  double dy = syz, dz = large - syy;
  if (std::hypot(large - szz, syz) > std::hypot(dy, dz)) {
    dy = large - szz;
    dz = syz;
  }
  if (std::abs(dy) + std::abs(dz) < 1e-300) {
    dy = syy >= szz ? 1 : 0;
    dz = syy >= szz ? 0 : 1;
  }
  const double norm = std::hypot(dy, dz);
  l.cy = my;
  l.cz = mz;
  l.dy = dy / norm;
  l.dz = dz / norm;
  return l;
}

// The wall's residual measured along each return's ray rather than across the line. Range
// noise lies along the rays, so its share of the across-line residual is sigma^2 cos^2 of
// the incidence angle, which changes with Delta and pulls the optimum (by -0.1 deg at
// 15 mm in the calibration room). Along the rays every return carries sigma^2 whatever
// Delta is. Weighted TLS with w = 1 / cos^2(incidence), re-weighted twice.
double range_space_residual(const std::vector<double>& y, const std::vector<double>& z) {
  double sse = 0;
  Line l = fit_line(y, z, &sse);
  std::vector<double> w(y.size());
  for (int it = 0; it < 2; ++it) {
    const double ny = -l.dz, nz = l.dy;
    for (std::size_t i = 0; i < y.size(); ++i) {
      const double r = std::hypot(y[i], z[i]);
      const double c = r > 0 ? (ny * y[i] + nz * z[i]) / r : 1;  // cos(incidence)
      w[i] = 1.0 / std::max(0.05, c * c);
    }
    l = fit_line(y, z, &sse, w);
  }
  return sse;
}

struct StripePoint {
  double r_sin_theta = 0;  // range in the Y-Z plane
  double x = 0;            // r cos theta, along the nod axis
  double u = 0;            // (v - v_min) / (v_max - v_min) at the beam's time
};

void to_yz(const std::vector<StripePoint>& pts, const std::vector<std::size_t>& sel,
           double gmin_deg, double delta_deg, std::vector<double>& y, std::vector<double>& z) {
  y.resize(sel.size());
  z.resize(sel.size());
  for (std::size_t j = 0; j < sel.size(); ++j) {
    const StripePoint& p = pts[sel[j]];
    const double g = (gmin_deg + p.u * delta_deg) * kDeg;
    y[j] = p.r_sin_theta * std::cos(g);
    z[j] = p.r_sin_theta * std::sin(g);
  }
}

// RANSAC line among `candidates` whose direction is within max_angle of `axis_angle`
// (0 = horizontal, 90 = vertical); returns the inliers (indices into pts).
std::vector<std::size_t> ransac_line(const std::vector<double>& y, const std::vector<double>& z,
                                     const std::vector<std::size_t>& candidates, double axis_deg,
                                     double max_angle_deg, double threshold, int iterations,
                                     std::mt19937_64& rng) {
  std::vector<std::size_t> best;
  if (candidates.size() < 2) return best;
  std::uniform_int_distribution<std::size_t> pick(0, candidates.size() - 1);
  for (int it = 0; it < iterations; ++it) {
    const std::size_t a = candidates[pick(rng)], b = candidates[pick(rng)];
    const double dy = y[b] - y[a], dz = z[b] - z[a], len = std::hypot(dy, dz);
    if (len < 0.2) continue;
    double ang = std::atan2(dz, dy) / kDeg;  // (-180, 180]
    if (ang < 0) ang += 180;                 // [0, 180)
    double diff = std::abs(ang - axis_deg);
    diff = std::min(diff, 180 - diff);
    if (diff > max_angle_deg) continue;
    Line l{y[a], z[a], dy / len, dz / len};
    std::vector<std::size_t> in;
    for (std::size_t c : candidates)
      if (l.distance(y[c], z[c]) <= threshold) in.push_back(c);
    if (in.size() > best.size()) best.swap(in);
  }
  return best;
}

// ---- plane method ---------------------------------------------------------------------

struct BandPoint {
  double r = 0, ct = 0, st = 0;  // range, cos and sin of the beam angle
  double u = 0;                  // encoder fraction at the beam's time
};

Vec3 band_point(const BandPoint& b, double gmin_deg, double delta_deg) {
  const double g = (gmin_deg + b.u * delta_deg) * kDeg;
  const double h = b.r * b.st;
  return {b.r * b.ct, h * std::cos(g), h * std::sin(g)};
}

struct PlaneFit {
  Vec3 centre = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  double sse = 0;  // weighted
};

PlaneFit fit_plane(const std::vector<Vec3>& p, const std::vector<double>& w) {
  PlaneFit f;
  double sw = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double wi = w.empty() ? 1.0 : w[i];
    sw += wi;
    f.centre += wi * p[i];
  }
  if (p.size() < 3 || !(sw > 0)) return f;
  f.centre /= sw;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 d = p[i] - f.centre;
    c += (w.empty() ? 1.0 : w[i]) * d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
  f.normal = es.eigenvectors().col(0);
  f.sse = std::max(0.0, es.eigenvalues()(0));
  return f;
}

// The plane residual along the rays (see range_space_residual): the returns' directions
// from the nod axis are p / |p|.
PlaneFit range_space_plane(const std::vector<Vec3>& p) {
  PlaneFit f = fit_plane(p, {});
  std::vector<double> w(p.size());
  for (int it = 0; it < 2; ++it) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double n = p[i].norm();
      const double c = n > 0 ? f.normal.dot(p[i]) / n : 1;
      w[i] = 1.0 / std::max(0.05, c * c);
    }
    f = fit_plane(p, w);
  }
  return f;
}

// RANSAC plane among the candidates whose normal is within max_angle of `axis` (or, with
// perpendicular, within max_angle of perpendicular to it).
std::vector<std::size_t> ransac_plane(const std::vector<Vec3>& p,
                                      const std::vector<std::size_t>& cand, const Vec3& axis,
                                      bool perpendicular, double max_angle_deg, double threshold,
                                      int iterations, std::mt19937_64& rng) {
  std::vector<std::size_t> best;
  if (cand.size() < 3) return best;
  std::uniform_int_distribution<std::size_t> pick(0, cand.size() - 1);
  const double lim = std::cos(max_angle_deg * kDeg), lim_perp = std::sin(max_angle_deg * kDeg);
  for (int it = 0; it < iterations; ++it) {
    const Vec3 &a = p[cand[pick(rng)]], &b = p[cand[pick(rng)]], &c = p[cand[pick(rng)]];
    Vec3 n = (b - a).cross(c - a);
    if (n.norm() < 1e-6) continue;
    n.normalize();
    const double cosang = std::abs(n.dot(axis));
    if (perpendicular ? cosang > lim_perp : cosang < lim) continue;
    std::vector<std::size_t> in;
    for (std::size_t i : cand)
      if (std::abs(n.dot(p[i] - a)) <= threshold) in.push_back(i);
    if (in.size() > best.size()) best.swap(in);
  }
  return best;
}

// Gauss-Newton on the along-ray residuals rho_i = r_i - c / (n . d_i) of returns on one
// plane n . p = c, over the plane and, optionally, Delta; d_i = R dir(theta_i, gamma_min +
// u_i Delta). Range noise is additive in these residuals whatever the geometry, so this is
// the maximum-likelihood fit under Gaussian range noise (the TLS plane is not: it weighs
// noise by the incidence angle).
struct RayPlane {
  double delta_deg = 0;
  Vec3 normal = Vec3::UnitZ();
  double offset = 0;
  double rms = 0;
  double delta_sigma_deg = 0;  // from (J^T J)^-1 s^2
  int iterations = 0;
};

RayPlane ray_plane_fit(const std::vector<BandPoint>& band, const std::vector<std::size_t>& idx,
                       double gmin_deg, double delta_deg, const Eigen::Matrix3d& R, Vec3 n,
                       double c, bool fit_delta) {
  RayPlane out;
  const int np = fit_delta ? 4 : 3;
  double delta = delta_deg;
  if (c < 0) {
    n = -n;
    c = -c;
  }
  // Tukey biweight on the residuals (scale from their MAD), so that a few returns from
  // clutter standing on the floor or against the wall do not tilt the plane.
  std::vector<double> res;
  double tukey_c = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 30; ++it) {
    out.iterations = it + 1;
    if (it > 0 && it % 3 == 0) {
      res.clear();
      for (std::size_t i : idx) {
        const BandPoint& b = band[i];
        const double g = (gmin_deg + b.u * delta) * kDeg;
        const Vec3 d = R * Vec3(b.ct, b.st * std::cos(g), b.st * std::sin(g));
        const double nd = n.dot(d);
        if (nd > 1e-3) res.push_back(std::abs(b.r - c / nd));
      }
      if (res.size() > 10) {
        std::nth_element(res.begin(), res.begin() + static_cast<long>(res.size() / 2), res.end());
        const double mad = res[res.size() / 2];
        tukey_c = std::max(4.685 * 1.4826 * mad, 1e-4);
      }
    }
    // Tangent basis of the unit normal.
    Vec3 t1 = n.unitOrthogonal(), t2 = n.cross(t1);
    Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
    Eigen::Vector4d Jtr = Eigen::Vector4d::Zero();
    double ss = 0;
    for (std::size_t i : idx) {
      const BandPoint& b = band[i];
      const double g = (gmin_deg + b.u * delta) * kDeg;
      const double sg = std::sin(g), cg = std::cos(g);
      const Vec3 d = R * Vec3(b.ct, b.st * cg, b.st * sg);
      const double nd = n.dot(d);
      if (!(nd > 1e-3)) continue;
      const double rho = b.r - c / nd;
      const double k = c / (nd * nd);
      Eigen::Vector4d j;
      j(0) = -1.0 / nd;
      j(1) = k * t1.dot(d);
      j(2) = k * t2.dot(d);
      j(3) = fit_delta ? k * n.dot(R * Vec3(0, -b.st * sg, b.st * cg)) * b.u * kDeg : 0.0;
      double w = 1;
      if (std::isfinite(tukey_c)) {
        const double q = rho / tukey_c;
        w = std::abs(q) < 1 ? (1 - q * q) * (1 - q * q) : 0;
      }
      JtJ += w * j * j.transpose();
      Jtr += w * j * rho;
      ss += w * rho * rho;
    }
    out.rms = std::sqrt(ss / static_cast<double>(std::max<std::size_t>(1, idx.size())));
    if (!fit_delta) JtJ(3, 3) = 1;
    const Eigen::Vector4d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) break;
    c += step(0);
    n = (n + step(1) * t1 + step(2) * t2).normalized();
    if (fit_delta) delta += step(3);
    if (fit_delta && it > 0) {
      const double dof = static_cast<double>(idx.size()) - np;
      const Eigen::Matrix4d cov = JtJ.inverse() * (ss / std::max(1.0, dof));
      out.delta_sigma_deg = std::sqrt(std::max(0.0, cov(3, 3)));
    }
    if (std::abs(step(0)) < 1e-10 && std::abs(step(1)) + std::abs(step(2)) < 1e-12 &&
        std::abs(step(3)) < 1e-9)
      break;
  }
  out.delta_deg = delta;
  out.normal = n;
  out.offset = c;
  return out;
}

}  // namespace

double line_residual(const std::vector<double>& y, const std::vector<double>& z) {
  double sse = 0;
  fit_line(y, z, &sse);
  return sse;
}

namespace {

// calibrate_mechanics in named stages; the state they share lives here. The stripe stages
// follow the thesis (sec. 3.3.1); PlaneStage refines them (kPlane).
struct MechanicsCalibration {
  const RawLog& log;
  const int pairing;
  const MechanicalCalibrationOptions& o;
  MechanicalCalibrationResult r;
  NodderMechanics mech;
  std::vector<double> volts;
  double kmax = 0;
  std::vector<StripePoint> pts;
  std::vector<std::size_t> all, wall, floor;
  std::vector<double> y, z, wy, wz;
  double delta0 = 0, delta = 0, gmin = 0;
  std::mt19937_64 rng;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();

  MechanicsCalibration(const RawLog& l, int p, const MechanicalCalibrationOptions& opt)
      : log(l), pairing(p), o(opt), rng(opt.seed) {}

  // The encoder's observed extremes, and the stripe points with the encoder voltage
  // interpolated at each beam's time (the map from voltage to elevation is linear, so
  // interpolating voltages is the same as angles).
  bool prepare() {
    const TurningPoints tp = find_turning_points(log);
    if (tp.min_voltage.empty() || tp.max_voltage.empty()) {
      r.message = "no complete nod in the encoder stream (capture for longer)";
      return false;
    }
    mech = o.start;
    double lo = 0, hi = 0;
    for (double v : tp.min_voltage) lo += v;
    for (double v : tp.max_voltage) hi += v;
    mech.encoder_v_min = lo / static_cast<double>(tp.min_voltage.size());
    mech.encoder_v_max = hi / static_cast<double>(tp.max_voltage.size());
    volts.resize(log.encoder.size());
    for (std::size_t i = 0; i < volts.size(); ++i) volts[i] = log.encoder[i].voltage;
    const std::vector<StripeSample> stripe = extract_stripe(log, o.stripe);
    pts.reserve(stripe.size());
    kmax = static_cast<double>(volts.size()) - 2;
    for (const StripeSample& s : stripe) {
      const double k = pairing + s.scan_number + s.sweep_fraction;
      if (k < 1 || k > kmax) continue;
      const double v = interpolate_elevation(volts, k);
      pts.push_back({s.range_m * std::sin(s.theta_rad), s.range_m * std::cos(s.theta_rad),
                     (v - mech.encoder_v_min) / (mech.encoder_v_max - mech.encoder_v_min)});
    }
    if (pts.size() < 20) {
      r.message = "only " + std::to_string(pts.size()) + " paired mid-beam returns";
      return false;
    }
    all.resize(pts.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    delta0 = mech.gamma_max_deg - mech.gamma_min_deg;
    to_yz(pts, all, mech.gamma_min_deg, delta0, y, z);
    return true;
  }

  // Selection: the user's regions (under the starting mechanics), else RANSAC proposals:
  // the wall as the best near-vertical line ahead, the floor as the best near-horizontal
  // line below the nod axis among the rest.
  bool select() {
    if (o.wall) {
      for (std::size_t i : all)
        if (o.wall->contains(y[i], z[i])) wall.push_back(i);
    } else {
      std::vector<std::size_t> cand;
      for (std::size_t i : all)
        if (y[i] > 0.5) cand.push_back(i);
      wall = ransac_line(y, z, cand, 90, 35, o.ransac_threshold_m, o.ransac_iterations, rng);
    }
    if (o.floor) {
      for (std::size_t i : all)
        if (o.floor->contains(y[i], z[i])) floor.push_back(i);
    } else {
      // Below the nod axis and in front of the wall (by more than a little: the wall's foot
      // bends away from its line while Delta is still wrong).
      std::vector<double> sy, sz;
      for (std::size_t i : wall) {
        sy.push_back(y[i]);
        sz.push_back(z[i]);
      }
      const Line lw = fit_line(sy, sz, nullptr);
      const double ny = -lw.dz, nz = lw.dy;
      const double origin_side = ny * (0 - lw.cy) + nz * (0 - lw.cz);
      std::vector<std::size_t> cand;
      for (std::size_t i : all) {
        const double side = ny * (y[i] - lw.cy) + nz * (z[i] - lw.cz);
        if (z[i] < -0.1 && side * origin_side > 0 && std::abs(side) > 0.15) cand.push_back(i);
      }
      floor = ransac_line(y, z, cand, 0, 25, o.ransac_threshold_m, o.ransac_iterations, rng);
    }
    if (wall.size() < 10) {
      r.message = "only " + std::to_string(wall.size()) + " wall points selected (need 10)";
      return false;
    }
    if (floor.size() < 10) {
      r.message = "only " + std::to_string(floor.size()) + " floor points selected (need 10)";
      return false;
    }
    return true;
  }

  double cost(const std::vector<std::size_t>& sel, double d) {
    to_yz(pts, sel, mech.gamma_min_deg, d, wy, wz);
    return o.range_space_residual ? range_space_residual(wy, wz) : line_residual(wy, wz);
  }

  // Hierarchical search for Delta: a grid of 21 values, then a grid ten times finer around
  // the best, down to the tolerance. A common offset only rotates the stripe, so the
  // wall's straightness depends on Delta alone.
  double search(const std::vector<std::size_t>& sel, bool record) {
    double centre = delta0, step = 1.0, half = o.search_half_width_deg;
    int levels = 0;
    while (true) {
      ++levels;
      const int n = static_cast<int>(std::ceil(half / step));
      double best = centre, best_cost = std::numeric_limits<double>::infinity();
      for (int i = -n; i <= n; ++i) {
        const double d = centre + i * step;
        if (d <= 0) continue;
        const double c = cost(sel, d);
        if (record && levels == 1) r.cost_curve.emplace_back(d, c);
        if (c < best_cost) {
          best_cost = c;
          best = d;
        }
      }
      centre = best;
      if (step <= o.tolerance_deg) break;
      half = step;
      step /= 10;
    }
    r.levels = levels;
    return centre;
  }

  // Re-select the wall by distance to its line under the fitted Delta; false when too few
  // points would remain.
  bool reselect_wall() {
    to_yz(pts, all, mech.gamma_min_deg, delta, y, z);
    std::vector<double> sy, sz;
    for (std::size_t i : wall) {
      sy.push_back(y[i]);
      sz.push_back(z[i]);
    }
    double sse = 0;
    const Line l = fit_line(sy, sz, &sse);
    const double rms = std::sqrt(sse / static_cast<double>(wall.size()));
    const double thr = std::max(o.refine_threshold_m, 4 * rms);
    std::vector<std::size_t> keep;
    const std::vector<std::size_t>& pool = o.wall ? wall : all;
    for (std::size_t i : pool)
      if (l.distance(y[i], z[i]) <= thr && (o.wall || y[i] > 0.5)) keep.push_back(i);
    // Drop the ends of the stretch: returns within end_trim_m of where the wall meets the
    // floor or the ceiling lie on those, a few cm off the wall's line, and bend the fit.
    if (o.end_trim_m > 0 && keep.size() >= 10) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i : keep) {
        const double s = (y[i] - l.cy) * l.dy + (z[i] - l.cz) * l.dz;
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
      std::vector<std::size_t> inner;
      for (std::size_t i : keep) {
        const double s = (y[i] - l.cy) * l.dy + (z[i] - l.cz) * l.dz;
        if (s >= lo + o.end_trim_m && s <= hi - o.end_trim_m) inner.push_back(i);
      }
      if (inner.size() >= 10) keep.swap(inner);
    }
    if (keep.size() < 10) return false;
    wall.swap(keep);
    return true;
  }

  // Delta from the wall's straightness, with two rounds of re-selection (drops mixed
  // returns at the corners and points the proposal took by chance).
  void fit_delta() {
    delta = search(wall, true);
    for (int round = 0; round < 2; ++round) {
      if (!reselect_wall()) break;
      delta = search(wall, false);
    }
    to_yz(pts, wall, mech.gamma_min_deg, delta, wy, wz);
    r.wall_rms_m = std::sqrt(line_residual(wy, wz) / static_cast<double>(wall.size()));
  }

  Vec3 floor_point(const StripePoint& p, double g) const {
    const double a = (g + p.u * delta) * kDeg;
    return R * Vec3(p.x, p.r_sin_theta * std::cos(a), p.r_sin_theta * std::sin(a));
  }

  double floor_tilt(double g, const std::vector<std::size_t>& sel, Line* line_out) const {
    std::vector<double> fy, fz;
    for (std::size_t i : sel) {
      const Vec3 pv = floor_point(pts[i], g);
      fy.push_back(pv.y());
      fz.push_back(pv.z());
    }
    const Line l = fit_line(fy, fz, nullptr);
    if (line_out) *line_out = l;
    double dy = l.dy, dz = l.dz;
    if (dy < 0) {
      dy = -dy;
      dz = -dz;
    }
    return std::atan2(dz, dy) / kDeg;
  }

  // gamma_min: rotate about the nod axis until the floor's line is horizontal (in the
  // vehicle frame when the mount is tilted).
  void fit_gamma_min() {
    R = mount_transform(log.header).rotation();
    gmin = mech.gamma_min_deg;
    r.floor_tilt_start_deg = floor_tilt(gmin, floor, nullptr);
    for (int it = 0; it < 20; ++it) {
      const double tilt = floor_tilt(gmin, floor, nullptr);
      gmin -= tilt;
      if (std::abs(tilt) < 1e-9) break;
      if (it == 2) {
        // Once close, drop floor outliers (mixed returns at the wall's foot) once.
        Line l;
        floor_tilt(gmin, floor, &l);
        std::vector<std::size_t> keep;
        for (std::size_t i : floor) {
          const Vec3 pv = floor_point(pts[i], gmin);
          if (l.distance(pv.y(), pv.z()) <= o.refine_threshold_m) keep.push_back(i);
        }
        if (keep.size() >= 10) floor.swap(keep);
      }
    }
  }

  void finish(std::size_t wall_points, std::size_t floor_points) {
    mech.gamma_min_deg = gmin;
    mech.gamma_max_deg = gmin + delta;
    r.mechanics = mech;
    r.wall_points = wall_points;
    r.floor_points = floor_points;
    r.wall_selection = wall;
    r.floor_selection = floor;
    r.ok = true;
  }
};

// Beyond the thesis: every return of the beams within band_half_width_deg of straight
// ahead, and planes instead of lines. The stripe result is the starting point and its wall
// and floor lines pick the candidates.
struct PlaneStage {
  MechanicsCalibration& m;
  const MechanicalCalibrationOptions& o;
  std::vector<BandPoint> band;
  std::vector<Vec3> bp, sel;
  std::vector<std::size_t> wc, fc, pw, pf;
  std::optional<PlaneFit> wall_plane, floor_plane;  ///< for the corner margin

  explicit PlaneStage(MechanicsCalibration& mc) : m(mc), o(mc.o) {}

  void collect_band() {
    const std::uint32_t first = m.log.scans.front().scan_id;
    for (const ScanRecord& sc : m.log.scans) {
      const double n = static_cast<double>(sc.scan_id - first);
      for (std::size_t i = 0; i < sc.ranges.size(); ++i) {
        const double th = sc.start_angle_deg() + static_cast<double>(i);
        if (std::abs(th - 90) > o.band_half_width_deg || sc.ranges[i] == kNoReturn) continue;
        const double rr = sc.range_m(i);
        if (rr < o.stripe.min_range_m || rr > o.stripe.max_range_m) continue;
        const double k = m.pairing + n + th / 360.0;
        if (k < 1 || k > m.kmax) continue;
        const double v = interpolate_elevation(m.volts, k);
        band.push_back(
            {rr, std::cos(th * kDeg), std::sin(th * kDeg),
             (v - m.mech.encoder_v_min) / (m.mech.encoder_v_max - m.mech.encoder_v_min)});
      }
    }
    bp.resize(band.size());
  }

  void place(double g0, double d) {
    for (std::size_t i = 0; i < band.size(); ++i) bp[i] = band_point(band[i], g0, d);
  }

  std::vector<Vec3> points_of(const std::vector<std::size_t>& idx) const {
    std::vector<Vec3> q;
    for (std::size_t i : idx) q.push_back(bp[i]);
    return q;
  }

  // Candidates near the stripe's wall (floor) line in the Y-Z plane and RANSAC proposals.
  bool propose() {
    place(m.gmin, m.delta);
    to_yz(m.pts, m.wall, m.gmin, m.delta, m.wy, m.wz);
    const Line lw = fit_line(m.wy, m.wz, nullptr);
    std::vector<double> fy0, fz0;
    to_yz(m.pts, m.floor, m.gmin, m.delta, fy0, fz0);
    const Line lf = fit_line(fy0, fz0, nullptr);
    for (std::size_t i = 0; i < bp.size(); ++i)
      if (lw.distance(bp[i].y(), bp[i].z()) < 0.5 && bp[i].y() > 0.5) wc.push_back(i);
    pw = ransac_plane(bp, wc, Vec3::UnitZ(), true, 35, o.ransac_threshold_m, o.ransac_iterations,
                      m.rng);
    // Floor candidates: below the nod axis and off the wall's plane (the stripe's floor
    // line only chose the user's region, when there is one).
    const PlaneFit fw = fit_plane(points_of(pw), {});
    for (std::size_t i = 0; i < bp.size(); ++i) {
      if (!(bp[i].z() < -0.1) || std::abs(fw.normal.dot(bp[i] - fw.centre)) < 0.1) continue;
      if (o.floor && lf.distance(bp[i].y(), bp[i].z()) > 0.5) continue;
      fc.push_back(i);
    }
    pf = ransac_plane(bp, fc, Vec3::UnitZ(), false, 25, o.ransac_threshold_m, o.ransac_iterations,
                      m.rng);
    if (pw.size() < 50 || pf.size() < 50) {
      m.r.message = "plane method: too few wall (" + std::to_string(pw.size()) + ") or floor (" +
                    std::to_string(pf.size()) + ") returns in the band";
      return false;
    }
    return true;
  }

  double wall_cost(const std::vector<std::size_t>& idx, double d) {
    sel.resize(idx.size());
    for (std::size_t j = 0; j < idx.size(); ++j) sel[j] = band_point(band[idx[j]], m.gmin, d);
    return o.range_space_residual ? range_space_plane(sel).sse : fit_plane(sel, {}).sse;
  }

  double plane_search(const std::vector<std::size_t>& idx, double centre, double half) {
    double step = half / 10;
    int levels = 0;
    while (true) {
      ++levels;
      double best = centre, best_cost = std::numeric_limits<double>::infinity();
      for (int i = -10; i <= 10; ++i) {
        const double d = centre + i * step;
        const double c = wall_cost(idx, d);
        if (c < best_cost) {
          best_cost = c;
          best = d;
        }
      }
      centre = best;
      if (step <= o.tolerance_deg) break;
      step /= 10;
    }
    m.r.levels = levels;
    return centre;
  }

  // Keep the returns within the threshold of a fitted plane, minus the ends of the
  // stretch along the plane's steepest in-plane direction (where it meets other surfaces).
  std::vector<std::size_t> reselect(const std::vector<std::size_t>& cand, const PlaneFit& f,
                                    double rms, const std::optional<PlaneFit>& other) const {
    const double thr = std::max(o.refine_threshold_m, 3 * rms);
    std::vector<std::size_t> keep;
    // A wall's stretch ends at the floor and the ceiling (trim along its steepest in-plane
    // direction); a floor's at the wall ahead and at the nearest returns (along y).
    const Vec3 ref = std::abs(f.normal.z()) < 0.7 ? Vec3::UnitZ() : Vec3::UnitY();
    const Vec3 along = (ref - f.normal * f.normal.dot(ref)).normalized();
    // Positions along the stretch are taken where each return's ray meets the plane, not
    // at the return itself: range noise moves a return along its ray, so trimming by the
    // noisy position would keep the returns near each end whose noise points one way (a
    // selection bias of -0.04 deg in Delta at 15 mm).
    const double c0 = f.normal.dot(f.centre);
    auto along_at = [&](std::size_t i) {
      const double nd = f.normal.dot(bp[i]);
      return std::abs(nd) > 1e-12 ? along.dot(bp[i]) * (c0 / nd) : along.dot(bp[i]);
    };
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t i : cand)
      if (std::abs(f.normal.dot(bp[i] - f.centre)) <= thr) {
        keep.push_back(i);
        lo = std::min(lo, along_at(i));
        hi = std::max(hi, along_at(i));
      }
    // Near a corner the other surface's returns lie within the threshold too, and their
    // rays meet this plane far beyond the corner (grazing), which would defeat the end
    // trim: leave out the returns whose ray meets this plane within end_trim_m of the
    // other plane.
    std::vector<std::size_t> inner;
    for (std::size_t i : keep) {
      const double s = along_at(i);
      if (s < lo + o.end_trim_m || s > hi - o.end_trim_m) continue;
      if (other) {
        const double nd = f.normal.dot(bp[i]);
        const Vec3 q = std::abs(nd) > 1e-12 ? Vec3(bp[i] * (c0 / nd)) : bp[i];
        if (std::abs(other->normal.dot(q - other->centre)) < o.end_trim_m) continue;
      }
      inner.push_back(i);
    }
    return inner.size() >= 50 ? inner : keep;
  }

  // The proposals hold strips of the neighbouring surfaces (within the RANSAC threshold
  // of the corners): re-select tightly at the stripe's result before searching.
  void refit(std::vector<std::size_t>& idx, const std::vector<std::size_t>& cand, bool tight,
             bool is_wall) {
    const std::vector<Vec3> q = points_of(idx);
    const PlaneFit f = fit_plane(q, {});
    idx = reselect(cand, f, tight ? 0.0 : std::sqrt(f.sse / static_cast<double>(q.size())),
                   is_wall ? floor_plane : wall_plane);
    (is_wall ? wall_plane : floor_plane) = fit_plane(points_of(idx), {});
  }

  void fit_delta() {
    refit(pw, wc, true, true);
    refit(pf, fc, true, false);
    refit(pw, wc, true, true);  // now with the floor's corner margin
    double pd = plane_search(pw, m.delta, 2.0);
    for (int round = 0; round < 2; ++round) {
      place(m.gmin, pd);
      refit(pw, wc, false, true);
      pd = plane_search(pw, pd, 0.5);
    }
    // Polish: the maximum-likelihood fit over Delta and the wall plane together.
    place(m.gmin, pd);
    const PlaneFit f = fit_plane(points_of(pw), {});
    const RayPlane rp = ray_plane_fit(band, pw, m.gmin, pd, Eigen::Matrix3d::Identity(), f.normal,
                                      f.normal.dot(f.centre), true);
    // The search has the optimum to within its tolerance; a polish that wanders off (a
    // degenerate selection) is not taken.
    if (std::isfinite(rp.delta_deg) && std::abs(rp.delta_deg - pd) < 0.2) {
      m.delta = rp.delta_deg;
      m.r.delta_sigma_deg = rp.delta_sigma_deg;
      m.r.wall_rms_m = rp.rms;
    } else {
      m.delta = pd;
      m.r.wall_rms_m = std::sqrt(wall_cost(pw, pd) / static_cast<double>(pw.size()));
    }
  }

  // gamma_min: turn about the nod axis until the floor plane's normal (in the vehicle
  // frame, fitted along the rays) has no forward component: delta_gamma = atan2(n_y, n_z).
  void fit_gamma_min() {
    for (int it = 0; it < 30; ++it) {
      place(m.gmin, m.delta);
      std::vector<Vec3> q;
      for (std::size_t i : pf) q.push_back(m.R * bp[i]);
      const PlaneFit f = fit_plane(q, {});
      RayPlane rp =
          ray_plane_fit(band, pf, m.gmin, m.delta, m.R, f.normal, f.normal.dot(f.centre), false);
      Vec3 n = rp.normal;
      if (n.z() < 0) n = -n;
      const double step = std::atan2(n.y(), n.z()) / kDeg;
      m.gmin += step;
      if (it == 3) {
        place(m.gmin, m.delta);
        refit(pf, fc, false, false);
      }
      if (std::abs(step) < 1e-9 && it > 3) break;
    }
  }
};

}  // namespace

std::string MechanicalCalibrationOptions::validate() const {
  if (const std::string m = start.validate(); !m.empty()) return "starting mechanics: " + m;
  if (!(band_half_width_deg > 0)) return "band_half_width_deg must be > 0";
  if (!(search_half_width_deg > 0)) return "search_half_width_deg must be > 0";
  if (!(tolerance_deg > 0)) return "tolerance_deg must be > 0";
  if (ransac_iterations < 1) return "ransac_iterations must be >= 1";
  return "";
}

MechanicalCalibrationResult calibrate_mechanics(const RawLog& log, int pairing,
                                                const MechanicalCalibrationOptions& o) {
  if (const std::string m = o.validate(); !m.empty())
    throw std::invalid_argument("mechanical calibration: " + m);
  MechanicsCalibration m(log, pairing, o);
  if (!m.prepare() || !m.select()) return m.r;
  m.fit_delta();
  m.fit_gamma_min();
  if (o.method != MechanicsMethod::kPlane) {
    m.finish(m.wall.size(), m.floor.size());
    return m.r;
  }
  PlaneStage p(m);
  p.collect_band();
  if (!p.propose()) return m.r;
  p.fit_delta();
  p.fit_gamma_min();
  m.finish(p.pw.size(), p.pf.size());
  return m.r;
}

}  // namespace chronoscan::laser
