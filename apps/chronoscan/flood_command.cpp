// `chronoscan sync flood`: a flood of valid requests from one source against an in-process
// server, and a good client beside it (chronoscan::net::run_flood_experiment).
#include "flood_command.hpp"

#include <fmt/core.h>

#include <memory>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/flood_experiment.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;

namespace {

void set_rate_limit(cn::RateLimitOptions& limit, const std::string& text) {
  std::string error;
  const auto parsed = cn::parse_rate_limit(text, limit, &error);
  if (!parsed) throw Error("--" + error);
  limit = *parsed;
}

}  // namespace

void add_flood_command(CLI::App& sync) {
  auto o = std::make_shared<cn::FloodExperimentOptions>();
  auto json_path = std::make_shared<std::string>();
  auto* c = sync.add_subcommand(
      "flood", "Measure a good client's service while one source floods an in-process server");
  c->add_option("--duration", o->duration_s, "seconds of flood")->capture_default_str();
  c->add_option("--flood-rate", o->flood_rate_hz, "flood requests per second (0 = none)")
      ->capture_default_str();
  c->add_option("--good-rate", o->good_rate_hz, "the good client's requests per second")
      ->capture_default_str();
  c->add_option("--flood-source", o->flood_source, "address the flood is sent from")
      ->capture_default_str();
  c->add_option("--good-source", o->good_source, "address the good client sends from")
      ->capture_default_str();
  c->add_option("--batch", o->batch, "flood requests per sendmmsg call")->capture_default_str();
  // Callbacks run in this order, so --no-ratelimit wins over --ratelimit.
  c->add_option_function<std::string>(
       "--ratelimit", [o](const std::string& s) { set_rate_limit(o->server.rate_limit, s); },
       "the server's limit, as for sync serve: 'on', 'off' or interval=S,burst=N,leak=L")
      ->default_str("on");  // the name of RateLimitOptions{}
  c->add_flag_callback(
      "--no-ratelimit", [o] { set_rate_limit(o->server.rate_limit, "off"); },
      "serve without rate limiting (the baseline)");
  c->add_option("--json", *json_path, "write the result as JSON");
  c->footer(
      "Examples:\n  chronoscan sync flood --json flood.json\n"
      "  chronoscan sync flood --no-ratelimit --duration 10 --flood-rate 100000\n"
      "The server, the flooder and the good client run in this process on loopback.");
  c->callback([o, json_path] {
    if (auto m = o->validate(); !m.empty()) throw Error(m);
    install_stop_handlers();
    const auto r = cn::run_flood_experiment(*o, &stop_requested());
    fmt::print("{}", cn::flood_summary(*o, r));
    if (!json_path->empty()) common::write_file_atomically(*json_path, r.json() + "\n");
  });
}

}  // namespace chronoscan::cli
