// `chronoscan sync ...`: Monte Carlo (simulate), replay of exchange logs, the error
// model's tables (bounds) and the upset scenarios (scenarios). The experiments are in the
// sync library (monte_carlo.hpp, scenario_study.hpp), their reports in experiments.
#include "sync_commands.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/parallel.hpp"
#include "chronoscan/experiments/sync_reports.hpp"
#include "chronoscan/sync/error_model.hpp"
#include "chronoscan/sync/estimators.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/monte_carlo.hpp"
#include "chronoscan/sync/scenario_study.hpp"
#include "chronoscan/sync/skew_bounds.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cs = chronoscan::sync;
using nlohmann::json;

namespace {

// --estimators a,b,c into a library Options' list (shown with its default).
void add_estimators_option(CLI::App* c, std::vector<std::string>& names) {
  c->add_option_function<std::string>(
       "--estimators", [&names](const std::string& s) { names = split_list(s, "--estimators"); },
       "comma list of: " + cs::estimator_name_list())
      ->default_str(fmt::format("{}", fmt::join(names, ",")));
}

// ---- simulate ---------------------------------------------------------------------

struct SimulateCli {
  cs::MonteCarloOptions mc;
  std::string json_path;
  unsigned threads = 0;  ///< 0 = all cores
};

void run_simulate(const SimulateCli& a) {
  const cs::ParallelFor pool = [&a](std::size_t n, const std::function<void(std::size_t)>& body) {
    common::parallel_for(
        n,
        [&body](std::size_t b, std::size_t e) {
          for (; b < e; ++b) body(b);
        },
        a.threads, 1);
  };
  StderrLog log;
  const auto result = cs::run_monte_carlo(a.mc, pool, [&log](std::size_t done, std::size_t all) {
    log.progress("simulate", done, all);
  });
  const auto report = experiments::monte_carlo_report(a.mc, result);
  if (!a.json_path.empty()) {
    common::write_file_atomically(a.json_path, report.summary.dump() + "\n");
  }
  fmt::print("{}", report.text);
  if (!a.json_path.empty()) fmt::print("wrote {}\n", a.json_path);
}

void add_simulate(CLI::App* sync) {
  auto a = std::make_shared<SimulateCli>();
  cs::MonteCarloOptions& o = a->mc;
  auto* c = sync->add_subcommand(
      "simulate", "Monte Carlo of sec. 7.6: mean skew and offset errors against the predictions");
  c->add_option("--runs", o.runs, "independent runs")->capture_default_str();
  c->add_option("--seconds", o.seconds, "length of each run, s")->capture_default_str();
  c->add_option("--rate", o.rate_hz, "exchanges per second, Hz")->capture_default_str();
  c->add_option_function<std::string>(
       "--delay", [a](const std::string& s) { a->mc.delay = parse_weibull_spec(s); },
       "one-way excess delay model weibull:k=K,lambda=L (s)")
      ->default_str(fmt::format("weibull:k={},lambda={}", o.delay.shape, o.delay.scale));
  c->add_option("--min-delay", o.min_delay_s, "minimum one-way delay delta, s")
      ->capture_default_str();
  c->add_option("--seed", o.seed, "random seed")->capture_default_str();
  add_estimators_option(c, o.estimators);
  c->add_option("--json", a->json_path, "write the error curves as JSON");
  c->add_option("--threads", a->threads, "worker threads (0 = all cores)")->capture_default_str();
  c->add_option("--max-skew-ppm", o.max_skew_ppm, "skews drawn from +-this, PPM")
      ->capture_default_str();
  c->add_option("--max-offset-ms", o.max_offset_ms, "offsets drawn from +-this, ms")
      ->capture_default_str();
  c->footer(
      "Example:\n  chronoscan sync simulate --runs 3000 --seconds 60 --rate 10 \\\n"
      "    --delay weibull:k=0.4,lambda=1.35e-3 --min-delay 0.005 --seed 1 \\\n"
      "    --estimators moon,maxsep --json fig7_17.json");
  c->callback([a] { run_simulate(*a); });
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

struct BoundsCli {
  cs::SkewBoundsOptions options;
  std::string json_path;
};

void run_bounds(const BoundsCli& a) {
  const auto report = experiments::skew_bounds_report(a.options, cs::skew_bounds_table(a.options));
  fmt::print("{}", report.text);
  if (!a.json_path.empty()) {
    common::write_file_atomically(a.json_path, report.summary.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json_path);
  }
}

// ---- scenarios --------------------------------------------------------------------

struct ScenariosCli {
  cs::ScenarioStudyOptions study;
  std::string json_path;
  bool ablation = false;
};

void run_scenarios(const ScenariosCli& a) {
  StderrLog log;
  const char* what = a.ablation ? "ablation" : "scenarios";
  const auto progress = [&](std::size_t done, std::size_t all) { log.progress(what, done, all); };
  const auto report =
      a.ablation
          ? experiments::ablation_report(a.study, cs::run_threshold_ablation(a.study, progress))
          : experiments::scenario_study_report(cs::run_scenario_study(a.study, progress));
  fmt::print("{}", report.text);
  if (!a.json_path.empty()) {
    common::write_file_atomically(a.json_path, report.summary.dump(2) + "\n");
    fmt::print("wrote {}\n", a.json_path);
  }
}

}  // namespace

void add_sync_commands(CLI::App& app) {
  auto* sync =
      app.add_subcommand("sync", "Clock synchronisation: TICSync / TICSync+ (thesis ch. 6-8)");
  sync->require_subcommand(1);

  add_simulate(sync);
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
    auto a = std::make_shared<BoundsCli>();
    auto* c = sync->add_subcommand(
        "bounds", "Error model of sec. 7.5: minimum detectable skew per window (Table 8.1)");
    c->add_option("--weibull-k", a->options.delay.shape, "Weibull shape k");
    c->add_option("--weibull-lambda", a->options.delay.scale, "Weibull scale lambda, s");
    c->add_option("--rate", a->options.rate_hz, "exchanges per second, Hz");
    c->add_option("--confidence", a->options.confidence, "confidence in (0, 1)");
    c->add_option("--windows", a->options.windows_s, "window lengths, s")->delimiter(',');
    c->add_option("--json", a->json_path, "write the table as JSON");
    c->add_option("--target-skew-ppb", a->options.target_skew_ppb,
                  "also print the samples MaxSep and Moon need for this skew error (7.60, 7.61)");
    c->footer(
        "Example (Table 8.1):\n  chronoscan sync bounds --weibull-k 2.52 --weibull-lambda 0.00035 "
        "--rate 5 \\\n    --confidence 0.95 --windows 4,8,16,32,64,128,256,512,1024,2048");
    c->callback([a] { run_bounds(*a); });
  }
  {
    auto a = std::make_shared<ScenariosCli>();
    auto* c = sync->add_subcommand(
        "scenarios", "Upset scenarios of sec. 8.2 (Figures 8.2-8.7): detection delays and errors");
    c->add_option("--seeds", a->study.seeds, "runs per scenario")->capture_default_str();
    c->add_option("--seed", a->study.seed, "first seed")->capture_default_str();
    add_estimators_option(c, a->study.estimators);
    c->add_option("--json", a->json_path, "write the results as JSON");
    c->add_flag("--ablation", a->ablation,
                "instead: TICSync+'s threshold rules side by side (false alarms, delays)");
    c->add_option("--hours", a->study.hours, "with --ablation: length of the quiet runs, h")
        ->capture_default_str();
    c->footer(
        "Examples:\n  chronoscan sync scenarios --seeds 10 --json scenarios.json\n"
        "  chronoscan sync scenarios --ablation --seeds 10 --hours 1");
    c->callback([a] { run_scenarios(*a); });
  }
}

}  // namespace chronoscan::cli
