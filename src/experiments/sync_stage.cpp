#include "chronoscan/experiments/sync_stage.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "chronoscan/plot/svg_plot.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"

namespace chronoscan::experiments {

namespace cs = chronoscan::sync;
using nlohmann::json;

namespace {

// Two clocks on a robot LAN: the client runs 60 PPM fast and 250 ms ahead; NTP steps it
// by +20 ms at 90 s and then changes its frequency by +40 PPM at 140 s.
cs::SimulationOptions sync_scenario(std::uint64_t seed) {
  cs::SimulationOptions o;
  o.seed = seed;
  o.duration_s = 180;
  o.rate_hz = 10;
  o.clock.initial_offset_s = 0.25;
  o.clock.skew = 60e-6;
  o.clock.steps = {{90, 0.020}};
  o.clock.skew_changes = {{140, 40e-6}};
  o.link.up.min_delay_s = o.link.down.min_delay_s = 0.5e-3;
  o.link.up.excess = o.link.down.excess = cs::WeibullParams{2.52, 350e-6, 0};
  return o;
}

std::string us(std::optional<double> ns) {
  if (!ns) return "-";
  return fmt::format("{:.1f}", *ns / 1e3);
}

struct EstimatorRun {
  std::string name;
  cs::ScenarioReport report;
};

json us_or_null(std::optional<double> ns) { return ns ? json(*ns / 1e3) : json(nullptr); }

std::string format_seconds_or_empty(double seconds) {
  if (!std::isfinite(seconds)) return {};
  return fmt::format("{:.9f}", seconds);
}

// The corridor (bound offsets minus the true offset) and, for each stretch between
// upsets, the lines of maximum separation a MaxSep estimator ends with.
plot::Figure corridor_figure(const std::vector<cs::SimulatedExchange>& xs,
                             const cs::SimulationOptions& o, double from_s, double to_s,
                             const std::string& title) {
  plot::Figure f;
  f.title = title;
  f.x.label = "true time [s]";
  f.y.label = "offset bound - true offset [us]";
  plot::Series lower{
      "lower bounds Cc(t0) - Cs(t1)", {}, {}, plot::Series::Style::kPoints, "#0072B2", 1, 1.3};
  plot::Series upper{
      "upper bounds Cc(t3) - Cs(t2)", {}, {}, plot::Series::Style::kPoints, "#D55E00", 1, 1.3};
  const double origin_s = 1e-9 * static_cast<double>(o.server_epoch_ns);
  // The true Cc - Cs at true time s, as the readings carry it (epochs included).
  const double epochs_ns = static_cast<double>(o.client_epoch_ns - o.server_epoch_ns);
  auto true_tau_ns = [&](double s) { return epochs_ns + o.clock.offset_at(s) * 1e9; };
  for (const auto& x : xs) {
    const double t1 = 1e-9 * static_cast<double>(x.exchange.server_recv.ns()) - origin_s;
    const double t2 = 1e-9 * static_cast<double>(x.exchange.server_send.ns()) - origin_s;
    if (t2 < from_s || t1 > to_s) continue;
    lower.x.push_back(t1);
    lower.y.push_back((static_cast<double>(x.exchange.lower_bound().count()) - true_tau_ns(t1)) /
                      1e3);
    upper.x.push_back(t2);
    upper.y.push_back((static_cast<double>(x.exchange.upper_bound().count()) - true_tau_ns(t2)) /
                      1e3);
  }
  f.series.push_back(lower);
  f.series.push_back(upper);
  // Scale to the bulk of the corridor: an exchange that straddles a step sits far off.
  std::vector<double> all = lower.y;
  all.insert(all.end(), upper.y.begin(), upper.y.end());
  if (all.size() > 20) {
    std::sort(all.begin(), all.end());
    const double lo = all[all.size() / 200], hi = all[all.size() - 1 - all.size() / 200];
    f.y.min = lo - 0.15 * (hi - lo);
    f.y.max = hi + 0.15 * (hi - lo);
  }

  // Stretches of linear behaviour between the scenario's upsets.
  std::vector<double> cuts = {0};
  for (const auto& s : o.clock.steps) cuts.push_back(s.at_s);
  for (const auto& s : o.clock.skew_changes) cuts.push_back(s.at_s);
  cuts.push_back(o.duration_s + 1);
  std::sort(cuts.begin(), cuts.end());
  bool labelled = false;
  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const double a = std::max(cuts[c], from_s), b = std::min(cuts[c + 1] - 1e-3, to_s);
    if (a >= b) continue;
    cs::MaxSepEstimator m;
    for (const auto& x : xs) {
      const double t = x.true_time_s;
      if (t >= cuts[c] + 0.05 && t < cuts[c + 1]) m.update(x.exchange);
    }
    if (!m.solver().has_solution()) continue;
    const auto& sol = m.solver().solution();
    plot::Series up{labelled ? "" : "lines of maximum separation",
                    {},
                    {},
                    plot::Series::Style::kLine,
                    "#000000",
                    1.6,
                    1};
    plot::Series lo{"", {}, {}, plot::Series::Style::kLine, "#000000", 1.6, 1};
    plot::Series mid{labelled ? "" : "TICSync offset estimate (midline)",
                     {},
                     {},
                     plot::Series::Style::kDashed,
                     "#009E73",
                     1.6,
                     1};
    labelled = true;
    const cs::Duration origin = m.frame().offset_origin();
    for (int k = 0; k <= 200; ++k) {
      const double s = a + (b - a) * k / 200.0;
      const std::int64_t rel =
          (cs::ServerTime::from_ns(o.server_epoch_ns +
                                   static_cast<std::int64_t>(std::llround(s * 1e9))) -
           m.frame().time_origin())
              .count();
      const double base = static_cast<double>(origin.count()) - true_tau_ns(s);
      up.x.push_back(s);
      up.y.push_back((base + sol.upper_at(rel)) / 1e3);
      lo.x.push_back(s);
      lo.y.push_back((base + sol.lower_at(rel)) / 1e3);
      mid.x.push_back(s);
      mid.y.push_back((base + sol.midline_at(rel)) / 1e3);
    }
    f.series.push_back(up);
    f.series.push_back(lo);
    f.series.push_back(mid);
  }
  for (const auto& s : o.clock.steps) {
    if (s.at_s >= from_s && s.at_s <= to_s)
      f.markers.push_back({s.at_s, fmt::format("step {:+.0f} ms", s.offset_s * 1e3), "", true});
  }
  for (const auto& s : o.clock.skew_changes) {
    if (s.at_s >= from_s && s.at_s <= to_s)
      f.markers.push_back({s.at_s, fmt::format("skew {:+.0f} PPM", s.delta * 1e6), "", true});
  }
  return f;
}

// The exchange log and the truth behind it, replayable with `chronoscan sync replay`.
void write_exchange_logs(const std::vector<cs::SimulatedExchange>& xs,
                         common::StagedDirectory& dir) {
  common::AtomicFileWriter w(dir.path("sync_exchanges.csv"));
  cs::write_exchange_csv_header(w.stream());
  for (const auto& x : xs) cs::write_exchange_csv_row(w.stream(), x.exchange);
  w.commit();
  common::AtomicFileWriter t(dir.path("sync_truth.csv"));
  t.stream() << "client_recv,true_server_time\n";
  for (const auto& x : xs) {
    t.stream() << cs::format_seconds(x.exchange.client_recv.ns()) << ','
               << cs::format_seconds(x.true_server_at_client_recv.ns()) << '\n';
  }
  t.commit();
}

// Replay-format estimates of TICSync+.
void write_ticsync_estimates(const std::vector<cs::SimulatedExchange>& xs,
                             common::StagedDirectory& dir) {
  common::AtomicFileWriter w(dir.path("sync_ticsync_estimates.csv"));
  w.stream() << "client_recv,server_time,error_bound,event,true_server_time\n";
  cs::TicSyncPlus t;
  for (const auto& x : xs) {
    const auto u = t.update(x.exchange);
    w.stream() << cs::format_seconds(x.exchange.client_recv.ns()) << ',';
    if (const auto m = t.model()) {
      const auto s = m->to_server(x.exchange.client_recv);
      w.stream() << cs::format_seconds(s.ns()) << ','
                 << format_seconds_or_empty(1e-9 * t.error_bound().at(s));
    } else {
      w.stream() << ',';
    }
    w.stream() << ',' << cs::to_string(u.event) << ','
               << cs::format_seconds(x.true_server_at_client_recv.ns()) << '\n';
  }
  w.commit();
}

// The estimators' errors at 1, 10 and 60 s and after the upsets: the text and the JSON rows.
json estimator_table(const std::vector<EstimatorRun>& runs, std::string& text) {
  text += fmt::format("{:<14} {:>10} {:>10} {:>10} {:>14} {:>12}  {}\n", "estimator", "|err|@1s",
                      "|err|@10s", "|err|@60s", "mean 95-180s", "max 95-180s", "(us)");
  json table = json::array();
  for (const auto& r : runs) {
    const auto e1 = cs::abs_error_at(r.report.trace, 1.0);
    const auto e10 = cs::abs_error_at(r.report.trace, 10.0);
    const auto e60 = cs::abs_error_at(r.report.trace, 60.0);
    const auto late = cs::summarize(r.report.trace, 95, 180);
    text += fmt::format("{:<14} {:>10} {:>10} {:>10} {:>14.1f} {:>12.1f}\n", r.name, us(e1),
                        us(e10), us(e60), late.mean_abs_ns / 1e3, late.max_abs_ns / 1e3);
    table.push_back({{"estimator", r.name},
                     {"abs_error_us_at_1s", us_or_null(e1)},
                     {"abs_error_us_at_10s", us_or_null(e10)},
                     {"abs_error_us_at_60s", us_or_null(e60)},
                     {"mean_abs_error_us_95_180s", late.mean_abs_ns / 1e3},
                     {"max_abs_error_us_95_180s", late.max_abs_ns / 1e3}});
  }
  return table;
}

// TICSync+'s detections, as a line of text and JSON.
json detections(const cs::ScenarioReport& ts, std::string& text) {
  text += "\nTICSync+ detections:";
  json det = json::array();
  for (const auto& u : ts.upsets) {
    text +=
        fmt::format("  {} at {:.0f} s -> {}", u.kind, u.at_s,
                    u.detected_after_s ? fmt::format("detected after {:.2f} s", *u.detected_after_s)
                                       : "missed");
    det.push_back(
        {{"kind", u.kind},
         {"at_s", u.at_s},
         {"detected_after_s", u.detected_after_s ? json(*u.detected_after_s) : json(nullptr)}});
  }
  return det;
}

double abs_error_us(const cs::TracePoint& p) {
  return p.has_estimate ? std::max(std::fabs(p.error_ns) / 1e3, 1e-3) : NAN;
}

// sync_error.svg: every estimator's error against truth; TICSync+'s error and its bound.
void write_error_figures(const std::vector<EstimatorRun>& runs, common::StagedDirectory& dir) {
  const auto& ts = runs[0].report;
  plot::Figure err;
  err.title = "Offset error against truth (|estimated - true server time| at each exchange)";
  err.x.label = "true time [s]";
  err.y = {"|error| [us]", true, 0.01, 1e5};
  for (const auto& r : runs) {
    plot::Series s{r.name, {}, {}, plot::Series::Style::kLine, "", r.name == "ticsync+" ? 2.0 : 1.0,
                   1};
    for (const auto& p : r.report.trace) {
      s.x.push_back(p.time_s);
      s.y.push_back(abs_error_us(p));
    }
    err.series.push_back(s);
  }
  plot::Figure bound;
  bound.title = "TICSync+: error and its reported 95 % bound";
  bound.x.label = "true time [s]";
  bound.y = {"[us]", true, 0.01, 1e5};
  plot::Series e{"|error|", {}, {}, plot::Series::Style::kLine, "#0072B2", 1.2, 1};
  plot::Series b{"95 % bound", {}, {}, plot::Series::Style::kLine, "#D55E00", 1.2, 1};
  for (const auto& p : ts.trace) {
    e.x.push_back(p.time_s);
    e.y.push_back(abs_error_us(p));
    b.x.push_back(p.time_s);
    b.y.push_back(std::isfinite(p.bound_ns) ? p.bound_ns / 1e3 : NAN);
  }
  bound.series = {e, b};
  for (const auto& u : ts.upsets) {
    err.markers.push_back({u.at_s, u.kind, "", true});
    bound.markers.push_back({u.at_s, u.kind, "", true});
    if (u.detected_after_s)
      bound.markers.push_back({u.at_s + *u.detected_after_s, "detected", "#009E73", false});
  }
  common::write_file_atomically(dir.path("sync_error.svg"), plot::render_svg({err, bound}));
}

}  // namespace

StageReport run_sync_stage(const SyncStageOptions& a, common::StagedDirectory& dir,
                           common::LogSink* log) {
  (void)log;  // nothing to note: the stage takes about a second
  if (auto m = a.validate(); !m.empty()) throw std::invalid_argument("SyncStageOptions." + m);
  StageReport rep;
  std::string& text = rep.text;
  text += "== Stage 1: clock synchronisation (thesis ch. 6-8) ==\n";
  const cs::SimulationOptions o = sync_scenario(a.seed);
  text += fmt::format(
      "Two simulated clocks: client skew {:.0f} PPM, offset {:.0f} ms; NTP-style step {:+.0f} ms "
      "at {:.0f} s, skew change {:+.0f} PPM at {:.0f} s.\n",
      o.clock.skew * 1e6, o.clock.initial_offset_s * 1e3, o.clock.steps[0].offset_s * 1e3,
      o.clock.steps[0].at_s, o.clock.skew_changes[0].delta * 1e6, o.clock.skew_changes[0].at_s);
  text += fmt::format(
      "Network: 0.5 ms minimum delay each way + Weibull(k=2.52, lambda=350 us), {:.0f} Hz "
      "exchanges for {:.0f} s (seed {}).\n\n",
      o.rate_hz, o.duration_s, a.seed);
  const auto xs = cs::simulate_exchanges(o);
  write_exchange_logs(xs, dir);

  std::vector<EstimatorRun> runs;
  for (const char* n :
       {"ticsync+", "maxsep", "switching", "kalman", "least-squares", "midpoint", "moon"}) {
    auto est = cs::make_estimator(n);
    runs.push_back({n, cs::run_scenario(o, *est)});
  }
  const json table = estimator_table(runs, text);
  const auto& ts = runs[0].report;
  const json det = detections(ts, text);
  const auto cov = cs::summarize(ts.trace, 10, 180);
  text += fmt::format("; false alarms {}; 95 % bound held {:.1f} % of the time after 10 s.\n",
                      ts.false_alarms, 100 * cov.coverage);
  write_ticsync_estimates(xs, dir);

  std::vector<plot::Figure> corridor = {
      corridor_figure(xs, o, 0, 60,
                      "Bounds corridor and lines of maximum separation, first minute"),
      corridor_figure(xs, o, 0, o.duration_s,
                      "Whole run: a step at 90 s and a frequency change at 140 s")};
  common::write_file_atomically(dir.path("sync_corridor.svg"), plot::render_svg(corridor));
  write_error_figures(runs, dir);

  rep.summary = {{"scenario",
                  {{"seconds", o.duration_s},
                   {"rate_hz", o.rate_hz},
                   {"skew_ppm", o.clock.skew * 1e6},
                   {"offset_ms", o.clock.initial_offset_s * 1e3},
                   {"step_ms_at_90s", 20},
                   {"skew_change_ppm_at_140s", 40},
                   {"seed", a.seed}}},
                 {"estimators", table},
                 {"ticsync_plus_detections", det},
                 {"ticsync_plus_false_alarms", ts.false_alarms},
                 {"ticsync_plus_bound_coverage_after_10s", cov.coverage}};
  return rep;
}

}  // namespace chronoscan::experiments
