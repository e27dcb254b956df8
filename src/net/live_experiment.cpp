#include "chronoscan/net/live_experiment.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/time.hpp"

namespace chronoscan::net {

using common::ChildProcess;
using common::wait_for_text;

namespace cs = chronoscan::sync;

namespace {

int port_after(const std::optional<std::string>& rest, const std::string& what) {
  if (!rest) throw std::runtime_error(what + " did not report its port");
  return std::atoi(rest->c_str());
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<double> abs_at(const std::vector<LiveRow>& rows, double t) {
  std::optional<double> out;
  for (const auto& r : rows) {
    if (r.t_s > t) break;
    out = std::fabs(r.error_ns);
  }
  return out;
}

LiveClientResult score_client(const LiveClientSpec& spec, const std::string& csv_path) {
  LiveClientResult res;
  res.name = spec.name;
  std::ifstream in(csv_path);
  std::string line;
  std::getline(in, line);  // header
  std::optional<std::int64_t> first;
  while (std::getline(in, line)) {
    const auto f = cs::split_csv_line(line);
    if (f.size() < 7) continue;
    const auto local = cs::parse_seconds_ns(f[0]);
    const auto server = cs::parse_seconds_ns(f[1]);
    const auto truth = cs::parse_seconds_ns(f[6]);
    if (!local || !truth) continue;
    // Time is measured on the true clock: the emulated local clock itself jumps.
    if (!first) first = *truth;
    LiveRow r;
    r.t_s = 1e-9 * static_cast<double>(*truth - *first);
    r.event = std::string(f[5]);
    if (!server) continue;  // no estimate yet
    r.error_ns = static_cast<double>(*server - *truth);
    const auto bound = cs::parse_seconds_ns(f[2]);
    r.bound_ns = bound ? static_cast<double>(*bound) : INFINITY;
    res.rows.push_back(r);
  }
  res.abs_error_at_5s = abs_at(res.rows, 5);
  res.abs_error_at_10s = abs_at(res.rows, 10);
  res.abs_error_at_60s = abs_at(res.rows, 60);
  std::size_t covered = 0;
  for (const auto& r : res.rows) {
    if (r.t_s >= 5)
      res.max_abs_error_after_5s = std::max(res.max_abs_error_after_5s, std::fabs(r.error_ns));
    if (r.t_s >= 60)
      res.max_abs_error_after_60s = std::max(res.max_abs_error_after_60s, std::fabs(r.error_ns));
    if (r.t_s >= 10 && std::isfinite(r.bound_ns)) {
      ++res.bounded_after_10s;
      covered += std::fabs(r.error_ns) <= r.bound_ns;
    }
  }
  res.coverage_after_10s = res.bounded_after_10s ? static_cast<double>(covered) /
                                                       static_cast<double>(res.bounded_after_10s)
                                                 : 0;
  // Each upset is credited with the first detection after it and before the next one.
  std::vector<std::pair<double, std::string>> upsets;
  for (const auto& s : spec.steps)
    upsets.emplace_back(std::atof(s.c_str()), "step " + s + " (s:ms)");
  for (const auto& s : spec.skew_changes)
    upsets.emplace_back(std::atof(s.c_str()), "skew change " + s + " (s:ppm)");
  std::sort(upsets.begin(), upsets.end());
  for (std::size_t u = 0; u < upsets.size(); ++u) {
    const double at = upsets[u].first;
    const double until = u + 1 < upsets.size() ? upsets[u + 1].first : INFINITY;
    LiveClientResult::Detection d{upsets[u].second, at, std::nullopt};
    // The rows' time starts at the first reply, a round trip after the daemon's start
    // that the upset times count from: allow for it.
    for (const auto& r : res.rows) {
      if (r.t_s < at - 0.05 || r.t_s >= until - 0.05) continue;
      if (r.event == "reset" || r.event == "skew_change" || r.event == "small_reset") {
        d.delay_s = std::max(0.0, r.t_s - at);
        break;
      }
    }
    res.detections.push_back(d);
  }
  std::vector<std::pair<double, double>> unsettled;
  for (std::size_t u = 0; u < res.detections.size(); ++u) {
    const auto& d = res.detections[u];
    const double until = u + 1 < res.detections.size() ? res.detections[u + 1].at_s : INFINITY;
    unsettled.emplace_back(d.at_s - 0.05, d.delay_s ? d.at_s + *d.delay_s + 1.0 : until);
  }
  std::size_t settled_bounded = 0, settled_covered = 0;
  for (const auto& r : res.rows) {
    if (r.t_s < 5) continue;
    bool out = false;
    for (const auto& [a, b] : unsettled) out = out || (r.t_s >= a && r.t_s < b);
    if (out) continue;
    res.max_abs_error_settled = std::max(res.max_abs_error_settled, std::fabs(r.error_ns));
    if (r.t_s >= 10 && std::isfinite(r.bound_ns)) {
      ++settled_bounded;
      settled_covered += std::fabs(r.error_ns) <= r.bound_ns;
    }
  }
  res.coverage_settled =
      settled_bounded ? static_cast<double>(settled_covered) / static_cast<double>(settled_bounded)
                      : 0;
  return res;
}

// tracking.log rows: "YYYY-MM-DD HH:MM:SS IP St Freq Skew Offset ..." (UTC, 1 s).
ChronyResult score_chrony(const std::string& dir, std::time_t started) {
  ChronyResult c;
  c.ran = true;
  std::ifstream in(dir + "/tracking.log");
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() < 20 || !std::isdigit(static_cast<unsigned char>(line[0]))) continue;
    std::istringstream s(line);
    std::string date, time, ip;
    int stratum = 0;
    double freq = 0, skew = 0, offset = 0;
    if (!(s >> date >> time >> ip >> stratum >> freq >> skew >> offset)) continue;
    if (ip == "0.0.0.0") continue;
    std::tm tm{};
    if (std::sscanf((date + " " + time).c_str(), "%d-%d-%d %d:%d:%d", &tm.tm_year, &tm.tm_mon,
                    &tm.tm_mday, &tm.tm_hour, &tm.tm_min, &tm.tm_sec) != 6) {
      continue;
    }
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    const double t = static_cast<double>(timegm(&tm) - started);
    c.offsets.emplace_back(t, offset * 1e9);
  }
  auto at = [&](double t) -> std::optional<double> {
    std::optional<double> out;
    for (const auto& [ts, off] : c.offsets) {
      if (ts > t) break;
      out = std::fabs(off);
    }
    return out;
  };
  c.abs_error_at_5s = at(5);
  c.abs_error_at_10s = at(10);
  c.abs_error_at_60s = at(60);
  if (c.offsets.empty()) c.note = "chronyd logged no tracking update";
  return c;
}

bool have_chronyd() { return ::access("/usr/sbin/chronyd", X_OK) == 0; }

}  // namespace

std::string LiveOptions::validate() const {
  if (executable.empty()) return "executable: the chronoscan executable is required";
  if (work_dir.empty()) return "work_dir must not be empty";
  if (!(duration_s > 0)) return "duration_s must be > 0";
  if (!(rate_hz > 0)) return "rate_hz must be > 0";
  if (!(min_delay_s >= 0)) return "min_delay_s must be >= 0";
  for (double p : {loss, duplicate, reorder}) {
    if (!(p >= 0 && p < 1)) return "loss, duplicate and reorder must lie in [0, 1)";
  }
  if (clients.empty()) return "clients: at least one client is needed";
  for (const auto& c : clients) {
    if (c.name.empty()) return "clients: every client needs a name";
  }
  return "";
}

LiveResult run_live_experiment(const LiveOptions& o, common::LogSink* log) {
  if (auto m = o.validate(); !m.empty()) throw std::invalid_argument("LiveOptions." + m);
  const std::string& exe = o.executable;
  const std::string& dir = o.work_dir;
  LiveResult result;

  // The server.
  std::vector<std::string> server_argv = {
      exe, "sync", "serve", "--listen", "127.0.0.1:0", "--status-json", dir + "/server.json"};
  if (!o.key_file.empty()) server_argv.insert(server_argv.end(), {"--key", o.key_file});
  ChildProcess server = ChildProcess::start(server_argv, dir + "/server.log");
  const int server_port =
      port_after(wait_for_text(dir + "/server.log", "time on 127.0.0.1:", std::chrono::seconds(10)),
                 "the server");

  // The impaired path.
  const std::string delay = fmt::format("weibull:k={},lambda={}", o.weibull_k, o.weibull_lambda_s);
  ChildProcess proxy = ChildProcess::start({exe,
                                            "sync",
                                            "impair",
                                            "--listen",
                                            "127.0.0.1:0",
                                            "--forward",
                                            fmt::format("127.0.0.1:{}", server_port),
                                            "--delay",
                                            delay,
                                            "--min-delay",
                                            fmt::format("{}", o.min_delay_s),
                                            "--loss",
                                            fmt::format("{}", o.loss),
                                            "--duplicate",
                                            fmt::format("{}", o.duplicate),
                                            "--reorder",
                                            fmt::format("{}", o.reorder),
                                            "--reorder-extra",
                                            fmt::format("{}", o.reorder_extra_s),
                                            "--seed",
                                            fmt::format("{}", o.seed),
                                            "--stats-json",
                                            dir + "/proxy.json"},
                                           dir + "/proxy.log");
  const int proxy_port =
      port_after(wait_for_text(dir + "/proxy.log", "relaying 127.0.0.1:", std::chrono::seconds(10)),
                 "the proxy");
  const std::string path = fmt::format("127.0.0.1:{}", proxy_port);

  // chronyd -x as a client of the same impaired path (it never touches the clock).
  ChildProcess chrony;
  std::time_t chrony_started = 0;
  if (o.chrony && have_chronyd()) {
    common::write_file_atomically(
        dir + "/chrony.conf",
        fmt::format("server 127.0.0.1 port {} minpoll -3 maxpoll -3 iburst\nport 0\ncmdport 0\n"
                    "pidfile {}/chronyd.pid\ndriftfile {}/chrony.drift\nlogdir {}\n"
                    "log measurements statistics tracking\n",
                    proxy_port, dir, dir, dir));
    chrony_started = std::time(nullptr);
    chrony = ChildProcess::start(
        {"/usr/sbin/chronyd", "-x", "-d", "-u", "root", "-f", dir + "/chrony.conf"},
        dir + "/chronyd.log");
  } else if (o.chrony) {
    result.chrony.note = "chronyd is not installed";
  }

  // The emulated clients.
  std::vector<ChildProcess> clients;
  for (std::size_t i = 0; i < o.clients.size(); ++i) {
    const LiveClientSpec& c = o.clients[i];
    std::vector<std::string> argv = {exe,
                                     "sync",
                                     "client",
                                     "--server",
                                     path,
                                     "--rate",
                                     fmt::format("{}", o.rate_hz),
                                     "--duration",
                                     fmt::format("{}", o.duration_s),
                                     "--shm",
                                     "none",
                                     "--emulate-skew-ppm",
                                     fmt::format("{}", c.skew_ppm),
                                     "--emulate-offset-ms",
                                     fmt::format("{}", c.offset_ms),
                                     "--log-estimates",
                                     fmt::format("{}/{}-estimates.csv", dir, c.name),
                                     "--log-exchanges",
                                     fmt::format("{}/{}-exchanges.csv", dir, c.name),
                                     "--status-json",
                                     fmt::format("{}/{}-status.json", dir, c.name)};
    if (!o.key_file.empty()) argv.insert(argv.end(), {"--key", o.key_file});
    for (const auto& s : c.steps) argv.insert(argv.end(), {"--emulate-step-at", s});
    for (const auto& s : c.skew_changes) argv.insert(argv.end(), {"--emulate-skew-change-at", s});
    clients.push_back(ChildProcess::start(argv, fmt::format("{}/{}.log", dir, c.name)));
  }
  const auto total = static_cast<std::size_t>(o.duration_s);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto& c : clients) {
    while (!c.wait(std::chrono::milliseconds(500))) {
      common::progress(
          log, "live experiment",
          static_cast<std::size_t>(
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()),
          total);
      if (std::chrono::steady_clock::now() - t0 >
          std::chrono::duration<double>(o.duration_s + 30)) {
        c.stop();
        break;
      }
    }
  }
  common::progress(log, "live experiment", total, total);
  if (chrony.pid() > 0) chrony.stop();
  proxy.stop();
  server.stop();

  for (std::size_t i = 0; i < o.clients.size(); ++i) {
    LiveClientResult r =
        score_client(o.clients[i], fmt::format("{}/{}-estimates.csv", dir, o.clients[i].name));
    r.status_json = read_text(fmt::format("{}/{}-status.json", dir, o.clients[i].name));
    result.clients.push_back(std::move(r));
  }
  if (chrony_started) result.chrony = score_chrony(dir, chrony_started);
  result.server_status_json = read_text(dir + "/server.json");
  result.proxy_stats = read_text(dir + "/proxy.json");
  return result;
}

}  // namespace chronoscan::net
