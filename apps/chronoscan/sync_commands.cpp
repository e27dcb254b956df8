// `chronoscan sync ...`: Monte Carlo (simulate), replay of exchange logs, the error
// model's tables (bounds) and the upset scenarios (scenarios).
#include "sync_commands.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/sync/error_model.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/evaluation.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/scenarios.hpp"
#include "chronoscan/sync/simulation.hpp"
#include "chronoscan/sync/ticsync_plus.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cs = chronoscan::sync;
using nlohmann::json;

namespace {

std::vector<std::string> parse_estimators(const std::string& list) {
  auto names = split_list(list, "--estimators");
  for (const auto& n : names) {
    if (!cs::make_estimator(n)) {
      throw Error(fmt::format("unknown estimator '{}' (known: {})", n, cs::estimator_name_list()));
    }
  }
  return names;
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// ---- simulate ---------------------------------------------------------------------

struct SimulateArgs {
  std::size_t runs = 3000;
  double seconds = 60;
  double rate = 10;
  std::string delay = "weibull:k=0.4,lambda=1.35e-3";
  double min_delay = 5e-3;
  std::uint64_t seed = 1;
  std::string estimators = "moon,maxsep";
  std::string json_path;
  unsigned threads = 0;
  double max_skew_ppm = 1000;
  double max_offset_ms = 200;
};

// Sums for one block of runs: [estimator][exchange].
struct Sums {
  std::vector<std::vector<double>> skew, offset;
  std::vector<std::vector<std::size_t>> count;
  Sums(std::size_t e, std::size_t n)
      : skew(e, std::vector<double>(n)),
        offset(e, std::vector<double>(n)),
        count(e, std::vector<std::size_t>(n)) {}
};

void run_simulate(const SimulateArgs& a) {
  const cs::WeibullParams delay = parse_weibull_spec(a.delay);
  const auto names = parse_estimators(a.estimators);
  if (a.runs == 0) throw Error("--runs must be at least 1");
  if (!(a.seconds > 0) || !(a.rate > 0)) throw Error("--seconds and --rate must be > 0");
  if (!(a.min_delay >= 0)) throw Error("--min-delay must be >= 0");
  const std::size_t n = static_cast<std::size_t>(std::ceil(a.seconds * a.rate - 1e-9));
  const std::size_t block = 50;
  const std::size_t blocks = (a.runs + block - 1) / block;
  std::vector<std::unique_ptr<Sums>> sums(blocks);
  std::atomic<std::size_t> next{0}, done_runs{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::string error;
  const auto t_start = std::chrono::steady_clock::now();

  auto worker = [&] {
    std::vector<std::unique_ptr<cs::ClockEstimator>> est;
    for (const auto& nm : names) est.push_back(cs::make_estimator(nm));
    try {
      for (std::size_t b; (b = next.fetch_add(1)) < blocks;) {
        auto s = std::make_unique<Sums>(names.size(), n);
        for (std::size_t r = b * block; r < std::min(a.runs, (b + 1) * block); ++r) {
          // Each run's clocks and delays come from its own stream (sec. 7.6: random skew up
          // to +-1000 PPM and offset up to +-200 ms per run).
          cs::Rng pick(a.seed * 0x9E3779B97F4A7C15ull + r);
          cs::SimulationOptions o;
          o.duration_s = a.seconds;
          o.rate_hz = a.rate;
          o.seed = pick.next_u64();
          o.clock.skew = (2 * pick.uniform() - 1) * a.max_skew_ppm * 1e-6;
          o.clock.initial_offset_s = (2 * pick.uniform() - 1) * a.max_offset_ms * 1e-3;
          o.link.up.min_delay_s = o.link.down.min_delay_s = a.min_delay;
          o.link.up.excess = o.link.down.excess = delay;
          for (auto& e : est) e->reset();
          cs::ExchangeSimulator sim(o);
          cs::SimulatedExchange x;
          for (std::size_t i = 0; i < n && sim.next(&x); ++i) {
            const double true_offset_ns = static_cast<double>(x.exchange.client_recv.ns() -
                                                              x.true_server_at_client_recv.ns());
            for (std::size_t k = 0; k < est.size(); ++k) {
              est[k]->update(x.exchange);
              const auto m = est[k]->model();
              if (!m) continue;
              const double off_ns = static_cast<double>((m->anchor_offset).count()) +
                                    m->offset_residual_ns(x.true_server_at_client_recv);
              s->offset[k][i] += std::fabs(off_ns - true_offset_ns) * 1e-9;
              s->skew[k][i] += std::fabs(m->skew - o.clock.skew);
              ++s->count[k][i];
            }
          }
          ++done_runs;
        }
        sums[b] = std::move(s);
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(error_mutex);
      error = e.what();
      failed = true;
      next = blocks;
    }
  };
  const unsigned threads =
      a.threads ? a.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
  Progress progress("simulate", a.runs);
  while (done_runs.load() < a.runs && !failed.load()) {
    progress.update(done_runs.load());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (auto& t : pool) t.join();
  progress.finish();
  if (!error.empty()) throw Error("simulate: " + error);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  // Combine the blocks in a fixed order: results do not depend on the thread count.
  Sums total(names.size(), n);
  for (const auto& s : sums) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      for (std::size_t i = 0; i < n; ++i) {
        total.skew[k][i] += s->skew[k][i];
        total.offset[k][i] += s->offset[k][i];
        total.count[k][i] += s->count[k][i];
      }
    }
  }
  json out;
  out["time_s"] = json::array();
  for (std::size_t i = 0; i < n; ++i) out["time_s"].push_back(static_cast<double>(i) / a.rate);
  out["estimators"] = json::object();
  for (std::size_t k = 0; k < names.size(); ++k) {
    json skew = json::array(), off = json::array(), cnt = json::array();
    for (std::size_t i = 0; i < n; ++i) {
      const double c = static_cast<double>(total.count[k][i]);
      skew.push_back(c > 0 ? json(total.skew[k][i] / c) : json(nullptr));
      off.push_back(c > 0 ? json(total.offset[k][i] / c) : json(nullptr));
      cnt.push_back(total.count[k][i]);
    }
    out["estimators"][names[k]] = {
        {"skew_abs_error_mean", skew}, {"offset_abs_error_mean", off}, {"runs_with_estimate", cnt}};
  }
  // Expected skew errors of Eqs. (7.56) and (7.58) after i + 1 exchanges.
  json ms = json::array(), mn = json::array();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t samples = i + 1;
    if (samples < 2) {
      ms.push_back(nullptr);
      mn.push_back(nullptr);
      continue;
    }
    ms.push_back(number_or_null(cs::maxsep_expected_skew_error(samples, 1.0 / a.rate, delay)));
    mn.push_back(number_or_null(cs::moon_expected_skew_error(samples, 1.0 / a.rate, delay)));
  }
  out["predicted"] = {{"maxsep", {{"skew_error_expected", ms}}},
                      {"moon", {{"skew_error_expected", mn}}}};
  out["config"] = {{"runs", a.runs},
                   {"seconds", a.seconds},
                   {"rate_hz", a.rate},
                   {"weibull_k", delay.shape},
                   {"weibull_lambda_s", delay.scale},
                   {"min_delay_s", a.min_delay},
                   {"seed", a.seed},
                   {"max_skew_ppm", a.max_skew_ppm},
                   {"max_offset_ms", a.max_offset_ms},
                   {"wall_time_s", wall_s}};
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, out.dump() + "\n");

  fmt::print("{} runs x {} s at {} Hz, Weibull k={} lambda={} s, min delay {} s ({:.2f} s wall)\n",
             a.runs, a.seconds, a.rate, delay.shape, delay.scale, a.min_delay, wall_s);
  fmt::print("{:>8} {:>16} {:>14} {:>14} {:>14}\n", "time_s", "estimator", "skew_err_ppm",
             "predicted_ppm", "offset_err_us");
  for (double t : {1.0, 2.0, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0}) {
    auto i = static_cast<std::size_t>(std::llround(t * a.rate));
    if (i >= n) {
      if (t > a.seconds + 1e-9) continue;
      i = n - 1;  // "at 60 s" of a 60 s run is its last exchange
    }
    for (std::size_t k = 0; k < names.size(); ++k) {
      const double c = static_cast<double>(total.count[k][i]);
      std::string pred = "-";
      if (names[k] == "maxsep" || names[k] == "moon") {
        const json& p = out["predicted"][names[k]]["skew_error_expected"][i];
        if (p.is_number()) pred = fmt::format("{:.4g}", p.get<double>() * 1e6);
      }
      fmt::print("{:>8.1f} {:>16} {:>14.4g} {:>14} {:>14.4g}\n", t, names[k],
                 c > 0 ? total.skew[k][i] / c * 1e6 : NAN, pred,
                 c > 0 ? total.offset[k][i] / c * 1e6 : NAN);
    }
  }
  if (!a.json_path.empty()) fmt::print("wrote {}\n", a.json_path);
}

// ---- replay -----------------------------------------------------------------------

struct ReplayArgs {
  std::string input;
  std::string estimator = "ticsync+";
  std::string out;
  bool json_summary = false;
};

void run_replay(const ReplayArgs& a) {
  auto est = cs::make_estimator(a.estimator);
  if (!est) {
    throw Error(
        fmt::format("unknown estimator '{}' (known: {})", a.estimator, cs::estimator_name_list()));
  }
  cs::ExchangeCsvResult csv;
  if (a.input == "-") {
    csv = cs::read_exchange_csv(std::cin, "<stdin>");
  } else {
    std::ifstream in(a.input, std::ios::binary);
    if (!in) throw Error(fmt::format("cannot open '{}': {}", a.input, std::strerror(errno)));
    csv = cs::read_exchange_csv(in, a.input);
  }
  if (!csv.ok) throw Error(csv.error);

  common::AtomicFileWriter writer(a.out);
  std::ostream& os = writer.stream();
  os << "client_recv,server_time,error_bound,event\n";
  std::size_t rejected = 0;
  std::size_t events[5] = {};
  std::string first_reject;
  for (const auto& row : csv.rows) {
    const cs::UpdateResult u = est->update(row.exchange);
    if (!u.accepted()) {
      if (first_reject.empty()) {
        first_reject = fmt::format("line {}: {}", row.line, cs::to_string(u.status));
      }
      ++rejected;
    }
    ++events[static_cast<int>(u.event)];
    os << cs::format_seconds(row.exchange.client_recv.ns()) << ',';
    if (const auto m = est->model()) {
      const cs::ServerTime s = m->to_server(row.exchange.client_recv);
      os << cs::format_seconds(s.ns()) << ',';
      const double b = est->error_bound().at(s);
      if (std::isfinite(b)) os << cs::format_seconds(cs::detail::saturating_round(std::ceil(b)));
    } else {
      os << ',';
    }
    os << ',' << cs::to_string(u.event) << '\n';
  }
  writer.commit();

  json summary = {{"input", a.input},
                  {"output", a.out},
                  {"estimator", a.estimator},
                  {"rows", csv.rows.size()},
                  {"rejected", rejected},
                  {"events",
                   {{"reset", events[1]},
                    {"skew_change", events[2]},
                    {"small_reset", events[3]},
                    {"outlier", events[4]}}},
                  {"status", cs::to_string(est->status())}};
  if (const auto m = est->model()) summary["skew"] = m->skew;
  if (a.json_summary) {
    fmt::print("{}\n", summary.dump(2));
  } else {
    fmt::print(
        "{}: {} exchanges through {} -> {} ({} rejected; {} resets, {} skew changes, "
        "{} small resets, {} outliers; status {})\n",
        a.input, csv.rows.size(), a.estimator, a.out, rejected, events[1], events[2], events[3],
        events[4], cs::to_string(est->status()));
  }
  if (rejected) {
    std::fprintf(stderr, "chronoscan: warning: %zu exchanges rejected (first at %s)\n", rejected,
                 first_reject.c_str());
  }
}

// ---- bounds -----------------------------------------------------------------------

struct BoundsArgs {
  double k = 2.52;
  double lambda = 350e-6;
  double rate = 5;
  double confidence = 0.95;
  std::string windows = "4,8,16,32,64,128,256,512,1024,2048";
  std::string json_path;
  double target_skew_ppb = 0;
};

void run_bounds(const BoundsArgs& a) {
  cs::WeibullParams w{a.k, a.lambda, 0};
  if (auto m = w.validate(); !m.empty()) throw Error("Weibull parameters: " + m);
  if (!(a.rate > 0)) throw Error("--rate must be > 0");
  if (!(a.confidence > 0 && a.confidence < 1)) throw Error("--confidence must lie in (0, 1)");
  const double period = 1.0 / a.rate;
  json rows = json::array();
  fmt::print(
      "Minimum detectable skew error per window (Table 8.1): Weibull k={} lambda={} s, "
      "{} Hz, confidence {}\n",
      a.k, a.lambda, a.rate, a.confidence);
  fmt::print("{:>10} {:>10} {:>24} {:>22}\n", "window_s", "samples", "min_detectable_skew_ppm",
             "skew_bound_7.52_ppm");
  for (double win : parse_number_list(a.windows, "--windows")) {
    if (!(win > 0)) throw Error("--windows: window lengths must be > 0 seconds");
    const auto samples = static_cast<std::size_t>(std::llround(win * a.rate));
    if (samples < 2) throw Error(fmt::format("--windows: {} s holds fewer than 2 samples", win));
    const double md = cs::min_detectable_skew_error(samples, period, w, a.confidence);
    const double b752 = cs::maxsep_skew_error_bound(samples, period, w, a.confidence);
    fmt::print("{:>10.1f} {:>10} {:>24.2f} {:>22.2f}\n", win, samples, md * 1e6, b752 * 1e6);
    rows.push_back({{"window_s", win},
                    {"samples", samples},
                    {"min_detectable_skew_ppm", md * 1e6},
                    {"skew_bound_752_ppm", b752 * 1e6}});
  }
  json out = {{"weibull_k", a.k},
              {"weibull_lambda_s", a.lambda},
              {"rate_hz", a.rate},
              {"confidence", a.confidence},
              {"rows", rows}};
  if (a.target_skew_ppb > 0) {
    const double eps = a.target_skew_ppb * 1e-9;
    const double nm = std::ceil(cs::required_samples_maxsep(eps, period, w, a.confidence));
    const double nn = std::ceil(cs::required_samples_moon(eps, period, w, a.confidence));
    fmt::print(
        "Samples for {} PPB at confidence {}: MaxSep {} ({:.1f} s), Moon {} ({:.1f} s) "
        "(Eqs. 7.60, 7.61)\n",
        a.target_skew_ppb, a.confidence, nm, nm * period, nn, nn * period);
    out["required_samples"] = {{"target_skew_ppb", a.target_skew_ppb},
                               {"maxsep", nm},
                               {"moon", nn},
                               {"maxsep_s", nm * period},
                               {"moon_s", nn * period}};
  }
  if (!a.json_path.empty()) {
    common::write_file_atomically(a.json_path, out.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json_path);
  }
}

// ---- scenarios --------------------------------------------------------------------

struct ScenariosArgs {
  std::size_t seeds = 5;
  std::uint64_t seed = 1;
  std::string estimators = "ticsync+,maxsep,switching,kalman,least-squares,midpoint";
  std::string json_path;
  bool ablation = false;
  double hours = 1;
};

// TICSync+'s threshold rules side by side: long quiet runs, the same with the network
// slowing x4 halfway, and detection of 50 and -20 PPM frequency changes.
void run_ablation(const ScenariosArgs& a) {
  struct Variant {
    const char* name;
    bool table81;
    double confidence;
    bool scaling;
  };
  const Variant variants[] = {
      {"table-8.1 (N) form, c=0.99", true, 0.99, false},
      {"table-8.1 (N) form, c=0.9999", true, 0.9999, false},
      {"eq-7.52 (N-1) form, c=0.99", false, 0.99, false},
      {"eq-7.52, c=0.99, window delay scaling (default)", false, 0.99, true}};
  const double seconds = a.hours * 3600;
  fmt::print("{} seeds x {:.1f} h per row\n", a.seeds, a.hours);
  fmt::print("{:<50} {:>10} {:>12} {:>14} {:>14} {:>7}\n", "thresholds", "false/quiet",
             "false/load x4", "mean delay s", "worst delay s", "missed");
  json out = json::array();
  Progress progress("ablation", std::size(variants) * a.seeds);
  std::size_t done = 0;
  for (const auto& v : variants) {
    cs::TicSyncPlusOptions opt;
    opt.table81_thresholds = v.table81;
    opt.detection_confidence = v.confidence;
    opt.window_delay_scaling = v.scaling;
    cs::TicSyncPlus t(opt);
    std::size_t quiet = 0, loaded = 0, missed = 0;
    std::vector<double> delays;
    for (std::size_t k = 0; k < a.seeds; ++k) {
      const std::uint64_t seed = a.seed + k;
      const cs::EvaluationOptions eval{60, false};
      quiet += cs::run_scenario(cs::lan_scenario(seed, seconds), t, eval).false_alarms;
      auto load = cs::lan_scenario(seed, seconds);
      load.link.load_changes.push_back({seconds / 2, 4.0});
      loaded += cs::run_scenario(load, t, eval).false_alarms;
      for (double dk : {50e-6, -20e-6}) {
        auto sc = cs::lan_scenario(seed, 200);
        sc.clock.skew_changes = {{100, dk}};
        const auto r = cs::run_scenario(sc, t, eval);
        if (r.upsets[0].detected_after_s) {
          delays.push_back(*r.upsets[0].detected_after_s);
        } else {
          ++missed;
        }
      }
      progress.update(++done);
    }
    double mean = 0, worst = 0;
    for (double d : delays) mean += d, worst = std::max(worst, d);
    if (!delays.empty()) mean /= static_cast<double>(delays.size());
    fmt::print("{:<50} {:>10} {:>12} {:>14.1f} {:>14.1f} {:>7}\n", v.name, quiet, loaded, mean,
               worst, missed);
    out.push_back({{"thresholds", v.name},
                   {"false_alarms_quiet", quiet},
                   {"false_alarms_load_x4", loaded},
                   {"skew_change_mean_delay_s", mean},
                   {"skew_change_worst_delay_s", worst},
                   {"missed", missed}});
  }
  progress.finish();
  if (!a.json_path.empty()) {
    common::write_file_atomically(
        a.json_path,
        json{{"ablation", out}, {"seeds", a.seeds}, {"hours", a.hours}}.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json_path);
  }
}

void run_scenarios(const ScenariosArgs& a) {
  if (a.ablation) {
    if (a.seeds == 0 || !(a.hours > 0)) throw Error("--seeds and --hours must be > 0");
    run_ablation(a);
    return;
  }
  const auto names = parse_estimators(a.estimators);
  if (a.seeds == 0) throw Error("--seeds must be at least 1");
  json out = json::array();
  fmt::print("{:<24} {:<14} {:>8} {:>10} {:>10} {:>10} {:>9}  {}\n", "scenario", "estimator",
             "false", "mean_us", "p95_us", "max_us", "coverage", "detection delays (s)");
  const auto scenarios = cs::standard_scenarios();
  Progress progress("scenarios", scenarios.size() * a.seeds * names.size());
  std::size_t done = 0;
  for (const auto& sc : scenarios) {
    for (const auto& name : names) {
      auto est = cs::make_scenario_estimator(name, sc);
      std::vector<double> delays;
      std::size_t missed = 0, false_alarms = 0;
      double mean = 0, p95 = 0, max = 0, cov = 0;
      std::size_t bounded_runs = 0;
      for (std::size_t k = 0; k < a.seeds; ++k) {
        auto opt = sc.options;
        opt.seed = a.seed + k;
        const auto r = cs::run_scenario(opt, *est);
        false_alarms += r.false_alarms;
        for (const auto& u : r.upsets) {
          if (u.detected_after_s) {
            delays.push_back(*u.detected_after_s);
          } else {
            ++missed;
          }
        }
        const auto s = cs::summarize(r.trace, sc.warmup_s, 1e300);
        mean += s.mean_abs_ns / 1e3;
        p95 += s.p95_abs_ns / 1e3;
        max = std::max(max, s.max_abs_ns / 1e3);
        if (s.bounded) {
          cov += s.coverage;
          ++bounded_runs;
        }
        progress.update(++done);
      }
      mean /= static_cast<double>(a.seeds);
      p95 /= static_cast<double>(a.seeds);
      std::string d;
      const bool detects = name == "ticsync+";
      const auto& clock = sc.options.clock;
      const bool has_upsets =
          !clock.steps.empty() || !clock.skew_changes.empty() || !clock.drifts.empty();
      if (detects && has_upsets) {
        std::sort(delays.begin(), delays.end());
        if (!delays.empty()) {
          double sum = 0;
          for (double x : delays) sum += x;
          d = fmt::format("median {:.2f} mean {:.2f} max {:.2f}", delays[delays.size() / 2],
                          sum / static_cast<double>(delays.size()), delays.back());
        }
        if (missed) d += fmt::format(" missed {}", missed);
      }
      const double coverage = bounded_runs ? cov / static_cast<double>(bounded_runs) : NAN;
      fmt::print("{:<24} {:<14} {:>8} {:>10.1f} {:>10.1f} {:>10.1f} {:>9.3f}  {}\n", sc.name, name,
                 detects ? std::to_string(false_alarms) : std::string("-"), mean, p95, max,
                 coverage, d);
      json row = {{"scenario", sc.name},       {"description", sc.description},
                  {"estimator", name},         {"seeds", a.seeds},
                  {"mean_abs_error_us", mean}, {"p95_abs_error_us", p95},
                  {"max_abs_error_us", max},   {"bound_coverage", number_or_null(coverage)}};
      if (detects) {
        row["false_alarms"] = false_alarms;
        row["detection_delays_s"] = delays;
        row["missed"] = missed;
      }
      out.push_back(row);
    }
  }
  progress.finish();
  if (!a.json_path.empty()) {
    common::write_file_atomically(a.json_path, json{{"results", out}}.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json_path);
  }
}

}  // namespace

void add_sync_commands(CLI::App& app) {
  auto* sync =
      app.add_subcommand("sync", "Clock synchronisation: TICSync / TICSync+ (thesis ch. 6-8)");
  sync->require_subcommand(1);

  {
    auto a = std::make_shared<SimulateArgs>();
    auto* c = sync->add_subcommand(
        "simulate", "Monte Carlo of sec. 7.6: mean skew and offset errors against the predictions");
    c->add_option("--runs", a->runs, "independent runs")->capture_default_str();
    c->add_option("--seconds", a->seconds, "length of each run, s")->capture_default_str();
    c->add_option("--rate", a->rate, "exchanges per second, Hz")->capture_default_str();
    c->add_option("--delay", a->delay, "one-way excess delay model weibull:k=K,lambda=L (s)")
        ->capture_default_str();
    c->add_option("--min-delay", a->min_delay, "minimum one-way delay delta, s")
        ->capture_default_str();
    c->add_option("--seed", a->seed, "random seed")->capture_default_str();
    c->add_option("--estimators", a->estimators, "comma list of: " + cs::estimator_name_list())
        ->capture_default_str();
    c->add_option("--json", a->json_path, "write the error curves as JSON");
    c->add_option("--threads", a->threads, "worker threads (0 = all cores)")->capture_default_str();
    c->add_option("--max-skew-ppm", a->max_skew_ppm, "skews drawn from +-this, PPM")
        ->capture_default_str();
    c->add_option("--max-offset-ms", a->max_offset_ms, "offsets drawn from +-this, ms")
        ->capture_default_str();
    c->footer(
        "Example:\n  chronoscan sync simulate --runs 3000 --seconds 60 --rate 10 \\\n"
        "    --delay weibull:k=0.4,lambda=1.35e-3 --min-delay 0.005 --seed 1 \\\n"
        "    --estimators moon,maxsep --json fig7_17.json");
    c->callback([a] { run_simulate(*a); });
  }
  {
    auto a = std::make_shared<ReplayArgs>();
    auto* c = sync->add_subcommand(
        "replay", "Run an estimator over a recorded exchange log, causally, one row per exchange");
    c->add_option("input", a->input,
                  "CSV with client_send,server_recv,server_send,client_recv (s); - for stdin")
        ->required();
    c->add_option("--estimator", a->estimator, "one of: " + cs::estimator_name_list())
        ->capture_default_str();
    c->add_option("--out,-o", a->out, "output CSV: client_recv,server_time,error_bound,event")
        ->required();
    c->add_flag("--json", a->json_summary, "print the summary as JSON");
    c->footer(
        "Example:\n  chronoscan sync replay exchanges.csv --estimator ticsync+ --out "
        "estimates.csv\n"
        "server_time is the estimated server reading when the client read client_recv, from\n"
        "rows up to that one only; error_bound is a 95 % bound in seconds (empty until known).");
    c->callback([a] { run_replay(*a); });
  }
  {
    auto a = std::make_shared<BoundsArgs>();
    auto* c = sync->add_subcommand(
        "bounds", "Error model of sec. 7.5: minimum detectable skew per window (Table 8.1)");
    c->add_option("--weibull-k", a->k, "Weibull shape k")->capture_default_str();
    c->add_option("--weibull-lambda", a->lambda, "Weibull scale lambda, s")->capture_default_str();
    c->add_option("--rate", a->rate, "exchanges per second, Hz")->capture_default_str();
    c->add_option("--confidence", a->confidence, "confidence in (0, 1)")->capture_default_str();
    c->add_option("--windows", a->windows, "window lengths, s")->capture_default_str();
    c->add_option("--json", a->json_path, "write the table as JSON");
    c->add_option("--target-skew-ppb", a->target_skew_ppb,
                  "also print the samples MaxSep and Moon need for this skew error (7.60, 7.61)");
    c->footer(
        "Example (Table 8.1):\n  chronoscan sync bounds --weibull-k 2.52 --weibull-lambda 0.00035 "
        "--rate 5 \\\n    --confidence 0.95 --windows 4,8,16,32,64,128,256,512,1024,2048");
    c->callback([a] { run_bounds(*a); });
  }
  {
    auto a = std::make_shared<ScenariosArgs>();
    auto* c = sync->add_subcommand(
        "scenarios", "Upset scenarios of sec. 8.2 (Figures 8.2-8.7): detection delays and errors");
    c->add_option("--seeds", a->seeds, "runs per scenario")->capture_default_str();
    c->add_option("--seed", a->seed, "first seed")->capture_default_str();
    c->add_option("--estimators", a->estimators, "comma list of: " + cs::estimator_name_list())
        ->capture_default_str();
    c->add_option("--json", a->json_path, "write the results as JSON");
    c->add_flag("--ablation", a->ablation,
                "instead: TICSync+'s threshold rules side by side (false alarms, delays)");
    c->add_option("--hours", a->hours, "with --ablation: length of the quiet runs, h")
        ->capture_default_str();
    c->footer(
        "Examples:\n  chronoscan sync scenarios --seeds 10 --json scenarios.json\n"
        "  chronoscan sync scenarios --ablation --seeds 10 --hours 1");
    c->callback([a] { run_scenarios(*a); });
  }
}

}  // namespace chronoscan::cli
