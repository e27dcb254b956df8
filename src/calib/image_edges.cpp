// Sub-pixel edges of the target's coloured regions (thesis sec. 4.2.4: "edge detection is
// used to locate the rectangles to sub-pixel accuracy"). Along a rough side, short strips
// across the edge are taken; in each, every pixel's colour is projected onto the difference
// of the two model colours (0 inside, 1 outside) and a blurred step
//   v(d) = a + b Phi((d - s0) / sigma)
// is fitted by Levenberg-Marquardt to (pixel's signed distance d to the rough side, value),
// so the edge point s0 needs no interpolation of the image. A line is fitted to the edge
// points by total least squares with iterative rejection of outliers (near the corners, and
// where something else crosses the edge).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "target_image_internal.hpp"

namespace chronoscan::calib::detail {
namespace {

struct ProfilePoint {
  double across_px;  ///< signed distance of the pixel centre to the rough side
  double value;      ///< colour projected onto the model colours: 0 inside, 1 outside
};

struct StepModel {
  double a = 0, b = 1, s0_px = 0, sigma_px = 1;
};

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double normal_pdf(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI); }

/// The pixels of one strip across the edge: centred at `centre`, `half_len_px` along the side
/// (unit `along`), `half_width_px` across it (unit `normal`, towards the outside).
struct Strip {
  Vec2 centre, along, normal;
  double half_len_px, half_width_px;
};

struct ColourProjection {
  Eigen::Vector3d inside, direction;  ///< value = (rgb - inside) . direction

  ColourProjection(const Rgb& in, const Rgb& out) {
    inside = Eigen::Vector3d(in[0], in[1], in[2]);
    const Eigen::Vector3d diff = Eigen::Vector3d(out[0], out[1], out[2]) - inside;
    direction = diff / std::max(diff.squaredNorm(), 1.0);
  }
  double operator()(const depth::Image& im, int x, int y) const {
    const Eigen::Vector3d rgb(im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2));
    return (rgb - inside).dot(direction);
  }
};

std::vector<ProfilePoint> strip_profile(const depth::Image& im, const Strip& s,
                                        const ColourProjection& project) {
  const Vec2 ext = s.along.cwiseAbs() * s.half_len_px + s.normal.cwiseAbs() * s.half_width_px;
  const int x0 = std::max(0, static_cast<int>(std::floor(s.centre.x() - ext.x())));
  const int x1 = std::min(im.width - 1, static_cast<int>(std::ceil(s.centre.x() + ext.x())));
  const int y0 = std::max(0, static_cast<int>(std::floor(s.centre.y() - ext.y())));
  const int y1 = std::min(im.height - 1, static_cast<int>(std::ceil(s.centre.y() + ext.y())));
  std::vector<ProfilePoint> out;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const Vec2 rel = Vec2(x, y) - s.centre;
      const double across = rel.dot(s.normal);
      if (std::abs(rel.dot(s.along)) > s.half_len_px || std::abs(across) > s.half_width_px)
        continue;
      out.push_back({across, project(im, x, y)});
    }
  return out;
}

double step_cost(const std::vector<ProfilePoint>& pts, const StepModel& m) {
  double c = 0;
  for (const ProfilePoint& p : pts) {
    const double r = m.a + m.b * normal_cdf((p.across_px - m.s0_px) / m.sigma_px) - p.value;
    c += r * r;
  }
  return c;
}

/// The plateaus from the pixels well inside and outside, the edge on the rough side.
StepModel initial_step(const std::vector<ProfilePoint>& pts) {
  double sum_in = 0, sum_out = 0;
  int n_in = 0, n_out = 0;
  for (const ProfilePoint& p : pts) {
    if (p.across_px < -1.5) sum_in += p.value, ++n_in;
    if (p.across_px > 1.5) sum_out += p.value, ++n_out;
  }
  StepModel m;
  m.a = n_in > 0 ? sum_in / n_in : 0.0;
  m.b = (n_out > 0 ? sum_out / n_out : 1.0) - m.a;
  return m;
}

/// Levenberg-Marquardt on (a, b, s0, sigma); nullopt when the strip holds no clean step.
std::optional<StepModel> fit_step(const std::vector<ProfilePoint>& pts, double band_px) {
  if (pts.size() < 6) return std::nullopt;
  StepModel m = initial_step(pts);
  double cost = step_cost(pts, m), lambda = 1e-3;
  for (int iter = 0; iter < 40 && lambda < 1e10; ++iter) {
    Eigen::Matrix4d jtj = Eigen::Matrix4d::Zero();
    Eigen::Vector4d jtr = Eigen::Vector4d::Zero();
    for (const ProfilePoint& p : pts) {
      const double z = (p.across_px - m.s0_px) / m.sigma_px;
      const double cdf = normal_cdf(z), g = m.b * normal_pdf(z) / m.sigma_px;
      const Eigen::Vector4d j(1.0, cdf, -g, -g * z);
      jtj += j * j.transpose();
      jtr += j * (m.a + m.b * cdf - p.value);
    }
    Eigen::Matrix4d damped = jtj;
    damped.diagonal() += lambda * jtj.diagonal() + Eigen::Vector4d::Constant(1e-12);
    const Eigen::Vector4d delta = -damped.ldlt().solve(jtr);
    const StepModel trial{m.a + delta[0], m.b + delta[1], m.s0_px + delta[2],
                          m.sigma_px + delta[3]};
    const double trial_cost = trial.sigma_px > 0.05 ? step_cost(pts, trial) : HUGE_VAL;
    if (trial_cost < cost) {
      m = trial;
      lambda = std::max(lambda * 0.1, 1e-9);
      const bool small = std::abs(delta[2]) < 1e-5 && std::abs(delta[3]) < 1e-5;
      cost = trial_cost;
      if (small) break;
    } else {
      lambda *= 10;
    }
  }
  // A step of the expected sign and contrast, as sharp as a lens blurs, inside the band.
  if (!(m.b > 0.25 && m.sigma_px > 0.25 && m.sigma_px < 3.0 && std::abs(m.s0_px) <= band_px))
    return std::nullopt;
  return m;
}

struct LineFit {
  ImageLine line;
  double rms_px = 0;
  std::size_t inliers = 0;
};

/// Total least squares line, refitted 5 times without points beyond 3 robust sigma.
LineFit robust_line(const std::vector<Vec2>& pts, const Vec2& outward) {
  std::vector<bool> keep(pts.size(), true);
  LineFit fit;
  for (int iter = 0; iter < 6; ++iter) {
    Vec2 mean = Vec2::Zero();
    std::size_t n = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (keep[i]) mean += pts[i], ++n;
    mean /= static_cast<double>(n);
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (keep[i]) cov += (pts[i] - mean) * (pts[i] - mean).transpose();
    Vec2 normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvectors().col(0);
    if (normal.dot(outward) < 0) normal = -normal;
    fit.line = {normal, normal.dot(mean)};
    std::vector<double> abs_res(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i)
      abs_res[i] = std::abs(normal.dot(pts[i]) - fit.line.offset);
    std::vector<double> sorted = abs_res;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double threshold = std::max(3 * 1.4826 * sorted[sorted.size() / 2], 0.1);
    double sum_sq = 0;
    std::size_t kept = 0;
    bool changed = false;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const bool k = abs_res[i] <= threshold;
      changed = changed || k != keep[i];
      keep[i] = k;
      if (k) sum_sq += abs_res[i] * abs_res[i], ++kept;
    }
    fit.inliers = kept;
    fit.rms_px = kept > 0 ? std::sqrt(sum_sq / kept) : 0;
    if (!changed || kept < 2) break;
  }
  return fit;
}

}  // namespace

EdgeFit fit_edge(const depth::Image& rectified, const EdgeSpec& spec,
                 const TargetImageOptions& options) {
  EdgeFit out;
  const double length_px = (spec.p1 - spec.p0).norm();
  const double band_px = options.edge_band_px;
  // Away from the corners, where the strips would reach the neighbouring edges.
  const double margin_px = std::max(0.05 * length_px, 2 * band_px + 1);
  const int n = options.edge_samples;
  if (length_px - 2 * margin_px < 2.0) {
    out.problem = "side of " + std::to_string(static_cast<int>(std::lround(length_px))) +
                  " px is too short for its edge";
    return out;
  }
  Strip strip;
  strip.along = (spec.p1 - spec.p0) / length_px;
  strip.normal = Vec2(-strip.along.y(), strip.along.x());
  if (strip.normal.dot(spec.p0 - spec.inside_point) < 0) strip.normal = -strip.normal;
  const double spacing_px = (length_px - 2 * margin_px) / n;
  strip.half_len_px = std::max(0.5 * spacing_px, 0.75);
  strip.half_width_px = band_px + 0.5;
  const ColourProjection project(spec.inside_rgb, spec.outside_rgb);
  std::vector<Vec2> points;
  for (int k = 0; k < n; ++k) {
    strip.centre = spec.p0 + (margin_px + (k + 0.5) * spacing_px) * strip.along;
    const std::optional<StepModel> step =
        fit_step(strip_profile(rectified, strip, project), band_px);
    if (step) points.push_back(strip.centre + step->s0_px * strip.normal);
  }
  out.points = points.size();
  const std::size_t needed = std::max<std::size_t>(4, static_cast<std::size_t>(n) / 4);
  if (points.size() < needed) {
    out.problem =
        "only " + std::to_string(points.size()) + " of " + std::to_string(n) + " edge points found";
    return out;
  }
  const LineFit line = robust_line(points, strip.normal);
  out.line = line.line;
  out.rms_px = line.rms_px;
  out.inliers = line.inliers;
  if (line.inliers < needed) {
    out.problem = "only " + std::to_string(line.inliers) + " of " + std::to_string(n) +
                  " edge points on a line";
    return out;
  }
  out.ok = true;
  return out;
}

std::string pixel_text(const Vec2& p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f)", p.x(), p.y());
  return buf;
}

std::optional<Vec2> intersect(const ImageLine& a, const ImageLine& b) {
  Eigen::Matrix2d m;
  m.row(0) = a.normal.transpose();
  m.row(1) = b.normal.transpose();
  const double det = m.determinant();
  if (!(std::abs(det) > 1e-6)) return std::nullopt;
  return Vec2(m.inverse() * Vec2(a.offset, b.offset));
}

}  // namespace chronoscan::calib::detail
