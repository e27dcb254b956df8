// `chronoscan demo`: the whole system on built-in data, written to ./chronoscan-demo/.
// Stage 1: clock synchronisation with TICSync+ against its peers. Stage 2: the time
// service live on loopback. Stage 3: surface reconstruction of the Stanford bunny.
// Stage 4: dense range from sparse laser and an image on Middlebury Motorcycle. Stage 5:
// the nodding laser, calibrated, its cloud reconstructed as a surface.
#include "demo.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/maxsep_estimator.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"
#include "cli_util.hpp"
#include "cloud_evaluation.hpp"
#include "depth_demo.hpp"
#include "laser_demo.hpp"
#include "live_experiment.hpp"
#include "mesh_render.hpp"
#include "svg_plot.hpp"

namespace chronoscan::cli {

namespace cs = chronoscan::sync;
using nlohmann::json;

namespace {

struct DemoArgs {
  std::string out = "chronoscan-demo";
  std::uint64_t seed = 7;
  double live_seconds = 20;
  std::string bunny = "data/cache/real/bunny00.off";  // from data/fetch.sh
  bool depth = true;
  DepthStageOptions depth_options;
  bool laser = true;
  LaserStageOptions laser_options;
};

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

void run_sync_stage(const DemoArgs& a, common::StagedDirectory& dir, json& summary) {
  fmt::print("== Stage 1: clock synchronisation (thesis ch. 6-8) ==\n");
  const cs::SimulationOptions o = sync_scenario(a.seed);
  fmt::print(
      "Two simulated clocks: client skew {:.0f} PPM, offset {:.0f} ms; NTP-style step {:+.0f} ms "
      "at {:.0f} s, skew change {:+.0f} PPM at {:.0f} s.\n",
      o.clock.skew * 1e6, o.clock.initial_offset_s * 1e3, o.clock.steps[0].offset_s * 1e3,
      o.clock.steps[0].at_s, o.clock.skew_changes[0].delta * 1e6, o.clock.skew_changes[0].at_s);
  fmt::print(
      "Network: 0.5 ms minimum delay each way + Weibull(k=2.52, lambda=350 us), {:.0f} Hz "
      "exchanges for {:.0f} s (seed {}).\n\n",
      o.rate_hz, o.duration_s, a.seed);
  const auto xs = cs::simulate_exchanges(o);

  // The exchange log and the truth behind it, replayable with `chronoscan sync replay`.
  {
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

  const std::vector<std::string> names = {"ticsync+",      "maxsep",   "switching", "kalman",
                                          "least-squares", "midpoint", "moon"};
  std::vector<EstimatorRun> runs;
  for (const auto& n : names) {
    auto est = cs::make_estimator(n);
    runs.push_back({n, cs::run_scenario(o, *est)});
  }

  fmt::print("{:<14} {:>10} {:>10} {:>10} {:>14} {:>12}  {}\n", "estimator", "|err|@1s",
             "|err|@10s", "|err|@60s", "mean 95-180s", "max 95-180s", "(us)");
  json table = json::array();
  for (const auto& r : runs) {
    const auto e1 = cs::abs_error_at(r.report.trace, 1.0);
    const auto e10 = cs::abs_error_at(r.report.trace, 10.0);
    const auto e60 = cs::abs_error_at(r.report.trace, 60.0);
    const auto late = cs::summarize(r.report.trace, 95, 180);
    fmt::print("{:<14} {:>10} {:>10} {:>10} {:>14.1f} {:>12.1f}\n", r.name, us(e1), us(e10),
               us(e60), late.mean_abs_ns / 1e3, late.max_abs_ns / 1e3);
    table.push_back({{"estimator", r.name},
                     {"abs_error_us_at_1s", e1 ? json(*e1 / 1e3) : json(nullptr)},
                     {"abs_error_us_at_10s", e10 ? json(*e10 / 1e3) : json(nullptr)},
                     {"abs_error_us_at_60s", e60 ? json(*e60 / 1e3) : json(nullptr)},
                     {"mean_abs_error_us_95_180s", late.mean_abs_ns / 1e3},
                     {"max_abs_error_us_95_180s", late.max_abs_ns / 1e3}});
  }
  const auto& ts = runs[0].report;
  fmt::print("\nTICSync+ detections:");
  json det = json::array();
  for (const auto& u : ts.upsets) {
    fmt::print("  {} at {:.0f} s -> {}", u.kind, u.at_s,
               u.detected_after_s ? fmt::format("detected after {:.2f} s", *u.detected_after_s)
                                  : "missed");
    det.push_back(
        {{"kind", u.kind},
         {"at_s", u.at_s},
         {"detected_after_s", u.detected_after_s ? json(*u.detected_after_s) : json(nullptr)}});
  }
  const auto cov = cs::summarize(ts.trace, 10, 180);
  fmt::print("; false alarms {}; 95 % bound held {:.1f} % of the time after 10 s.\n",
             ts.false_alarms, 100 * cov.coverage);

  // Replay-format estimates of TICSync+.
  {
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

  // Figures.
  std::vector<plot::Figure> corridor = {
      corridor_figure(xs, o, 0, 60,
                      "Bounds corridor and lines of maximum separation, first minute"),
      corridor_figure(xs, o, 0, o.duration_s,
                      "Whole run: a step at 90 s and a frequency change at 140 s")};
  common::write_file_atomically(dir.path("sync_corridor.svg"), plot::render_svg(corridor));

  plot::Figure err;
  err.title = "Offset error against truth (|estimated - true server time| at each exchange)";
  err.x.label = "true time [s]";
  err.y = {"|error| [us]", true, 0.01, 1e5};
  for (const auto& r : runs) {
    plot::Series s{r.name, {}, {}, plot::Series::Style::kLine, "", r.name == "ticsync+" ? 2.0 : 1.0,
                   1};
    for (const auto& p : r.report.trace) {
      s.x.push_back(p.time_s);
      s.y.push_back(p.has_estimate ? std::max(std::fabs(p.error_ns) / 1e3, 1e-3) : NAN);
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
    e.y.push_back(p.has_estimate ? std::max(std::fabs(p.error_ns) / 1e3, 1e-3) : NAN);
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

  summary["sync"] = {{"scenario",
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
}

// Stage 2: the time service live on loopback: server, impairment proxy, two emulated
// clients (one stepped by NTP), and chronyd alongside when it is installed.
void run_live_stage(const DemoArgs& a, common::StagedDirectory& dir, json& summary) {
  fmt::print("\n== Stage 2: the time service, live on loopback (thesis sec. 6.1, 6.5) ==\n");
  const std::string work = dir.path("live");
  std::filesystem::create_directories(work);
  LiveOptions o;
  o.work_dir = work;
  o.duration_s = a.live_seconds;
  o.seed = a.seed;
  o.clients = {LiveClientSpec{"robot-a", 100, 250, {}, {}},
               LiveClientSpec{"robot-b", -35, -80, {fmt::format("{}:8", a.live_seconds / 2)}, {}}};
  fmt::print(
      "server + impairment proxy (0.5 ms + Weibull(2.52, 350 us) each way, 10 % loss, 5 % "
      "duplicates,\n"
      "10 % reordered by 150 ms) + robot-a (100 PPM, +250 ms) + robot-b (-35 PPM, -80 ms, NTP step "
      "+8 ms at "
      "{:.0f} s){} for {:.0f} s\n",
      a.live_seconds / 2, o.chrony ? " + chronyd -x" : "", a.live_seconds);
  const LiveResult r = run_live_experiment(o);
  auto us = [](const std::optional<double>& v) {
    return v ? fmt::format("{:.1f}", *v / 1e3) : std::string("-");
  };
  fmt::print("{:<12} {:>12} {:>12} {:>16} {:>10}\n", "client", "|err|@5s us", "|err|@10s",
             "max after 5 s", "coverage");
  json clients = json::array();
  for (const auto& c : r.clients) {
    fmt::print("{:<12} {:>12} {:>12} {:>16.1f} {:>10.3f}\n", c.name, us(c.abs_error_at_5s),
               us(c.abs_error_at_10s), c.max_abs_error_after_5s / 1e3, c.coverage_after_10s);
    for (const auto& d : c.detections) {
      fmt::print("    {}: {}\n", d.what,
                 d.delay_s ? fmt::format("detected after {:.2f} s", *d.delay_s)
                           : std::string("not detected"));
    }
    clients.push_back(
        {{"name", c.name},
         {"abs_error_us_at_5s", c.abs_error_at_5s ? json(*c.abs_error_at_5s / 1e3) : json(nullptr)},
         {"abs_error_us_at_10s",
          c.abs_error_at_10s ? json(*c.abs_error_at_10s / 1e3) : json(nullptr)},
         {"max_abs_error_us_after_5s", c.max_abs_error_after_5s / 1e3},
         {"bound_coverage_after_10s", c.coverage_after_10s}});
  }
  if (r.chrony.ran) {
    fmt::print(
        "{:<12} {:>12} {:>12}   (chronyd -x on the same path; its clock is the server's, so\n"
        "{:<12} {:>12} {:>12}    its tracking offset is its error)\n",
        "chronyd", us(r.chrony.abs_error_at_5s), us(r.chrony.abs_error_at_10s), "", "", "");
  } else {
    fmt::print("chrony comparison skipped: {}\n", r.chrony.note);
  }
  plot::Figure f;
  f.title = "Live: |error| against truth on an impaired loopback path";
  f.x.label = "time since start [s]";
  f.y = {"|error| [us]", true, 0.01, 1e6};
  for (const auto& c : r.clients) {
    plot::Series s{c.name, {}, {}, plot::Series::Style::kLine, "", 1.4, 1};
    for (const auto& row : c.rows) {
      s.x.push_back(row.t_s);
      s.y.push_back(std::max(std::fabs(row.error_ns) / 1e3, 1e-3));
    }
    f.series.push_back(s);
    for (const auto& d : c.detections) f.markers.push_back({d.at_s, c.name + " step", "", true});
  }
  if (!r.chrony.offsets.empty()) {
    plot::Series s{"chronyd -x", {}, {}, plot::Series::Style::kPoints, "#000000", 1, 2.5};
    for (const auto& [t, off] : r.chrony.offsets) {
      s.x.push_back(t);
      s.y.push_back(std::max(std::fabs(off) / 1e3, 1e-3));
    }
    f.series.push_back(s);
  }
  common::write_file_atomically(dir.path("live_error.svg"), plot::render_svg(f));
  summary["live"] = {
      {"seconds", a.live_seconds},
      {"clients", clients},
      {"chrony_ran", r.chrony.ran},
      {"chrony_abs_error_us_at_5s",
       r.chrony.abs_error_at_5s ? json(*r.chrony.abs_error_at_5s / 1e3) : json(nullptr)},
      {"chrony_abs_error_us_at_10s",
       r.chrony.abs_error_at_10s ? json(*r.chrony.abs_error_at_10s / 1e3) : json(nullptr)}};
}

// Stage 3: the bunny (real scanned geometry, CGAL's data from Debian) seen by six
// simulated range sensors with noise of 0.25 % of its size, reconstructed with the
// thesis's pipeline; the mesh, a picture and the scores against the true surface.
bool run_cloud_stage(const DemoArgs& a, common::StagedDirectory& dir, json& summary) {
  fmt::print("\n== Stage 3: surface reconstruction (thesis ch. 2) ==\n");
  namespace cc = chronoscan::cloud;
  cc::TriangleMesh truth;
  try {
    truth = cc::read_mesh(a.bunny);
  } catch (const cc::CloudIoError& e) {
    fmt::print("skipped: {} (data/fetch.sh downloads it from Debian's libcgal-demo)\n", e.what());
    summary["cloud"] = {{"skipped", e.what()}};
    return false;
  }
  fmt::print("{}: {} vertices, {} triangles; 6 simulated views, noise 0.25 % of the diagonal\n",
             a.bunny, truth.vertex_count(), truth.triangle_count());
  CloudEvalOptions o;
  o.noise = {0.0025};
  o.seed = a.seed;
  auto rows = evaluate_reconstruction(
      truth, o, [](const std::string& s) { std::fprintf(stderr, "chronoscan: %s\n", s.c_str()); });
  print_eval_rows(rows);
  cc::write_mesh_ply(dir.path("cloud_bunny_mesh.ply"), rows[0].mesh);
  RenderOptions ro;
  ro.view_dir = cc::Vec3(-0.2, -0.15, -1);  // the bunny faces +z in its file
  common::write_file_atomically(dir.path("cloud_bunny.png"), render_mesh_png(rows[0].mesh, ro));
  summary["cloud"] = {{"mesh", a.bunny}, {"results", eval_rows_json(rows)}};
  return true;
}

void run_demo(const DemoArgs& a) {
  common::StagedDirectory dir(a.out);
  json summary;
  run_sync_stage(a, dir, summary);
  if (a.live_seconds > 0) run_live_stage(a, dir, summary);
  const bool cloud = !a.bunny.empty() && run_cloud_stage(a, dir, summary);
  DepthStageOptions dopt = a.depth_options;
  dopt.seed = a.seed;
  const bool depth = a.depth && run_depth_stage(dopt, dir, summary);
  if (a.laser) {
    LaserStageOptions lopt = a.laser_options;
    lopt.seed = a.seed;
    run_laser_stage(lopt, dir, summary);
  }
  common::write_file_atomically(dir.path("summary.json"), summary.dump(2) + "\n");
  common::write_file_atomically(
      dir.path("README.md"),
      "# chronoscan demo output\n\n"
      "Stage 1, clock synchronisation (thesis chapters 6-8):\n\n"
      "- `sync_exchanges.csv` - the simulated two-way exchanges (replay with `chronoscan sync "
      "replay`)\n"
      "- `sync_truth.csv` - the true server time at each exchange's client_recv\n"
      "- `sync_ticsync_estimates.csv` - TICSync+ estimates, 95 % bounds and events, with truth\n"
      "- `sync_corridor.svg` - the bounds corridor with the lines of maximum separation\n"
      "- `sync_error.svg` - error against truth of TICSync+ and its peers; TICSync+'s bound\n"
      "- `summary.json` - the printed tables\n\n"
      "Stage 2, the time service live on loopback:\n\n"
      "- `live/` - logs of the server, impairment proxy, clients (exchanges, estimates with truth) "
      "and chronyd\n"
      "- `live_error.svg` - error against truth of both clients, and of chronyd -x on the same "
      "path\n\n"
      "Stage 3, surface reconstruction (thesis chapter 2):\n\n"
      "- `cloud_bunny_mesh.ply` - the bunny reconstructed from six noisy simulated scans\n"
      "- `cloud_bunny.png` - a picture of it (back faces blue: there should be none)\n\n"
      "Stage 4, dense range from sparse laser and an image (thesis chapter 5):\n\n"
      "- `depth_errors.png` - Motorcycle's image, then the range error of mrf2 and of the best "
      "peer at 0.01 measurements per pixel (black = 0, pale yellow = 0.25 m or more, slate blue "
      "= no ground truth)\n"
      "- `depth_ranges.png` - the true range, mrf2's and the best peer's (near = bright)\n"
      "- `depth_mrf2.pfm` - mrf2's dense range image, metres\n\n"
      "Stage 5, the nodding laser (thesis chapter 3):\n\n"
      "- `laser_area_curve.svg` - the area enclosed by the mid-beam curve against the trial "
      "offset (fig. 3.6)\n"
      "- `laser_cloud_before.png`, `laser_cloud_after.png` - the cloud paired by nearest "
      "timestamps, and after temporal calibration\n"
      "- `laser_slice_before.png`, `laser_slice_after.png` - the vertical slice straight ahead, "
      "seen from the side: doubled surfaces before\n"
      "- `laser_calibration.json` - the calibration file; `laser_cloud.ply` - the calibrated "
      "cloud with per-point time and sensor origin\n"
      "- `laser_mesh.ply`, `laser_mesh.png` - that cloud reconstructed by stage 3's pipeline\n");
  dir.commit();
  fmt::print(
      "\nWrote {}/: summary.json, sync_corridor.svg, sync_error.svg, sync_exchanges.csv, "
      "sync_truth.csv, sync_ticsync_estimates.csv{}{}{}{}\n",
      a.out, a.live_seconds > 0 ? ", live_error.svg, live/" : "",
      cloud ? ", cloud_bunny_mesh.ply, cloud_bunny.png" : "",
      depth ? ", depth_errors.png, depth_ranges.png, depth_mrf2.pfm" : "",
      a.laser ? ", laser_*.png, laser_area_curve.svg, laser_cloud.ply, laser_mesh.ply" : "");
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  auto* c =
      app.add_subcommand("demo", "Run the whole system on built-in data into ./chronoscan-demo/");
  c->add_option("--out,-o", a->out, "output directory (replaced atomically)")
      ->capture_default_str();
  c->add_option("--seed", a->seed, "random seed of the simulated data")->capture_default_str();
  c->add_option("--live-seconds", a->live_seconds, "length of the live network stage (0 = skip it)")
      ->capture_default_str();
  c->add_option("--bunny", a->bunny,
                "ground-truth mesh for the reconstruction stage ('' = skip it; data/fetch.sh "
                "downloads the default)")
      ->capture_default_str();
  c->add_flag("!--no-depth", a->depth, "skip the dense-range stage");
  c->add_flag("!--no-laser", a->laser, "skip the nodding-laser stage");
  c->add_option("--laser-offset-ms", a->laser_options.timing_offset_ms,
                "true timing offset of the nodding-laser stage's capture [ms]")
      ->capture_default_str();
  c->add_option("--depth-params", a->depth_options.params,
                "frozen parameters of the dense-range stage ('' = the thesis's values)")
      ->capture_default_str();
  c->footer("Example:\n  chronoscan demo            # writes ./chronoscan-demo/");
  c->callback([a] { run_demo(*a); });
}

}  // namespace chronoscan::cli
