// `chronoscan sync serve|client|query|restamp|loadgen`: the network time service.
#include "net_commands.hpp"

#include <fmt/core.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/load_generator.hpp"
#include "chronoscan/net/query_socket.hpp"
#include "chronoscan/net/sync_client.hpp"
#include "chronoscan/net/time_client.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/offline_mapping.hpp"
#include "cli_util.hpp"
#include "live_experiment.hpp"
#include "svg_plot.hpp"

namespace chronoscan::cli {

namespace cs = chronoscan::sync;
namespace cn = chronoscan::net;
using nlohmann::json;

namespace {

std::atomic<bool>& g_stop = stop_requested();  // SIGINT/SIGTERM (cli_util.hpp)

void log_line(const std::string& s) {
  std::fprintf(stderr, "chronoscan: %s\n", s.c_str());
  std::fflush(stderr);
}

cn::Endpoint endpoint(const std::string& text, const char* what) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  if (!e) throw Error(fmt::format("{}: {}", what, error));
  return *e;
}

// The library says when a key file is open to others (docs/protocol.md); the CLI prints it.
std::optional<cn::Key> load_key(const std::string& path) {
  if (path.empty()) return std::nullopt;
  std::string error, warning;
  auto k = cn::Key::load(path, &error, &warning);
  if (!k) throw Error(error);
  if (!warning.empty()) log_line("warning: " + warning);
  return k;
}

// ---- serve ------------------------------------------------------------------------

struct ServeArgs {
  std::vector<std::string> listen = {"[::]:12300"};
  std::string key;
  std::string clock = "realtime";
  bool no_ntp = false;
  int stratum = 1;
  std::string status_json;
  double duration = 0;
  std::string replay_state;
  std::string ntp_keys;
  bool ntp_require_auth = false;
  std::vector<std::string> allow, deny;
  std::string ratelimit = "on";
};

/// Stops and joins run_serve's helper threads on every way out of it, exceptions included
/// (a joinable std::thread destroyed unjoined calls std::terminate).
class ThreadsJoiner {
 public:
  ThreadsJoiner(std::atomic<bool>& done, std::vector<std::thread*> threads)
      : done_(done), threads_(std::move(threads)) {}
  ~ThreadsJoiner() {
    done_.store(true);
    g_stop.store(true);
    for (std::thread* t : threads_) {
      if (t->joinable()) t->join();
    }
  }
  ThreadsJoiner(const ThreadsJoiner&) = delete;
  ThreadsJoiner& operator=(const ThreadsJoiner&) = delete;

 private:
  std::atomic<bool>& done_;
  std::vector<std::thread*> threads_;
};

void run_serve(const ServeArgs& a) {
  cn::TimeServerOptions o;
  for (const auto& l : a.listen) o.listen.push_back(endpoint(l, "--listen"));
  const auto clock = cn::parse_server_clock(a.clock);
  if (!clock) throw Error("--clock: expected realtime, tai, monotonic, monotonic-raw or boottime");
  o.clock = *clock;
  o.key = load_key(a.key);
  o.answer_ntp = !a.no_ntp;
  if (a.stratum < 1 || a.stratum > 15) throw Error("--stratum must lie in [1, 15]");
  o.ntp.stratum = static_cast<std::uint8_t>(a.stratum);
  if (!a.replay_state.empty() && !o.key) throw Error("--replay-state needs --key");
  o.replay_state_path = a.replay_state;
  if (!a.ntp_keys.empty()) {
    std::string error;
    std::vector<std::string> warnings;
    o.ntp_keys = cn::NtpKeyring::load(a.ntp_keys, &error, &warnings);
    if (!o.ntp_keys) throw Error("--ntp-keys: " + error);
    for (const auto& w : warnings) log_line("warning: " + w);
  }
  if (a.ntp_require_auth && !o.ntp_keys) throw Error("--ntp-require-auth needs --ntp-keys");
  o.ntp_require_auth = a.ntp_require_auth;
  // Allows first, then denies: a --deny of the same network as an --allow wins the tie.
  std::string error;
  for (const auto& n : a.allow)
    if (!o.access.add(true, n, &error)) throw Error("--allow: " + error);
  for (const auto& n : a.deny)
    if (!o.access.add(false, n, &error)) throw Error("--deny: " + error);
  const auto limit = cn::parse_rate_limit(a.ratelimit, o.rate_limit, &error);
  if (!limit) throw Error("--" + error);
  o.rate_limit = *limit;
  if (auto m = o.validate(); !m.empty()) throw Error(m);
  cn::TimeServer server(o);
  log_line(
      fmt::format("rate limit {}; access: {}", cn::to_string(o.rate_limit), o.access.to_string()));
  install_stop_handlers();
  for (const auto& e : server.endpoints()) {
    log_line(fmt::format("serving {} time on {} (native{}{}{})", a.clock, e.to_string(),
                         o.answer_ntp ? " and NTPv4" : "", o.key ? ", authenticated" : "",
                         o.ntp_keys ? fmt::format(", {} NTP keys{}", o.ntp_keys->size(),
                                                  o.ntp_require_auth ? " required" : "")
                                    : std::string()));
  }
  std::thread status;
  std::thread timer;
  std::atomic<bool> done{false};
  // Declared after the threads and the server, so destroyed before them.
  const ThreadsJoiner joiner(done, {&status, &timer});
  if (!a.status_json.empty()) {
    status = std::thread([&] {
      while (!done.load()) {
        try {
          common::write_file_atomically(a.status_json, server.status_json() + "\n");
        } catch (const std::exception& e) {
          log_line(std::string("status: ") + e.what());
        }
        for (int i = 0; i < 10 && !done.load(); ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
  }
  if (a.duration > 0) {
    timer = std::thread([&] {
      const auto until =
          std::chrono::steady_clock::now() + std::chrono::duration<double>(a.duration);
      while (!g_stop.load() && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      g_stop.store(true);
    });
  }
  server.run(g_stop);
  done.store(true);
  if (status.joinable()) status.join();
  if (timer.joinable()) timer.join();
  if (!a.status_json.empty())
    common::write_file_atomically(a.status_json, server.status_json() + "\n");
  const auto s = server.stats();
  log_line(fmt::format(
      "stopped: {} received, {} native and {} NTP answered, {} dropped "
      "(malformed {}, unauthenticated {}, bad tag {}, replay {}, bad source {}), {} send "
      "failures; turnaround p99 {:.1f} us",
      s.received, s.answered_native, s.answered_ntp,
      s.dropped_malformed + s.dropped_truncated + s.dropped_unauthenticated + s.dropped_bad_tag +
          s.dropped_replay + s.dropped_not_request + s.dropped_bad_source,
      s.dropped_malformed + s.dropped_truncated, s.dropped_unauthenticated, s.dropped_bad_tag,
      s.dropped_replay, s.dropped_bad_source, s.send_failures, s.turnaround_p99_ns / 1e3));
  log_line(fmt::format("policy: {} denied, {} rate-limited, {} leaked", s.dropped_denied,
                       s.dropped_rate_limited, s.leaked));
}

// ---- client -----------------------------------------------------------------------

struct ClientArgs {
  std::string server;
  std::string protocol = "native";
  double rate = 10;
  double fast_rate = 50;
  double fast_duration = 3;
  double duration = 0;
  std::string key;
  std::string socket;
  std::string shm = cn::kDefaultMappingPath;
  std::string log_exchanges, log_estimates, status_json;
  double emulate_skew_ppm = NAN;
  double emulate_offset_ms = NAN;
  std::vector<std::string> emulate_steps, emulate_skew_changes;
  std::size_t bank_size = 6, min_window = 20;
  std::uint32_t client_id = 0;
  cn::SyncClientOptions defaults;  // bound straight into by --max-skew-ppm etc.
};

void run_client(const ClientArgs& a) {
  cn::SyncClientOptions o;
  o.server = endpoint(a.server, "--server");
  if (a.protocol == "native") {
    o.protocol = cn::SyncProtocol::kNative;
  } else if (a.protocol == "ntp") {
    o.protocol = cn::SyncProtocol::kNtp;
  } else {
    throw Error("--protocol: expected native or ntp");
  }
  o.rate_hz = a.rate;
  o.fast_rate_hz = a.fast_rate;
  o.fast_duration_s = a.fast_duration;
  o.duration_s = a.duration;
  o.key = load_key(a.key);
  o.socket_path = a.socket;
  o.shm_name = a.shm == "none" ? "" : a.shm;
  o.log_exchanges = a.log_exchanges;
  o.log_estimates = a.log_estimates;
  o.status_json = a.status_json;
  o.client_id = a.client_id;
  o.estimator.bank_size = a.bank_size;
  o.estimator.min_window = a.min_window;
  o.max_skew_ppm = a.defaults.max_skew_ppm;
  o.holdover_wander_ppm = a.defaults.holdover_wander_ppm;
  o.on_event = [](std::string_view m) { log_line(std::string(m)); };
  cn::ClockEmulation& em = o.emulation;
  if (std::isfinite(a.emulate_skew_ppm) || std::isfinite(a.emulate_offset_ms) ||
      !a.emulate_steps.empty() || !a.emulate_skew_changes.empty()) {
    em.enabled = true;
    em.skew_ppm = std::isfinite(a.emulate_skew_ppm) ? a.emulate_skew_ppm : 0;
    em.offset_ms = std::isfinite(a.emulate_offset_ms) ? a.emulate_offset_ms : 0;
    std::string error;
    for (const auto& s : a.emulate_steps) {
      const auto st = cn::ClockEmulation::parse_step(s, &error);
      if (!st) throw Error("--emulate-step-at: " + error);
      if (em.n_steps >= em.steps.size()) throw Error("--emulate-step-at: at most 8 steps");
      em.steps[em.n_steps++] = *st;
    }
    for (const auto& s : a.emulate_skew_changes) {
      const auto sc = cn::ClockEmulation::parse_skew_change(s, &error);
      if (!sc) throw Error("--emulate-skew-change-at: " + error);
      if (em.n_skew_changes >= em.skew_changes.size())
        throw Error("--emulate-skew-change-at: at most 8 changes");
      em.skew_changes[em.n_skew_changes++] = *sc;
    }
    em.start_raw_ns = cn::read_clock_ns(CLOCK_MONOTONIC_RAW);
  }
  if (auto m = o.validate(); !m.empty()) throw Error(m);
  cn::SyncClient client(o);
  install_stop_handlers();
  log_line(fmt::format("synchronising to {} ({}) at {} Hz{}", o.server.to_string(), a.protocol,
                       a.rate, em.enabled ? " with an emulated local clock" : ""));
  client.run(g_stop);
  const auto s = client.stats();
  log_line(fmt::format(
      "stopped: {} sent, {} answered, {} lost, {} duplicates, {} unmatched, {} bad, "
      "{} upsets, {} wrong source, {} implausible (exchanges {}, skew {}, replies {}), "
      "{} kiss-o'-death; {}",
      s.sent, s.answered, s.lost, s.duplicates, s.unmatched, s.bad_packets, s.upsets,
      s.wrong_source, s.implausible_exchanges + s.implausible_skew + s.implausible_replies,
      s.implausible_exchanges, s.implausible_skew, s.implausible_replies, s.kiss_of_death,
      client.status_json()));
}

// ---- query ------------------------------------------------------------------------

struct QueryArgs {
  std::string socket;
  std::string shm = cn::kDefaultMappingPath;
  std::vector<uid_t> trust_uids;
  std::string to_server, to_local;
  bool json = false;
};

void run_query(const QueryArgs& a) {
  if (!a.socket.empty()) {
    std::string request = "status\n";
    if (!a.to_server.empty()) {
      const auto ns = cs::parse_seconds_ns(a.to_server);
      if (!ns) throw Error("--to-server: not a number of seconds");
      request = fmt::format("to_server {}\n", *ns);
    } else if (!a.to_local.empty()) {
      const auto ns = cs::parse_seconds_ns(a.to_local);
      if (!ns) throw Error("--to-local: not a number of seconds");
      request = fmt::format("to_local {}\n", *ns);
    }
    std::string error;
    const auto reply = cn::query_socket(a.socket, request, 2000, &error);
    if (!reply) throw Error(error);
    fmt::print("{}\n", *reply);
    return;
  }
  std::string error;
  cn::MappingReaderOptions trust;
  trust.trusted_uids = a.trust_uids;
  const auto client = cn::TimeClient::open(a.shm, &error, trust);
  if (!client) throw Error(error);
  json j;
  if (!a.to_server.empty()) {
    const auto ns = cs::parse_seconds_ns(a.to_server);
    if (!ns) throw Error("--to-server: not a number of seconds");
    const auto r = client->to_server_time(cs::ClientTime::from_ns(*ns));
    j = {{"local", cs::format_seconds(*ns)},
         {"server", r.valid ? json(cs::format_seconds(r.time.ns())) : json(nullptr)},
         {"error_bound_s",
          std::isfinite(r.error_bound_ns) ? json(r.error_bound_ns * 1e-9) : json(nullptr)},
         {"status", cs::to_string(r.status)}};
  } else if (!a.to_local.empty()) {
    const auto ns = cs::parse_seconds_ns(a.to_local);
    if (!ns) throw Error("--to-local: not a number of seconds");
    const auto r = client->to_local_time(cs::ServerTime::from_ns(*ns));
    j = {{"server", cs::format_seconds(*ns)},
         {"local", r.valid ? json(cs::format_seconds(r.time.ns())) : json(nullptr)},
         {"error_bound_s",
          std::isfinite(r.error_bound_ns) ? json(r.error_bound_ns * 1e-9) : json(nullptr)},
         {"status", cs::to_string(r.status)}};
  } else {
    const auto now = client->now_server();
    const auto snap = client->snapshot();
    j = {{"status", cs::to_string(now.status)},
         {"local_now", cs::format_seconds(client->now_local().ns())},
         {"server_now", now.valid ? json(cs::format_seconds(now.time.ns())) : json(nullptr)},
         {"error_bound_s",
          std::isfinite(now.error_bound_ns) ? json(now.error_bound_ns * 1e-9) : json(nullptr)},
         {"skew", snap && snap->valid ? json(snap->model.skew) : json(nullptr)},
         {"exchanges", snap ? snap->exchanges : 0},
         {"upsets", snap ? snap->upsets : 0}};
  }
  if (a.json) {
    fmt::print("{}\n", j.dump());
  } else {
    for (auto it = j.begin(); it != j.end(); ++it)
      fmt::print("{:>14}: {}\n", it.key(), it.value().dump());
  }
}

// ---- restamp ----------------------------------------------------------------------

struct RestampArgs {
  std::string input, exchanges, column, out;
};

void run_restamp(const RestampArgs& a) {
  std::ifstream ex(a.exchanges, std::ios::binary);
  if (!ex) throw Error(fmt::format("cannot open '{}': {}", a.exchanges, std::strerror(errno)));
  const auto csv = cs::read_exchange_csv(ex, a.exchanges);
  if (!csv.ok) throw Error(csv.error);
  std::vector<cs::Exchange> xs;
  for (const auto& r : csv.rows) xs.push_back(r.exchange);
  const auto mapping = cs::OfflineMapping::fit(xs);
  std::size_t fitted = 0;
  for (const auto& s : mapping.segments()) fitted += s.fitted;
  if (fitted == 0)
    throw Error(fmt::format("{}: no usable exchanges to fit a mapping", a.exchanges));

  std::ifstream in(a.input, std::ios::binary);
  if (!in) throw Error(fmt::format("cannot open '{}': {}", a.input, std::strerror(errno)));
  common::AtomicFileWriter writer(a.out);
  std::ostream& os = writer.stream();
  std::string line;
  std::size_t lineno = 0, column = 0, fields = 0, rows = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!header) {
      const auto names = cs::split_csv_line(line);
      bool found = false;
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == a.column) {
          column = i;
          found = true;
        }
      }
      if (!found)
        throw Error(fmt::format("{}:{}: no column '{}' in the header", a.input, lineno, a.column));
      fields = names.size();
      os << line << ',' << a.column << "_server," << a.column << "_error_bound\n";
      header = true;
      continue;
    }
    if (line.empty()) continue;
    const auto f = cs::split_csv_line(line);
    if (f.size() != fields) {
      throw Error(
          fmt::format("{}:{}: expected {} fields, found {}", a.input, lineno, fields, f.size()));
    }
    const auto ns = cs::parse_seconds_ns(f[column]);
    if (!ns)
      throw Error(fmt::format("{}:{}: {}: '{}' is not a number of seconds", a.input, lineno,
                              a.column, f[column]));
    const auto s = mapping.to_server(cs::ClientTime::from_ns(*ns));
    os << line << ',';
    if (s) {
      os << cs::format_seconds(s->time.ns()) << ','
         << format_seconds_or_empty(1e-9 * s->error_bound_ns);
    } else {
      os << ',';
    }
    os << '\n';
    ++rows;
  }
  if (in.bad()) throw Error(fmt::format("{}: read error", a.input));
  if (!header) throw Error(fmt::format("{}: empty file (no header)", a.input));
  writer.commit();
  fmt::print("{}: {} rows restamped through {} segment(s) fitted on {} exchanges -> {}\n", a.input,
             rows, fitted, xs.size(), a.out);
}

// ---- loadgen ----------------------------------------------------------------------

struct LoadArgs {
  std::string server;
  std::size_t clients = 2000, sockets = 50;
  double rate = 10, duration = 10;
  std::string key, json_path;
};

void run_loadgen(const LoadArgs& a) {
  cn::LoadOptions o;
  o.server = endpoint(a.server, "--server");
  o.clients = a.clients;
  o.sockets = a.sockets;
  o.rate_hz = a.rate;
  o.duration_s = a.duration;
  o.key = load_key(a.key);
  if (auto m = o.validate(); !m.empty()) throw Error(m);
  install_stop_handlers();
  const auto r = cn::run_load(o, g_stop);
  fmt::print(
      "{} clients x {} Hz for {} s: sent {}, answered {} ({:.3f} % unanswered), {:.0f} req/s; "
      "server turnaround p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us; RTT p50 {:.1f} us, p99 "
      "{:.1f} us\n",
      a.clients, a.rate, a.duration, r.sent, r.answered, 100 * r.unanswered_fraction,
      r.achieved_rate_hz, r.turnaround_p50_ns / 1e3, r.turnaround_p99_ns / 1e3,
      r.turnaround_max_ns / 1e3, r.rtt_p50_ns / 1e3, r.rtt_p99_ns / 1e3);
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, r.json() + "\n");
}

// ---- experiment --------------------------------------------------------------------

struct ExperimentArgs {
  std::string out = "chronoscan-experiment";
  double duration = 120;
  std::uint64_t seed = 1;
  bool no_chrony = false;
  std::string json_path;
  std::string clients = "all";
  double upset_spacing = 10;
  std::string key;
};

json live_json(const LiveResult& r) {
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
  return out;
}

plot::Figure live_figure(const LiveResult& r, const std::string& title) {
  plot::Figure f;
  f.title = title;
  f.x.label = "time since start [s]";
  f.y = {"|error| [us]", true, 0.01, 1e6};
  for (const auto& c : r.clients) {
    plot::Series s{"chronoscan " + c.name, {}, {}, plot::Series::Style::kLine, "", 1.4, 1};
    for (const auto& row : c.rows) {
      s.x.push_back(row.t_s);
      s.y.push_back(std::max(std::fabs(row.error_ns) / 1e3, 1e-3));
    }
    f.series.push_back(s);
    plot::Series b{c.name + " 95 % bound", {}, {}, plot::Series::Style::kDashed, "", 1.0, 1};
    for (const auto& row : c.rows) {
      b.x.push_back(row.t_s);
      b.y.push_back(std::isfinite(row.bound_ns) ? row.bound_ns / 1e3 : NAN);
    }
    f.series.push_back(b);
    for (const auto& d : c.detections) f.markers.push_back({d.at_s, d.what, "", true});
  }
  if (!r.chrony.offsets.empty()) {
    plot::Series s{
        "chronyd -x (tracking offset)", {}, {}, plot::Series::Style::kPoints, "#000000", 1, 2.5};
    for (const auto& [t, off] : r.chrony.offsets) {
      s.x.push_back(t);
      s.y.push_back(std::max(std::fabs(off) / 1e3, 1e-3));
    }
    f.series.push_back(s);
  }
  return f;
}

void print_live(const LiveResult& r) {
  auto us = [](const std::optional<double>& v) {
    return v ? fmt::format("{:.1f}", *v / 1e3) : std::string("-");
  };
  fmt::print("{:<12} {:>11} {:>11} {:>11} {:>14} {:>14} {:>10} {:>13} {:>12}\n", "client",
             "|err|@5s us", "|err|@10s", "|err|@60s", "max after 5s", "max after 60s", "coverage",
             "max settled*", "cov settled*");
  for (const auto& c : r.clients) {
    fmt::print("{:<12} {:>11} {:>11} {:>11} {:>14.1f} {:>14.1f} {:>10.3f} {:>13.1f} {:>12.3f}\n",
               c.name, us(c.abs_error_at_5s), us(c.abs_error_at_10s), us(c.abs_error_at_60s),
               c.max_abs_error_after_5s / 1e3, c.max_abs_error_after_60s / 1e3,
               c.coverage_after_10s, c.max_abs_error_settled / 1e3, c.coverage_settled);
    for (const auto& d : c.detections) {
      fmt::print("    {} at {:.0f} s: {}\n", d.what, d.at_s,
                 d.delay_s ? fmt::format("detected after {:.2f} s", *d.delay_s)
                           : std::string("not detected"));
    }
  }
  fmt::print("* leaving out each upset until 1 s after its detection\n");
  if (r.chrony.ran) {
    fmt::print("{:<12} {:>11} {:>11} {:>11}   ({} tracking updates; 1 s log resolution)\n",
               "chronyd -x", us(r.chrony.abs_error_at_5s), us(r.chrony.abs_error_at_10s),
               us(r.chrony.abs_error_at_60s), r.chrony.offsets.size());
  } else if (!r.chrony.note.empty()) {
    fmt::print("chrony comparison skipped: {}\n", r.chrony.note);
  }
}

void run_experiment(const ExperimentArgs& a) {
  if (!(a.duration >= 10)) throw Error("--duration must be at least 10 s");
  if (!(a.upset_spacing > 0)) throw Error("--upset-spacing must be > 0");
  common::StagedDirectory dir(a.out);
  LiveOptions o;
  o.work_dir = dir.staging_dir();
  o.duration_s = a.duration;
  o.seed = a.seed;
  o.chrony = !a.no_chrony;
  (void)load_key(a.key);  // a bad key file fails here, and an open one is warned about once
  o.key_file = a.key;
  // The steady client has the clock (100 PPM, 250 ms); the plain one runs at the
  // real monotonic rate, like chronyd's clock, for a like-for-like comparison; the upsets
  // client changes frequency by 50 PPM and is then stepped by +-8 ms and +-500 ms.
  const double sp = a.upset_spacing;
  auto at = [&](int k, double v) { return fmt::format("{}:{}", sp * k, v); };
  const LiveClientSpec steady{"steady", 100, 250, {}, {}};
  const LiveClientSpec plain{"plain", 0, 0, {}, {}};
  const LiveClientSpec upsets{
      "upsets", -40, -120, {at(7, 8), at(8, -8), at(9, 500), at(10, -500)}, {at(3, 50)}};
  if (a.clients == "both" || a.clients == "all") {
    o.clients = {steady, plain, upsets};
  } else if (a.clients == "steady") {
    o.clients = {steady};
  } else if (a.clients == "upsets") {
    o.clients = {upsets};
  } else {
    throw Error("--clients: expected steady, upsets or all");
  }
  fmt::print(
      "live experiment: server + impairment proxy (Weibull k=2.52, lambda=350 us, min 0.5 ms; "
      "loss 10 %, duplicates 5 %, reordering 10 % by 150 ms) + {} emulated client(s){} for {:.0f} "
      "s\n",
      o.clients.size(), o.chrony ? " + chronyd -x" : "", a.duration);
  const LiveResult r = run_live_experiment(o);
  print_live(r);
  const json j = live_json(r);
  common::write_file_atomically(dir.path("results.json"), j.dump(2) + "\n");
  common::write_file_atomically(
      dir.path("error.svg"),
      plot::render_svg(live_figure(r, "Live: error against truth on an impaired loopback path")));
  dir.commit();
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  fmt::print("wrote {}/ (results.json, error.svg, process logs)\n", a.out);
}

}  // namespace

void add_net_commands(CLI::App& sync) {
  {
    auto a = std::make_shared<ExperimentArgs>();
    auto* c = sync.add_subcommand(
        "experiment",
        "Live: server, impairment proxy, emulated clients (and chronyd) as processes, scored");
    c->add_option("--out", a->out, "output directory (replaced atomically)")->capture_default_str();
    c->add_option("--duration", a->duration, "seconds")->capture_default_str();
    c->add_option("--seed", a->seed, "impairment seed")->capture_default_str();
    c->add_flag("--no-chrony", a->no_chrony, "do not run chronyd alongside");
    c->add_option("--json", a->json_path, "also write the results here");
    c->add_option("--clients", a->clients, "steady, upsets or all")->capture_default_str();
    c->add_option("--upset-spacing", a->upset_spacing, "seconds between the upsets client's upsets")
        ->capture_default_str();
    c->add_option("--key", a->key, "authenticate the native protocol with this key file");
    c->footer("Example:\n  chronoscan sync experiment --duration 90 --json live.json");
    c->callback([a] { run_experiment(*a); });
  }
  {
    auto a = std::make_shared<ServeArgs>();
    auto* c =
        sync.add_subcommand("serve", "Time server: native chronoscan requests and NTPv4 clients");
    c->add_option("--listen", a->listen,
                  "ADDR:PORT to answer on (repeatable; [::]:PORT for v4 and v6)")
        ->capture_default_str();
    c->add_option("--key", a->key,
                  "pre-shared key file ('ID HEX'): native requests must be authenticated");
    c->add_option("--clock", a->clock,
                  "time served: realtime, tai, monotonic, monotonic-raw, boottime")
        ->capture_default_str();
    c->add_flag("--no-ntp", a->no_ntp, "do not answer NTP requests");
    c->add_option("--allow", a->allow,
                  "answer this network: 10.0.0.0/8, fe80::/10, an address or 'all' (repeatable; "
                  "the most specific rule wins; with any --allow, unmatched sources are denied)");
    c->add_option("--deny", a->deny,
                  "do not answer this network (repeatable; beats an --allow of the same network)");
    c->add_option("--ratelimit", a->ratelimit,
                  "per-address limit: 'off', 'on', or interval=S,burst=N,leak=L[,clients=N]")
        ->capture_default_str();
    c->add_option("--stratum", a->stratum, "NTP stratum to announce")->capture_default_str();
    c->add_option("--status-json", a->status_json, "statistics, rewritten atomically every second");
    c->add_option("--duration", a->duration, "stop after this many seconds (0 = until SIGTERM)");
    c->add_option("--replay-state", a->replay_state,
                  "with --key: keep the highest accepted sequence per client in this file, so "
                  "requests captured before a restart are not answered after it");
    c->add_option("--ntp-keys", a->ntp_keys,
                  "chrony key file ('ID TYPE HEX:...'): NTP requests with a MAC must verify and "
                  "are answered with one (MD5, SHA1, SHA256/384/512, SHA3-*, AES128, AES256)");
    c->add_flag("--ntp-require-auth", a->ntp_require_auth,
                "with --ntp-keys: drop NTP requests without a MAC");
    c->footer(
        "Examples:\n  chronoscan sync serve --listen '[::]:12300' --status-json "
        "/run/chronoscan-server.json\n"
        "  chronoscan sync serve --listen 127.0.0.1:12300 --key /etc/chronoscan.key --no-ntp\n"
        "  chronoscan sync serve --listen '[::]:123' --ntp-keys /etc/chrony/chrony.keys\n"
        "Runs in the foreground (systemd Type=simple); SIGTERM stops it cleanly.");
    c->callback([a] { run_serve(*a); });
  }
  {
    auto a = std::make_shared<ClientArgs>();
    auto* c = sync.add_subcommand(
        "client", "Client daemon: TICSync+ against a server, mapping published locally");
    c->add_option("--server", a->server, "HOST:PORT of a chronoscan or NTP server")->required();
    c->add_option("--protocol", a->protocol, "native or ntp")->capture_default_str();
    c->add_option("--rate", a->rate, "steady polling rate, Hz")->capture_default_str();
    c->add_option("--fast-rate", a->fast_rate,
                  "polling rate at start and after upsets, Hz (0 = off)")
        ->capture_default_str();
    c->add_option("--fast-duration", a->fast_duration, "length of the fast start, s")
        ->capture_default_str();
    c->add_option("--duration", a->duration, "stop after this many seconds (0 = until SIGTERM)");
    c->add_option("--key", a->key, "pre-shared key file (native protocol)");
    c->add_option("--socket", a->socket, "Unix-domain query socket for `chronoscan sync query`");
    c->add_option("--shm", a->shm, "file the mapping is published in ('none' = off)")
        ->capture_default_str();
    c->add_option("--log-exchanges", a->log_exchanges,
                  "CSV log of exchanges (the `sync replay` format)");
    c->add_option(
        "--log-estimates", a->log_estimates,
        "CSV log: local_time,server_time,error_bound,offset,skew,event[,true_server_time]");
    c->add_option("--status-json", a->status_json, "status, rewritten atomically every second");
    c->add_option("--client-id", a->client_id, "native client id (0 = random)");
    c->add_option("--bank-size", a->bank_size, "TICSync+ bank size S")->capture_default_str();
    c->add_option("--min-window", a->min_window, "TICSync+ smallest window w, exchanges")
        ->capture_default_str();
    c->add_option("--max-skew-ppm", a->defaults.max_skew_ppm,
                  "a server implying a larger |skew| is not believed (estimate discarded), PPM")
        ->capture_default_str();
    c->add_option("--holdover-wander-ppm", a->defaults.holdover_wander_ppm,
                  "frequency wander allowed for in the published bound beyond the last exchange "
                  "and across outages, PPM")
        ->capture_default_str();
    c->add_option("--emulate-skew-ppm", a->emulate_skew_ppm, "test mode: local clock skew, PPM");
    c->add_option("--emulate-offset-ms", a->emulate_offset_ms, "test mode: local clock offset, ms");
    c->add_option("--emulate-step-at", a->emulate_steps,
                  "test mode: S:MS step the local clock at S s");
    c->add_option("--emulate-skew-change-at", a->emulate_skew_changes,
                  "test mode: S:PPM change its skew at S s");
    c->footer(
        "Examples:\n  chronoscan sync client --server timehost:12300 --socket "
        "/run/chronoscan.sock\n"
        "  chronoscan sync client --server 127.0.0.1:123 --protocol ntp --rate 2\n"
        "  chronoscan sync client --server 127.0.0.1:12301 --emulate-skew-ppm 100 "
        "--emulate-offset-ms 250 \\\n"
        "      --emulate-step-at 30:8 --log-estimates est.csv --duration 60\n"
        "The local time base is CLOCK_MONOTONIC_RAW; applications read the mapping with the\n"
        "chronoscan::net::TimeClient library or `chronoscan sync query`.");
    c->callback([a] { run_client(*a); });
  }
  {
    auto a = std::make_shared<QueryArgs>();
    auto* c = sync.add_subcommand("query",
                                  "Print the client daemon's current mapping, or convert a time");
    c->add_option("--socket", a->socket, "ask the daemon over its Unix-domain socket");
    c->add_option("--shm", a->shm, "read the daemon's mapping file (default)")
        ->capture_default_str();
    c->add_option("--trust-uid", a->trust_uids,
                  "also trust a mapping owned by this uid (the daemon's user; root and your "
                  "own uid are always trusted)");
    c->add_option("--to-server", a->to_server, "convert this local time (s) to server time");
    c->add_option("--to-local", a->to_local, "convert this server time (s) to local time");
    c->add_flag("--json", a->json, "one JSON object");
    c->footer(
        "Examples:\n  chronoscan sync query\n  chronoscan sync query --to-server 12345.678901234 "
        "--json");
    c->callback([a] { run_query(*a); });
  }
  {
    auto a = std::make_shared<RestampArgs>();
    auto* c = sync.add_subcommand("restamp",
                                  "Convert a log's local timestamps to server time after the fact");
    c->add_option("input", a->input, "CSV with a column of local (client clock) times in seconds")
        ->required();
    c->add_option("--exchanges", a->exchanges,
                  "exchange log recorded alongside (sync client --log-exchanges)")
        ->required();
    c->add_option("--column", a->column, "name of the column to convert")->required();
    c->add_option("--out,-o", a->out,
                  "output CSV: the input plus <column>_server and <column>_error_bound")
        ->required();
    c->footer(
        "Example:\n  chronoscan sync restamp scans.csv --exchanges exchanges.csv --column stamp -o "
        "scans_server.csv\n"
        "Each stretch between detected clock upsets is fitted by MaxSep on all of its exchanges.");
    c->callback([a] { run_restamp(*a); });
  }
  {
    auto a = std::make_shared<LoadArgs>();
    auto* c =
        sync.add_subcommand("loadgen", "Load a time server with many emulated native clients");
    c->add_option("--server", a->server, "HOST:PORT of the server")->required();
    c->add_option("--clients", a->clients, "emulated clients")->capture_default_str();
    c->add_option("--sockets", a->sockets, "source sockets they share")->capture_default_str();
    c->add_option("--rate", a->rate, "requests per second per client")->capture_default_str();
    c->add_option("--duration", a->duration, "seconds")->capture_default_str();
    c->add_option("--key", a->key, "pre-shared key file");
    c->add_option("--json", a->json_path, "write the report as JSON");
    c->footer(
        "Example:\n  chronoscan sync loadgen --server 127.0.0.1:12300 --clients 2000 --rate 10 "
        "--duration 30\n"
        "All emulated clients share this host's address: serve with --ratelimit off.");
    c->callback([a] { run_loadgen(*a); });
  }
}

}  // namespace chronoscan::cli
