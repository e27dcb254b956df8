// `chronoscan sync outage`: the server-outage measurement (issue 13) as a thin wrapper
// around chronoscan::net::run_outage_experiment.
#include "outage_command.hpp"

#include <fmt/core.h>

#include <cstdio>
#include <memory>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/outage_experiment.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;

void add_outage_command(CLI::App& sync) {
  auto o = std::make_shared<cn::OutageExperimentOptions>();
  auto json_path = std::make_shared<std::string>();
  auto* c = sync.add_subcommand(
      "outage", "Measure holdover: server outage with a frequency change, bound coverage");
  c->add_option("--before", o->before_s, "seconds with the server up first")->capture_default_str();
  c->add_option("--outage", o->outage_s, "seconds without a server")->capture_default_str();
  c->add_option("--after", o->after_s, "seconds with the server back")->capture_default_str();
  c->add_option("--skew-change-ppm", o->skew_change_ppm,
                "frequency change of the local clock at the outage start, PPM")
      ->capture_default_str();
  c->add_option("--skew-ppm", o->skew_ppm, "initial skew of the emulated local clock, PPM")
      ->capture_default_str();
  c->add_option("--rate", o->rate_hz, "client polling rate, Hz")->capture_default_str();
  c->add_option("--holdover-wander-ppm", o->holdover_wander_ppm,
                "the client's frequency-wander allowance, PPM")
      ->capture_default_str();
  c->add_option("--json", *json_path, "write the figures and every sample here");
  c->footer(
      "Example:\n  chronoscan sync outage --before 30 --outage 25 --after 30 --skew-change-ppm 2 "
      "--json outage.json\nServer, client daemon and application run in this process on "
      "loopback (no root needed).");
  c->callback([o, json_path] {
    if (auto m = o->validate(); !m.empty()) throw Error(m);
    fmt::print("{}", cn::outage_plan(*o));
    std::fflush(stdout);
    const cn::OutageExperimentResult r = cn::run_outage_experiment(*o);
    fmt::print("{}", cn::outage_report(r));
    if (!json_path->empty()) common::write_file_atomically(*json_path, cn::outage_json(*o, r));
  });
}

}  // namespace chronoscan::cli
