#include "chronoscan/experiments/laser_plots.hpp"

#include <fmt/core.h>

#include <cmath>

#include "chronoscan/laser/stripe.hpp"
#include "chronoscan/plot/svg_plot.hpp"

namespace chronoscan::experiments {

namespace cl = chronoscan::laser;

std::string area_curve_svg(const cl::TimingCalibrationResult& r) {
  plot::Figure f;
  f.title = "Temporal calibration: area enclosed by the mid-beam curve (thesis fig. 3.6, eq. 3.2)";
  f.x.label = "trial laser-minus-encoder offset [ms]";
  f.y.label = "|signed area| [m^2]";
  plot::Series d;
  d.label = "discrete pairings";
  d.style = plot::Series::Style::kPoints;
  d.point_radius = 4;
  for (const auto& s : r.curve) {
    d.x.push_back(s.offset_s * 1e3);
    d.y.push_back(std::abs(s.signed_area_m2));
  }
  plot::Series c;
  c.label = "continuous offset (interpolated encoder)";
  for (const auto& s : r.fine_curve) {
    c.x.push_back(s.offset_s * 1e3);
    c.y.push_back(std::abs(s.signed_area_m2));
  }
  f.series.push_back(d);
  if (!c.x.empty()) f.series.push_back(c);
  f.markers.push_back({r.offset_s * 1e3, fmt::format("{:+.3f} ms", r.offset_s * 1e3), "", true});
  return plot::render_svg(f);
}

namespace {

// The mid-beam stripe in the nod plane under mechanics `m` (one panel).
plot::Figure stripe_panel(const std::vector<cl::StripeSample>& st, const std::vector<double>& volts,
                          int pairing, const cl::NodderMechanics& m, std::string title) {
  plot::Figure f;
  f.title = std::move(title);
  f.x.label = "y (forward) [m]";
  f.y.label = "z (up, from the nod axis) [m]";
  plot::Series s;
  s.label = "";
  s.style = plot::Series::Style::kPoints;
  s.point_radius = 1;
  for (const auto& x : st) {
    const double k = pairing + x.scan_number + x.sweep_fraction;
    if (k < 1 || k > static_cast<double>(volts.size()) - 2) continue;
    const double g = m.elevation_deg(cl::interpolate_elevation(volts, k)) * M_PI / 180;
    const double h = x.range_m * std::sin(x.theta_rad);
    s.x.push_back(h * std::cos(g));
    s.y.push_back(h * std::sin(g));
  }
  f.series.push_back(s);
  f.height = 420;
  return f;
}

}  // namespace

std::string mechanics_svg(const cl::RawLog& log, const cl::LaserCalibration& cal,
                          const cl::MechanicalCalibrationResult& r) {
  // The stripe under nominal and calibrated mechanics, side by side in one panel each.
  std::vector<plot::Figure> panels;
  const cl::StripeOptions so{90, 0.3, 0.3, 31.9};
  const std::vector<cl::StripeSample> st = cl::extract_stripe(log, so);
  const int p = cal.timing ? cal.timing->pairing_offset_scans : 0;
  std::vector<double> volts(log.encoder.size());
  for (std::size_t i = 0; i < volts.size(); ++i) volts[i] = log.encoder[i].voltage;
  cl::NodderMechanics nominal = cl::nominal_mechanics();
  nominal.encoder_v_min = r.mechanics.encoder_v_min;
  nominal.encoder_v_max = r.mechanics.encoder_v_max;
  panels.push_back(
      stripe_panel(st, volts, p, nominal, "Mid-beam stripe, nominal nod limits (-26 / +44 deg)"));
  panels.push_back(stripe_panel(st, volts, p, r.mechanics,
                                fmt::format("Mid-beam stripe, calibrated ({:.3f} / {:.3f} deg)",
                                            r.mechanics.gamma_min_deg, r.mechanics.gamma_max_deg)));
  plot::Figure cf;
  cf.title = "Wall straightness against Delta = gamma_max - gamma_min (coarse level)";
  cf.x.label = "Delta [deg]";
  cf.y.label = "wall line residual [m^2]";
  cf.y.log = true;
  plot::Series cs;
  cs.label = "";
  for (const auto& [d, c] : r.cost_curve) {
    cs.x.push_back(d);
    cs.y.push_back(c);
  }
  cf.series.push_back(cs);
  cf.markers.push_back(
      {r.mechanics.gamma_max_deg - r.mechanics.gamma_min_deg, "optimum", "", true});
  cf.height = 320;
  panels.push_back(cf);
  return plot::render_svg(panels);
}

}  // namespace chronoscan::experiments
