// The reports of the live experiment (live_report.hpp).
#include "chronoscan/net/live_report.hpp"

#include <fmt/core.h>

#include <nlohmann/json.hpp>

namespace chronoscan::net {

using nlohmann::json;

std::string live_json(const LiveResult& r) {
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json out = {{"clients", json::array()}};
  for (const auto& c : r.clients) {
    json det = json::array();
    for (const auto& d : c.detections) {
      det.push_back({{"upset", d.what}, {"at_s", d.at_s}, {"detected_after_s", opt(d.delay_s)}});
    }
    out["clients"].push_back({{"name", c.name},
                              {"abs_error_ns_at_5s", opt(c.abs_error_at_5s)},
                              {"abs_error_ns_at_10s", opt(c.abs_error_at_10s)},
                              {"abs_error_ns_at_60s", opt(c.abs_error_at_60s)},
                              {"max_abs_error_ns_after_5s", c.max_abs_error_after_5s},
                              {"max_abs_error_ns_after_60s", c.max_abs_error_after_60s},
                              {"bound_coverage_after_10s", c.coverage_after_10s},
                              {"max_abs_error_ns_settled", c.max_abs_error_settled},
                              {"bound_coverage_settled", c.coverage_settled},
                              {"rows", c.rows.size()},
                              {"detections", det}});
  }
  out["chrony"] = {{"ran", r.chrony.ran},
                   {"note", r.chrony.note},
                   {"abs_error_ns_at_5s", opt(r.chrony.abs_error_at_5s)},
                   {"abs_error_ns_at_10s", opt(r.chrony.abs_error_at_10s)},
                   {"abs_error_ns_at_60s", opt(r.chrony.abs_error_at_60s)},
                   {"updates", r.chrony.offsets.size()}};
  return out.dump(2) + "\n";
}

std::string live_table(const LiveResult& r) {
  std::string out;
  auto us = [](const std::optional<double>& v) {
    return v ? fmt::format("{:.1f}", *v / 1e3) : std::string("-");
  };
  out += fmt::format("{:<12} {:>11} {:>11} {:>11} {:>14} {:>14} {:>10} {:>13} {:>12}\n", "client",
                     "|err|@5s us", "|err|@10s", "|err|@60s", "max after 5s", "max after 60s",
                     "coverage", "max settled*", "cov settled*");
  for (const auto& c : r.clients) {
    out += fmt::format(
        "{:<12} {:>11} {:>11} {:>11} {:>14.1f} {:>14.1f} {:>10.3f} {:>13.1f} {:>12.3f}\n", c.name,
        us(c.abs_error_at_5s), us(c.abs_error_at_10s), us(c.abs_error_at_60s),
        c.max_abs_error_after_5s / 1e3, c.max_abs_error_after_60s / 1e3, c.coverage_after_10s,
        c.max_abs_error_settled / 1e3, c.coverage_settled);
    for (const auto& d : c.detections) {
      out += fmt::format("    {} at {:.0f} s: {}\n", d.what, d.at_s,
                         d.delay_s ? fmt::format("detected after {:.2f} s", *d.delay_s)
                                   : std::string("not detected"));
    }
  }
  out += fmt::format("* leaving out each upset until 1 s after its detection\n");
  if (r.chrony.ran) {
    out += fmt::format("{:<12} {:>11} {:>11} {:>11}   ({} tracking updates; 1 s log resolution)\n",
                       "chronyd -x", us(r.chrony.abs_error_at_5s), us(r.chrony.abs_error_at_10s),
                       us(r.chrony.abs_error_at_60s), r.chrony.offsets.size());
  } else if (!r.chrony.note.empty()) {
    out += fmt::format("chrony comparison skipped: {}\n", r.chrony.note);
  }
  return out;
}

}  // namespace chronoscan::net
