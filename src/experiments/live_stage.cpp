#include "chronoscan/experiments/live_stage.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "chronoscan/net/live_experiment.hpp"
#include "chronoscan/plot/svg_plot.hpp"

namespace chronoscan::experiments {

using nlohmann::json;

namespace {

std::string us(const std::optional<double>& v) {
  return v ? fmt::format("{:.1f}", *v / 1e3) : std::string("-");
}

json us_or_null(const std::optional<double>& ns) { return ns ? json(*ns / 1e3) : json(nullptr); }

// The clients' table and detections, and chronyd's row; the JSON rows of the clients.
json client_table(const net::LiveResult& r, std::string& text) {
  text += fmt::format("{:<12} {:>12} {:>12} {:>16} {:>10}\n", "client", "|err|@5s us", "|err|@10s",
                      "max after 5 s", "coverage");
  json clients = json::array();
  for (const auto& c : r.clients) {
    text +=
        fmt::format("{:<12} {:>12} {:>12} {:>16.1f} {:>10.3f}\n", c.name, us(c.abs_error_at_5s),
                    us(c.abs_error_at_10s), c.max_abs_error_after_5s / 1e3, c.coverage_after_10s);
    for (const auto& d : c.detections) {
      text += fmt::format("    {}: {}\n", d.what,
                          d.delay_s ? fmt::format("detected after {:.2f} s", *d.delay_s)
                                    : std::string("not detected"));
    }
    clients.push_back({{"name", c.name},
                       {"abs_error_us_at_5s", us_or_null(c.abs_error_at_5s)},
                       {"abs_error_us_at_10s", us_or_null(c.abs_error_at_10s)},
                       {"max_abs_error_us_after_5s", c.max_abs_error_after_5s / 1e3},
                       {"bound_coverage_after_10s", c.coverage_after_10s}});
  }
  if (r.chrony.ran) {
    text += fmt::format(
        "{:<12} {:>12} {:>12}   (chronyd -x on the same path; its clock is the server's, so\n"
        "{:<12} {:>12} {:>12}    its tracking offset is its error)\n",
        "chronyd", us(r.chrony.abs_error_at_5s), us(r.chrony.abs_error_at_10s), "", "", "");
  } else {
    text += fmt::format("chrony comparison skipped: {}\n", r.chrony.note);
  }
  return clients;
}

plot::Figure error_figure(const net::LiveResult& r) {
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
  return f;
}

}  // namespace

std::string LiveStageOptions::validate() const {
  if (!(seconds > 0)) return "seconds must be > 0";
  if (executable.empty()) return "executable: the chronoscan executable is required";
  return "";
}

StageReport run_live_stage(const LiveStageOptions& a, common::StagedDirectory& dir,
                           common::LogSink* log) {
  if (auto m = a.validate(); !m.empty()) throw std::invalid_argument("LiveStageOptions." + m);
  StageReport rep;
  std::string& text = rep.text;
  text += "\n== Stage 2: the time service, live on loopback (thesis sec. 6.1, 6.5) ==\n";
  const std::string work = dir.path("live");
  std::filesystem::create_directories(work);
  net::LiveOptions o;
  o.executable = a.executable;
  o.work_dir = work;
  o.duration_s = a.seconds;
  o.seed = a.seed;
  o.clients = {net::LiveClientSpec{"robot-a", 100, 250, {}, {}},
               net::LiveClientSpec{"robot-b", -35, -80, {fmt::format("{}:8", a.seconds / 2)}, {}}};
  text += fmt::format(
      "server + impairment proxy (0.5 ms + Weibull(2.52, 350 us) each way, 10 % loss, 5 % "
      "duplicates,\n"
      "10 % reordered by 150 ms) + robot-a (100 PPM, +250 ms) + robot-b (-35 PPM, -80 ms, NTP step "
      "+8 ms at "
      "{:.0f} s){} for {:.0f} s\n",
      a.seconds / 2, o.chrony ? " + chronyd -x" : "", a.seconds);
  const net::LiveResult r = net::run_live_experiment(o, log);
  const json clients = client_table(r, text);
  common::write_file_atomically(dir.path("live_error.svg"), plot::render_svg(error_figure(r)));
  rep.summary = {{"seconds", a.seconds},
                 {"clients", clients},
                 {"chrony_ran", r.chrony.ran},
                 {"chrony_abs_error_us_at_5s", us_or_null(r.chrony.abs_error_at_5s)},
                 {"chrony_abs_error_us_at_10s", us_or_null(r.chrony.abs_error_at_10s)}};
  return rep;
}

}  // namespace chronoscan::experiments
