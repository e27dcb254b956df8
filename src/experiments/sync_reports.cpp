#include "chronoscan/experiments/sync_reports.hpp"

#include <fmt/core.h>

#include <cmath>

namespace chronoscan::experiments {

using nlohmann::json;

namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json numbers(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(number_or_null(x));
  return a;
}

std::string monte_carlo_table(const sync::MonteCarloOptions& a, const sync::MonteCarloResult& r) {
  const std::size_t n = r.time_s.size();
  std::string s = fmt::format(
      "{} runs x {} s at {} Hz, Weibull k={} lambda={} s, min delay {} s ({:.2f} s wall)\n", a.runs,
      a.seconds, a.rate_hz, a.delay.shape, a.delay.scale, a.min_delay_s, r.wall_time_s);
  s += fmt::format("{:>8} {:>16} {:>14} {:>14} {:>14}\n", "time_s", "estimator", "skew_err_ppm",
                   "predicted_ppm", "offset_err_us");
  for (double t : {1.0, 2.0, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0}) {
    auto i = static_cast<std::size_t>(std::llround(t * a.rate_hz));
    if (i >= n) {
      if (t > a.seconds + 1e-9) continue;
      i = n - 1;  // "at 60 s" of a 60 s run is its last exchange
    }
    for (const auto& c : r.curves) {
      std::string pred = "-";
      const double p = c.estimator == "maxsep" ? r.maxsep_expected_skew[i]
                       : c.estimator == "moon" ? r.moon_expected_skew[i]
                                               : NAN;
      if (std::isfinite(p)) pred = fmt::format("{:.4g}", p * 1e6);
      s += fmt::format("{:>8.1f} {:>16} {:>14.4g} {:>14} {:>14.4g}\n", t, c.estimator,
                       c.skew_abs_error_mean[i] * 1e6, pred, c.offset_abs_error_mean[i] * 1e6);
    }
  }
  return s;
}

}  // namespace

StageReport monte_carlo_report(const sync::MonteCarloOptions& a, const sync::MonteCarloResult& r) {
  json out;
  out["time_s"] = r.time_s;
  out["estimators"] = json::object();
  for (const auto& c : r.curves) {
    out["estimators"][c.estimator] = {{"skew_abs_error_mean", numbers(c.skew_abs_error_mean)},
                                      {"offset_abs_error_mean", numbers(c.offset_abs_error_mean)},
                                      {"runs_with_estimate", c.runs_with_estimate}};
  }
  out["predicted"] = {{"maxsep", {{"skew_error_expected", numbers(r.maxsep_expected_skew)}}},
                      {"moon", {{"skew_error_expected", numbers(r.moon_expected_skew)}}}};
  out["config"] = {{"runs", a.runs},
                   {"seconds", a.seconds},
                   {"rate_hz", a.rate_hz},
                   {"weibull_k", a.delay.shape},
                   {"weibull_lambda_s", a.delay.scale},
                   {"min_delay_s", a.min_delay_s},
                   {"seed", a.seed},
                   {"max_skew_ppm", a.max_skew_ppm},
                   {"max_offset_ms", a.max_offset_ms},
                   {"wall_time_s", r.wall_time_s}};
  return {monte_carlo_table(a, r), std::move(out), true};
}

StageReport scenario_study_report(const std::vector<sync::ScenarioStudyRow>& rows) {
  std::string text =
      fmt::format("{:<24} {:<14} {:>8} {:>10} {:>10} {:>10} {:>9}  {}\n", "scenario", "estimator",
                  "false", "mean_us", "p95_us", "max_us", "coverage", "detection delays (s)");
  json out = json::array();
  for (const auto& r : rows) {
    std::string d;
    const auto& delays = r.detection_delays_s;
    if (r.detects && r.has_upsets) {
      if (!delays.empty()) {
        double sum = 0;
        for (double x : delays) sum += x;
        d = fmt::format("median {:.2f} mean {:.2f} max {:.2f}", delays[delays.size() / 2],
                        sum / static_cast<double>(delays.size()), delays.back());
      }
      if (r.missed) d += fmt::format(" missed {}", r.missed);
    }
    text += fmt::format(
        "{:<24} {:<14} {:>8} {:>10.1f} {:>10.1f} {:>10.1f} {:>9.3f}  {}\n", r.scenario, r.estimator,
        r.detects ? std::to_string(r.false_alarms) : std::string("-"), r.mean_abs_error_us,
        r.p95_abs_error_us, r.max_abs_error_us, r.bound_coverage, d);
    json row = {{"scenario", r.scenario},
                {"description", r.description},
                {"estimator", r.estimator},
                {"seeds", r.seeds},
                {"mean_abs_error_us", r.mean_abs_error_us},
                {"p95_abs_error_us", r.p95_abs_error_us},
                {"max_abs_error_us", r.max_abs_error_us},
                {"bound_coverage", number_or_null(r.bound_coverage)}};
    if (r.detects) {
      row["false_alarms"] = r.false_alarms;
      row["detection_delays_s"] = delays;
      row["missed"] = r.missed;
    }
    out.push_back(row);
  }
  return {std::move(text), json{{"results", out}}, true};
}

StageReport ablation_report(const sync::ScenarioStudyOptions& a,
                            const std::vector<sync::AblationRow>& rows) {
  std::string text = fmt::format("{} seeds x {:.1f} h per row\n", a.seeds, a.hours);
  text += fmt::format("{:<50} {:>10} {:>12} {:>14} {:>14} {:>7}\n", "thresholds", "false/quiet",
                      "false/load x4", "mean delay s", "worst delay s", "missed");
  json out = json::array();
  for (const auto& r : rows) {
    text += fmt::format("{:<50} {:>10} {:>12} {:>14.1f} {:>14.1f} {:>7}\n", r.thresholds,
                        r.false_alarms_quiet, r.false_alarms_load_x4, r.mean_delay_s,
                        r.worst_delay_s, r.missed);
    out.push_back({{"thresholds", r.thresholds},
                   {"false_alarms_quiet", r.false_alarms_quiet},
                   {"false_alarms_load_x4", r.false_alarms_load_x4},
                   {"skew_change_mean_delay_s", r.mean_delay_s},
                   {"skew_change_worst_delay_s", r.worst_delay_s},
                   {"missed", r.missed}});
  }
  return {std::move(text), json{{"ablation", out}, {"seeds", a.seeds}, {"hours", a.hours}}, true};
}

StageReport skew_bounds_report(const sync::SkewBoundsOptions& a, const sync::SkewBoundsTable& t) {
  StageReport r;
  const auto& w = a.delay;
  r.text = fmt::format(
      "Minimum detectable skew error per window (Table 8.1): Weibull k={} lambda={} s, "
      "{} Hz, confidence {}\n",
      w.shape, w.scale, a.rate_hz, a.confidence);
  r.text += fmt::format("{:>10} {:>10} {:>24} {:>22}\n", "window_s", "samples",
                        "min_detectable_skew_ppm", "skew_bound_7.52_ppm");
  json rows = json::array();
  for (const auto& row : t.rows) {
    r.text += fmt::format("{:>10.1f} {:>10} {:>24.2f} {:>22.2f}\n", row.window_s, row.samples,
                          row.min_detectable_skew * 1e6, row.skew_bound_752 * 1e6);
    rows.push_back({{"window_s", row.window_s},
                    {"samples", row.samples},
                    {"min_detectable_skew_ppm", row.min_detectable_skew * 1e6},
                    {"skew_bound_752_ppm", row.skew_bound_752 * 1e6}});
  }
  r.summary = {{"weibull_k", w.shape},
               {"weibull_lambda_s", w.scale},
               {"rate_hz", a.rate_hz},
               {"confidence", a.confidence},
               {"rows", rows}};
  if (t.required) {
    const double period = 1.0 / a.rate_hz, nm = t.required->maxsep, nn = t.required->moon;
    r.text += fmt::format(
        "Samples for {} PPB at confidence {}: MaxSep {} ({:.1f} s), Moon {} ({:.1f} s) "
        "(Eqs. 7.60, 7.61)\n",
        a.target_skew_ppb, a.confidence, nm, nm * period, nn, nn * period);
    r.summary["required_samples"] = {{"target_skew_ppb", a.target_skew_ppb},
                                     {"maxsep", nm},
                                     {"moon", nn},
                                     {"maxsep_s", nm * period},
                                     {"moon_s", nn * period}};
  }
  return r;
}

}  // namespace chronoscan::experiments
