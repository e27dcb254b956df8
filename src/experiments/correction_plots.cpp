// Fig. 4.6 and fig. 4.8 of the moving-platform correction (thesis sec. 4.1.3); see
// correction_plots.hpp.
#include "chronoscan/experiments/correction_plots.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/plot/point_render.hpp"
#include "chronoscan/plot/svg_plot.hpp"

namespace chronoscan::experiments {

namespace cl = chronoscan::laser;
using cloud::Vec3;

namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr const char* kRawColour = "#0072B2";     // Okabe-Ito blue
constexpr const char* kSmoothColour = "#D55E00";  // vermillion
constexpr const char* kTruthColour = "#009E73";   // bluish green
constexpr const char* kWeakColour = "#999999";    // unobservable / unmatched estimates
constexpr int kCurveSamples = 400;

double wrap_pi(double a) { return std::remainder(a, 2 * M_PI); }

struct TimeSpan {
  double t0 = 0, t1 = 1;
};

TimeSpan span_of(const cl::CorrectionResult& r) {
  TimeSpan s;
  if (!r.subclouds.empty()) {
    s.t0 = r.subclouds.front().t_begin_s;
    s.t1 = r.subclouds.back().t_end_s;
  } else if (!r.corrected.empty()) {
    s.t0 = r.corrected.times_s.front();
    s.t1 = r.corrected.times_s.back();
  }
  if (!(s.t1 > s.t0)) s.t1 = s.t0 + 1;
  return s;
}

plot::Series points(const std::string& label, const char* colour) {
  plot::Series s;
  s.label = label;
  s.style = plot::Series::Style::kPoints;
  s.color = colour;
  s.point_radius = 3;
  return s;
}

plot::Series line(const std::string& label, const char* colour, bool dashed = false) {
  plot::Series s;
  s.label = label;
  s.style = dashed ? plot::Series::Style::kDashed : plot::Series::Style::kLine;
  s.color = colour;
  s.width = dashed ? 1.2 : 2;
  return s;
}

// The smoothed series (value or derivative) in degrees over the span.
plot::Series smooth_line(const cl::SmoothSeries& f, const TimeSpan& span, bool derivative) {
  plot::Series s = line("smoothed", kSmoothColour);
  for (int i = 0; i <= kCurveSamples; ++i) {
    const double t = span.t0 + (span.t1 - span.t0) * i / kCurveSamples;
    s.x.push_back(t);
    s.y.push_back(kDeg * (derivative ? f.derivative(t) : f(t)));
  }
  return s;
}

// Raw per-sub-cloud estimates, split into the usable ones and the weak ones (grey).
void raw_points(const cl::CorrectionResult& r, int which, plot::Figure& fig) {
  plot::Series good = points("per sub-cloud", kRawColour);
  plot::Series weak =
      points(which == 2 ? "per sub-cloud (no match)" : "per sub-cloud (unobservable)", kWeakColour);
  for (std::size_t k = 0; k < r.subclouds.size(); ++k) {
    const cl::SubCloudEstimate& e = r.subclouds[k];
    double v = 0;
    bool ok = true;
    if (which == 0) {
      v = e.tilt.tilt.roll_rad, ok = e.tilt.roll_observable;
    } else if (which == 1) {
      v = e.tilt.tilt.pitch_rad, ok = e.tilt.pitch_observable;
    } else {
      if (k == 0) continue;  // omega_0 = 0 by definition (yaw_slip.hpp)
      v = e.yaw_rate_rad_s, ok = e.yaw_matches > 0;
    }
    plot::Series& s = ok ? good : weak;
    s.x.push_back(e.t_mid_s);
    s.y.push_back(kDeg * v);
  }
  fig.series.push_back(std::move(good));
  if (!weak.x.empty()) fig.series.push_back(std::move(weak));
}

// The truth's roll, pitch (degrees) and slip rate (deg/s) over the span.
void truth_lines(const cl::CorrectionResult& r, const cl::Trajectory& truth, const TimeSpan& span,
                 std::vector<plot::Figure>& panels) {
  plot::Series roll = line("truth", kTruthColour, true), pitch = roll, rate = roll;
  const double h = 0.5 * (span.t1 - span.t0) / kCurveSamples;
  auto theta = [&](double t) {  // true heading minus the odometry's
    return cl::heading_rad(truth.at(t).linear()) - cl::heading_rad(r.odometry.at(t).linear());
  };
  for (int i = 0; i <= kCurveSamples; ++i) {
    const double t = span.t0 + (span.t1 - span.t0) * i / kCurveSamples;
    const Vec3 rpy = cl::rpy_deg_from_rotation(truth.at(t).linear());
    roll.x.push_back(t), roll.y.push_back(rpy.x());
    pitch.x.push_back(t), pitch.y.push_back(rpy.y());
    if (r.odometry.empty()) continue;
    rate.x.push_back(t);
    rate.y.push_back(kDeg * wrap_pi(theta(t + h) - theta(t - h)) / (2 * h));
  }
  panels[0].series.push_back(std::move(roll));
  panels[1].series.push_back(std::move(pitch));
  if (!rate.x.empty()) panels[2].series.push_back(std::move(rate));
}

// ---- fig. 4.8 ---------------------------------------------------------------------------

struct View {
  Vec3 dir, up;
  double min_z;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k =
      static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// One view's before/after pair on a shared scale and height ramp.
struct ViewPair {
  const View& view;
  const CorrectionViewOptions& o;
  Vec3 right, up;
  double z_lo = 0, z_hi = 1;
  plot::PointRenderOptions render;

  ViewPair(const View& v, const CorrectionViewOptions& options) : view(v), o(options) {
    const Vec3 d = v.dir.normalized();
    right = d.cross(v.up).normalized();
    up = right.cross(d).normalized();
    render.width = o.width, render.height = o.height, render.splat = o.splat;
    render.view_dir = v.dir, render.up = v.up;
  }

  // Extents and the height window from the quantiles of both clouds together.
  void fit(const cloud::PointCloud& a, const cloud::PointCloud& b) {
    std::vector<double> us, vs, zs;
    for (const auto* c : {&a, &b})
      for (const Vec3& p : c->points) {
        if (p.z() < view.min_z) continue;
        us.push_back(p.dot(right)), vs.push_back(p.dot(up)), zs.push_back(p.z());
      }
    const double f = o.clip_fraction;
    render.u_min = quantile(us, f), render.u_max = quantile(us, 1 - f);
    render.v_min = quantile(vs, f), render.v_max = quantile(vs, 1 - f);
    z_lo = quantile(zs, f), z_hi = quantile(zs, 1 - f);
    if (!(render.u_max > render.u_min)) render.u_max = render.u_min + 1;
    if (!(render.v_max > render.v_min)) render.v_max = render.v_min + 1;
    if (!(z_hi > z_lo)) z_hi = z_lo + 1;
  }

  // The points in the height window, plus two anchors far outside the picture at z_lo and
  // z_hi: the renderer colours by the drawn set's height range, and the anchors make that
  // range the same for before and after.
  std::string png(const cloud::PointCloud& c) const {
    std::vector<Vec3> pts;
    pts.reserve(c.size() + 2);
    for (const Vec3& p : c.points)
      if (p.z() >= std::max(z_lo, view.min_z) && p.z() <= z_hi) pts.push_back(p);
    const double far = 10 * (render.u_max - render.u_min) + std::abs(render.u_max);
    const Vec3 out = right * far;
    pts.push_back(Vec3(out.x(), out.y(), z_lo));
    pts.push_back(Vec3(out.x(), out.y(), z_hi));
    return plot::render_points_png(pts, render);
  }
};

}  // namespace

std::string correction_svg(const cl::CorrectionResult& r, const cl::Trajectory* truth) {
  const TimeSpan span = span_of(r);
  std::vector<plot::Figure> panels(3);
  const char* titles[3] = {"Roll (about the vehicle's x axis, right)",
                           "Pitch (about the vehicle's y axis, forward)",
                           "Yaw-slip rate (the heading correction's rate)"};
  const char* labels[3] = {"roll [deg]", "pitch [deg]", "yaw rate [deg/s]"};
  const cl::SmoothSeries* curves[3] = {&r.roll, &r.pitch, &r.yaw_correction};
  for (int i = 0; i < 3; ++i) {
    plot::Figure& f = panels[static_cast<std::size_t>(i)];
    f.title = titles[i];
    f.y.label = labels[i];
    f.x.label = i == 2 ? "time [s]" : "";
    f.x.min = span.t0, f.x.max = span.t1;
    f.height = 300;
    raw_points(r, i, f);
    f.series.push_back(smooth_line(*curves[i], span, i == 2));
  }
  if (truth && !truth->empty()) truth_lines(r, *truth, span, panels);
  return plot::render_svg(panels);
}

std::string CorrectionViewOptions::validate() const {
  if (width < 16 || width > 20000) return "CorrectionViewOptions.width must be in [16, 20000]";
  if (height < 16 || height > 20000) return "CorrectionViewOptions.height must be in [16, 20000]";
  if (splat < 0 || splat > 20) return "CorrectionViewOptions.splat must be in [0, 20]";
  if (!std::isfinite(plan_min_z_m)) return "CorrectionViewOptions.plan_min_z_m must be finite";
  if (!(clip_fraction >= 0 && clip_fraction < 0.5))
    return "CorrectionViewOptions.clip_fraction must be in [0, 0.5)";
  return "";
}

CorrectionViews correction_views(const cl::CorrectionResult& r, const CorrectionViewOptions& o) {
  if (const std::string m = o.validate(); !m.empty()) throw std::invalid_argument(m);
  if (r.before.empty() || r.after.empty())
    throw std::invalid_argument("correction_views: the before or after cloud is empty");
  const View plan{Vec3(0, 0, -1), Vec3(0, 1, 0), o.plan_min_z_m};
  const View oblique{Vec3(0.55, 0.75, -0.35), Vec3(0, 0, 1),
                     -std::numeric_limits<double>::infinity()};
  CorrectionViews v;
  ViewPair p(plan, o);
  p.fit(r.before, r.after);
  v.plan_before = p.png(r.before);
  v.plan_after = p.png(r.after);
  ViewPair q(oblique, o);
  q.fit(r.before, r.after);
  v.oblique_before = q.png(r.before);
  v.oblique_after = q.png(r.after);
  return v;
}

}  // namespace chronoscan::experiments
