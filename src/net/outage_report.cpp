// The text and JSON reports of the outage measurement (outage_experiment.hpp).
#include <fmt/core.h>

#include <nlohmann/json.hpp>

#include "chronoscan/net/outage_experiment.hpp"

namespace chronoscan::net {

using nlohmann::json;

namespace {

json phase_json(const OutagePhaseResult& p) {
  return {{"phase", to_string(p.phase)},
          {"samples", p.samples},
          {"valid", p.valid},
          {"covered_fraction", p.covered_fraction},
          {"holdover_fraction", p.holdover_fraction},
          {"max_abs_error_ns", p.max_abs_error_ns},
          {"max_bound_ns", p.max_bound_ns},
          {"exchanges", p.exchanges},
          {"exchanges_covered_fraction", p.exchanges_covered_fraction}};
}

}  // namespace

std::string outage_plan(const OutageExperimentOptions& o) {
  return fmt::format(
      "outage: server up {:.0f} s, gone {:.0f} s (local clock frequency {:+g} PPM at its start), "
      "back {:.0f} s; client {:g} Hz, application samples {:g} Hz\n",
      o.before_s, o.outage_s, o.skew_change_ppm, o.after_s, o.rate_hz, o.sample_hz);
}

std::string outage_report(const OutageExperimentResult& r) {
  std::string out;
  if (!r.mapping_error.empty())
    out += fmt::format("application could not attach: {}\n", r.mapping_error);
  out += fmt::format("{:<7} {:>8} {:>8} {:>9} {:>9} {:>13} {:>13} {:>10} {:>10}\n", "phase",
                     "samples", "valid", "covered", "holdover", "max|err| us", "max bound us",
                     "exchanges", "ex.covered");
  for (const auto& p : r.phases) {
    out +=
        fmt::format("{:<7} {:>8} {:>8} {:>8.1f}% {:>8.1f}% {:>13.1f} {:>13.1f} {:>10} {:>9.1f}%\n",
                    to_string(p.phase), p.samples, p.valid, 100 * p.covered_fraction,
                    100 * p.holdover_fraction, p.max_abs_error_ns / 1e3, p.max_bound_ns / 1e3,
                    p.exchanges, 100 * p.exchanges_covered_fraction);
  }
  const auto& s = r.client;
  out += fmt::format(
      "client: {} sent, {} answered, {} lost, {} send failures, {} upsets, {} outages\n", s.sent,
      s.answered, s.lost, s.send_failures, s.upsets, s.outages);
  return out;
}

std::string outage_json(const OutageExperimentOptions& o, const OutageExperimentResult& r) {
  json phases = json::array();
  for (const auto& p : r.phases) phases.push_back(phase_json(p));
  json samples = json::array();
  for (const auto& x : r.samples) {
    samples.push_back({x.t_s, to_string(x.phase), std::string(sync::to_string(x.status)),
                       x.valid ? json(x.error_ns) : json(nullptr),
                       x.valid ? json(x.bound_ns) : json(nullptr)});
  }
  const auto& s = r.client;
  const json out = {{"options",
                     {{"before_s", o.before_s},
                      {"outage_s", o.outage_s},
                      {"after_s", o.after_s},
                      {"skew_change_ppm", o.skew_change_ppm},
                      {"skew_ppm", o.skew_ppm},
                      {"rate_hz", o.rate_hz},
                      {"holdover_wander_ppm", o.holdover_wander_ppm}}},
                    {"phases", phases},
                    {"client",
                     {{"sent", s.sent},
                      {"answered", s.answered},
                      {"lost", s.lost},
                      {"upsets", s.upsets},
                      {"outages", s.outages}}},
                    {"samples_columns", {"t_s", "phase", "status", "error_ns", "bound_ns"}},
                    {"samples", samples}};
  return out.dump(1) + "\n";
}

}  // namespace chronoscan::net
