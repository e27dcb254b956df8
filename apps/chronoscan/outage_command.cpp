// `chronoscan sync outage`: the server-outage measurement (issue 13) as a thin wrapper
// around chronoscan::net::run_outage_experiment.
#include "outage_command.hpp"

#include <fmt/core.h>

#include <memory>
#include <nlohmann/json.hpp>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/outage_experiment.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cn = chronoscan::net;
using nlohmann::json;

namespace {

struct OutageArgs {
  cn::OutageExperimentOptions o;
  std::string json_path;
};

void run_outage(const OutageArgs& a) {
  if (auto m = a.o.validate(); !m.empty()) throw Error(m);
  fmt::print(
      "outage: server up {:.0f} s, gone {:.0f} s (local clock frequency {:+g} PPM at its start), "
      "back {:.0f} s; client {:g} Hz, application samples {:g} Hz\n",
      a.o.before_s, a.o.outage_s, a.o.skew_change_ppm, a.o.after_s, a.o.rate_hz, a.o.sample_hz);
  std::fflush(stdout);
  const cn::OutageExperimentResult r = cn::run_outage_experiment(a.o);
  if (!r.mapping_error.empty()) fmt::print("application could not attach: {}\n", r.mapping_error);
  fmt::print("{:<7} {:>8} {:>8} {:>9} {:>9} {:>13} {:>13} {:>10} {:>10}\n", "phase", "samples",
             "valid", "covered", "holdover", "max|err| us", "max bound us", "exchanges",
             "ex.covered");
  json phases = json::array();
  for (const auto& p : r.phases) {
    fmt::print("{:<7} {:>8} {:>8} {:>8.1f}% {:>8.1f}% {:>13.1f} {:>13.1f} {:>10} {:>9.1f}%\n",
               cn::to_string(p.phase), p.samples, p.valid, 100 * p.covered_fraction,
               100 * p.holdover_fraction, p.max_abs_error_ns / 1e3, p.max_bound_ns / 1e3,
               p.exchanges, 100 * p.exchanges_covered_fraction);
    phases.push_back({{"phase", cn::to_string(p.phase)},
                      {"samples", p.samples},
                      {"valid", p.valid},
                      {"covered_fraction", p.covered_fraction},
                      {"holdover_fraction", p.holdover_fraction},
                      {"max_abs_error_ns", p.max_abs_error_ns},
                      {"max_bound_ns", p.max_bound_ns},
                      {"exchanges", p.exchanges},
                      {"exchanges_covered_fraction", p.exchanges_covered_fraction}});
  }
  const auto& s = r.client;
  fmt::print("client: {} sent, {} answered, {} lost, {} send failures, {} upsets, {} outages\n",
             s.sent, s.answered, s.lost, s.send_failures, s.upsets, s.outages);
  if (!a.json_path.empty()) {
    json samples = json::array();
    for (const auto& x : r.samples) {
      samples.push_back({x.t_s, cn::to_string(x.phase), std::string(sync::to_string(x.status)),
                         x.valid ? json(x.error_ns) : json(nullptr),
                         x.valid ? json(x.bound_ns) : json(nullptr)});
    }
    const json out = {{"options",
                       {{"before_s", a.o.before_s},
                        {"outage_s", a.o.outage_s},
                        {"after_s", a.o.after_s},
                        {"skew_change_ppm", a.o.skew_change_ppm},
                        {"skew_ppm", a.o.skew_ppm},
                        {"rate_hz", a.o.rate_hz},
                        {"holdover_wander_ppm", a.o.holdover_wander_ppm}}},
                      {"phases", phases},
                      {"client",
                       {{"sent", s.sent},
                        {"answered", s.answered},
                        {"lost", s.lost},
                        {"upsets", s.upsets},
                        {"outages", s.outages}}},
                      {"samples_columns", {"t_s", "phase", "status", "error_ns", "bound_ns"}},
                      {"samples", samples}};
    common::write_file_atomically(a.json_path, out.dump(1) + "\n");
  }
}

}  // namespace

void add_outage_command(CLI::App& sync) {
  auto a = std::make_shared<OutageArgs>();
  auto* c = sync.add_subcommand(
      "outage", "Measure holdover: server outage with a frequency change, bound coverage");
  c->add_option("--before", a->o.before_s, "seconds with the server up first")
      ->capture_default_str();
  c->add_option("--outage", a->o.outage_s, "seconds without a server")->capture_default_str();
  c->add_option("--after", a->o.after_s, "seconds with the server back")->capture_default_str();
  c->add_option("--skew-change-ppm", a->o.skew_change_ppm,
                "frequency change of the local clock at the outage start, PPM")
      ->capture_default_str();
  c->add_option("--skew-ppm", a->o.skew_ppm, "initial skew of the emulated local clock, PPM")
      ->capture_default_str();
  c->add_option("--rate", a->o.rate_hz, "client polling rate, Hz")->capture_default_str();
  c->add_option("--holdover-wander-ppm", a->o.holdover_wander_ppm,
                "the client's frequency-wander allowance, PPM")
      ->capture_default_str();
  c->add_option("--json", a->json_path, "write the figures and every sample here");
  c->footer(
      "Example:\n  chronoscan sync outage --before 30 --outage 25 --after 30 --skew-change-ppm 2 "
      "--json outage.json\nServer, client daemon and application run in this process on "
      "loopback (no root needed).");
  c->callback([a] { run_outage(*a); });
}

}  // namespace chronoscan::cli
