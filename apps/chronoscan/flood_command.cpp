// `chronoscan sync flood`: a flood of valid requests from one source against an in-process
// server, and a good client beside it (chronoscan::net::run_flood_experiment).
#include "flood_command.hpp"

#include <fmt/core.h>

#include <atomic>
#include <memory>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/flood_experiment.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;

namespace {

struct FloodArgs {
  double duration = 10;
  double flood_rate = 100000;
  double good_rate = 10;
  std::string flood_source = "127.0.0.2";
  std::string good_source = "127.0.0.1";
  std::size_t batch = 64;
  bool no_ratelimit = false;
  std::string ratelimit = "on";
  std::string json_path;
};

void run_flood(const FloodArgs& a) {
  cn::FloodExperimentOptions o;
  o.duration_s = a.duration;
  o.flood_rate_hz = a.flood_rate;
  o.good_rate_hz = a.good_rate;
  o.flood_source = a.flood_source;
  o.good_source = a.good_source;
  o.batch = a.batch;
  std::string error;
  const auto limit =
      cn::parse_rate_limit(a.no_ratelimit ? "off" : a.ratelimit, o.server.rate_limit, &error);
  if (!limit) throw Error("--" + error);
  o.server.rate_limit = *limit;
  if (auto m = o.validate(); !m.empty()) throw Error(m);
  install_stop_handlers();
  const auto r = cn::run_flood_experiment(o, &stop_requested());
  fmt::print(
      "flood from {} for {} s: {} sent ({:.0f} req/s achieved of {:.0f} asked), {} send "
      "failures; rate limit {}\n"
      "server: {} received, {} answered, {} rate-limited, {} leaked, {} send failures; "
      "turnaround p99 {:.1f} us; server thread CPU {:.2f} s, flooder's {:.2f} s\n"
      "good client {} at {} Hz: {} of {} answered ({:.2f} %), RTT p50 {:.3f} ms, p99 {:.3f} ms, "
      "max {:.3f} ms\n",
      a.flood_source, a.duration, r.flood_sent, r.flood_rate_hz, a.flood_rate,
      r.flood_send_failures, r.rate_limit, r.server.received, r.server.answered_native,
      r.server.dropped_rate_limited, r.server.leaked, r.server.send_failures,
      r.server.turnaround_p99_ns / 1e3, r.server_cpu_s, r.flood_cpu_s, a.good_source, a.good_rate,
      r.good_answered, r.good_sent, 100 * r.good_answered_fraction, r.good_rtt_p50_ns / 1e6,
      r.good_rtt_p99_ns / 1e6, r.good_rtt_max_ns / 1e6);
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, r.json() + "\n");
}

}  // namespace

void add_flood_command(CLI::App& sync) {
  auto a = std::make_shared<FloodArgs>();
  auto* c = sync.add_subcommand(
      "flood", "Measure a good client's service while one source floods an in-process server");
  c->add_option("--duration", a->duration, "seconds of flood")->capture_default_str();
  c->add_option("--flood-rate", a->flood_rate, "flood requests per second (0 = none)")
      ->capture_default_str();
  c->add_option("--good-rate", a->good_rate, "the good client's requests per second")
      ->capture_default_str();
  c->add_option("--flood-source", a->flood_source, "address the flood is sent from")
      ->capture_default_str();
  c->add_option("--good-source", a->good_source, "address the good client sends from")
      ->capture_default_str();
  c->add_option("--batch", a->batch, "flood requests per sendmmsg call")->capture_default_str();
  c->add_option("--ratelimit", a->ratelimit,
                "the server's limit, as for sync serve: 'on', 'off' or interval=S,burst=N,leak=L")
      ->capture_default_str();
  c->add_flag("--no-ratelimit", a->no_ratelimit, "serve without rate limiting (the baseline)");
  c->add_option("--json", a->json_path, "write the result as JSON");
  c->footer(
      "Examples:\n  chronoscan sync flood --json flood.json\n"
      "  chronoscan sync flood --no-ratelimit --duration 10 --flood-rate 100000\n"
      "The server, the flooder and the good client run in this process on loopback.");
  c->callback([a] { run_flood(*a); });
}

}  // namespace chronoscan::cli
