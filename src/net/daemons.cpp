#include "chronoscan/net/daemons.hpp"

#include <fmt/core.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/query_socket.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/offline_mapping.hpp"

namespace chronoscan::net {

using nlohmann::json;
namespace cs = chronoscan::sync;

namespace {

bool stopped(const std::atomic<bool>* stop) { return stop && stop->load(); }

/// run_time_server_daemon's helper thread: the status file once a second, and the stop
/// request or the duration turned into `halt` for the serving thread. Joined on every way
/// out (a joinable std::thread destroyed unjoined calls std::terminate).
class ServerWatch {
 public:
  ServerWatch(const TimeServerDaemonOptions& o, const TimeServer& server,
              const std::atomic<bool>* stop, common::LogSink* log)
      : thread_([this, &o, &server, stop, log] { watch(o, server, stop, log); }) {}
  ~ServerWatch() {
    done_ = true;
    halt_ = true;
    if (thread_.joinable()) thread_.join();
  }
  ServerWatch(const ServerWatch&) = delete;
  ServerWatch& operator=(const ServerWatch&) = delete;
  const std::atomic<bool>& halt() const { return halt_; }

 private:
  void watch(const TimeServerDaemonOptions& o, const TimeServer& server,
             const std::atomic<bool>* stop, common::LogSink* log) {
    const auto t0 = std::chrono::steady_clock::now();
    auto next_status = t0;
    while (!done_.load()) {
      const auto now = std::chrono::steady_clock::now();
      if (stopped(stop) ||
          (o.duration_s > 0 && std::chrono::duration<double>(now - t0).count() >= o.duration_s)) {
        halt_ = true;
      }
      if (!o.status_json.empty() && now >= next_status && !halt_.load()) {
        next_status = now + std::chrono::seconds(1);
        try {
          common::write_file_atomically(o.status_json, server.status_json() + "\n");
        } catch (const std::exception& e) {
          common::note(log, std::string("status: ") + e.what());
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  std::atomic<bool> done_{false}, halt_{false};
  std::thread thread_;  // last: started once the flags exist
};

json optional_seconds(bool valid, std::int64_t ns) {
  return valid ? json(cs::format_seconds(ns)) : json(nullptr);
}

json bound_seconds(double ns) { return std::isfinite(ns) ? json(ns * 1e-9) : json(nullptr); }

std::int64_t seconds_field(const std::string& text, const char* field) {
  const auto ns = cs::parse_seconds_ns(text);
  if (!ns) throw std::invalid_argument(std::string(field) + ": not a number of seconds");
  return *ns;
}

json mapping_json(const MappingQueryOptions& o) {
  std::string error;
  MappingReaderOptions trust;
  trust.trusted_uids = o.trusted_uids;
  const auto client = TimeClient::open(o.mapping_path, &error, trust);
  if (!client) throw std::runtime_error(error);
  if (!o.to_server_s.empty()) {
    const auto ns = seconds_field(o.to_server_s, "to_server_s");
    const auto r = client->to_server_time(cs::ClientTime::from_ns(ns));
    return {{"local", cs::format_seconds(ns)},
            {"server", optional_seconds(r.valid, r.time.ns())},
            {"error_bound_s", bound_seconds(r.error_bound_ns)},
            {"status", cs::to_string(r.status)}};
  }
  if (!o.to_local_s.empty()) {
    const auto ns = seconds_field(o.to_local_s, "to_local_s");
    const auto r = client->to_local_time(cs::ServerTime::from_ns(ns));
    return {{"server", cs::format_seconds(ns)},
            {"local", optional_seconds(r.valid, r.time.ns())},
            {"error_bound_s", bound_seconds(r.error_bound_ns)},
            {"status", cs::to_string(r.status)}};
  }
  const auto now = client->now_server();
  const auto snap = client->snapshot();
  return {{"status", cs::to_string(now.status)},
          {"local_now", cs::format_seconds(client->now_local().ns())},
          {"server_now", optional_seconds(now.valid, now.time.ns())},
          {"error_bound_s", bound_seconds(now.error_bound_ns)},
          {"skew", snap && snap->valid ? json(snap->model.skew) : json(nullptr)},
          {"exchanges", snap ? snap->exchanges : 0},
          {"upsets", snap ? snap->upsets : 0}};
}

std::string seconds_or_empty(double seconds) {
  return std::isfinite(seconds) ? fmt::format("{:.9f}", seconds) : std::string();
}

std::ifstream open_input(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw std::runtime_error(fmt::format("cannot open '{}': {}", path, std::strerror(errno)));
  return in;
}

/// The restamped CSV, row by row (header first).
struct Restamper {
  const RestampOptions& o;
  const cs::OfflineMapping& mapping;
  std::ostream& os;
  std::size_t lineno = 0, column = 0, fields = 0, rows = 0;
  bool header = false;

  void read_header(const std::string& line) {
    const auto names = cs::split_csv_line(line);
    bool found = false;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == o.column) {
        column = i;
        found = true;
      }
    }
    if (!found)
      throw std::runtime_error(
          fmt::format("{}:{}: no column '{}' in the header", o.input, lineno, o.column));
    fields = names.size();
    os << line << ',' << o.column << "_server," << o.column << "_error_bound\n";
    header = true;
  }

  void convert(const std::string& line) {
    const auto f = cs::split_csv_line(line);
    if (f.size() != fields) {
      throw std::runtime_error(
          fmt::format("{}:{}: expected {} fields, found {}", o.input, lineno, fields, f.size()));
    }
    const auto ns = cs::parse_seconds_ns(f[column]);
    if (!ns)
      throw std::runtime_error(fmt::format("{}:{}: {}: '{}' is not a number of seconds", o.input,
                                           lineno, o.column, f[column]));
    const auto s = mapping.to_server(cs::ClientTime::from_ns(*ns));
    os << line << ',';
    if (s) {
      os << cs::format_seconds(s->time.ns()) << ',' << seconds_or_empty(1e-9 * s->error_bound_ns);
    } else {
      os << ',';
    }
    os << '\n';
    ++rows;
  }

  void line(std::string text) {
    ++lineno;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (!header) {
      read_header(text);
    } else if (!text.empty()) {
      convert(text);
    }
  }
};

}  // namespace

std::string TimeServerDaemonOptions::validate() const {
  if (!(duration_s >= 0 && duration_s < 1e12)) return "duration_s must be >= 0";
  return server.validate();
}

std::vector<std::string> server_summary_lines(const ServerStats& s) {
  return {
      fmt::format(
          "stopped: {} received, {} native and {} NTP answered, {} dropped "
          "(malformed {}, unauthenticated {}, bad tag {}, replay {}, bad source {}), {} send "
          "failures; turnaround p99 {:.1f} us",
          s.received, s.answered_native, s.answered_ntp,
          s.dropped_malformed + s.dropped_truncated + s.dropped_unauthenticated +
              s.dropped_bad_tag + s.dropped_replay + s.dropped_not_request + s.dropped_bad_source,
          s.dropped_malformed + s.dropped_truncated, s.dropped_unauthenticated, s.dropped_bad_tag,
          s.dropped_replay, s.dropped_bad_source, s.send_failures, s.turnaround_p99_ns / 1e3),
      fmt::format("policy: {} denied, {} rate-limited, {} leaked", s.dropped_denied,
                  s.dropped_rate_limited, s.leaked)};
}

ServerStats run_time_server_daemon(const TimeServerDaemonOptions& options,
                                   const std::atomic<bool>* stop, common::LogSink* log) {
  TimeServerOptions o = options.server;
  if (o.listen.empty()) o.listen.push_back(*parse_endpoint(kDefaultListen, nullptr));
  if (auto m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  TimeServer server(o);
  common::note(
      log, fmt::format("rate limit {}; access: {}", to_string(o.rate_limit), o.access.to_string()));
  for (const auto& e : server.endpoints()) {
    common::note(
        log, fmt::format("serving {} time on {} (native{}{}{})", to_string(o.clock), e.to_string(),
                         o.answer_ntp ? " and NTPv4" : "", o.key ? ", authenticated" : "",
                         o.ntp_keys ? fmt::format(", {} NTP keys{}", o.ntp_keys->size(),
                                                  o.ntp_require_auth ? " required" : "")
                                    : std::string()));
  }
  {
    const ServerWatch watch(options, server, stop, log);
    server.run(watch.halt());
  }
  if (!options.status_json.empty())
    common::write_file_atomically(options.status_json, server.status_json() + "\n");
  const auto s = server.stats();
  for (const auto& line : server_summary_lines(s)) common::note(log, line);
  return s;
}

std::string_view to_string(SyncProtocol p) { return p == SyncProtocol::kNtp ? "ntp" : "native"; }

std::optional<SyncProtocol> parse_sync_protocol(std::string_view name) {
  if (name == "native") return SyncProtocol::kNative;
  if (name == "ntp") return SyncProtocol::kNtp;
  return std::nullopt;
}

SyncClientStats run_sync_client_daemon(const SyncClientOptions& options,
                                       const std::atomic<bool>* stop, common::LogSink* log) {
  SyncClientOptions o = options;
  if (!o.on_event && log) o.on_event = [log](std::string_view m) { log->note(m); };
  if (auto m = o.validate(); !m.empty()) throw std::invalid_argument(m);
  SyncClient client(o);
  common::note(log, fmt::format("synchronising to {} ({}) at {} Hz{}", o.server.to_string(),
                                to_string(o.protocol), o.rate_hz,
                                o.emulation.enabled ? " with an emulated local clock" : ""));
  const std::atomic<bool> never{false};
  client.run(stop ? *stop : never);
  const auto s = client.stats();
  common::note(
      log, fmt::format(
               "stopped: {} sent, {} answered, {} lost, {} duplicates, {} unmatched, {} bad, "
               "{} upsets, {} wrong source, {} implausible (exchanges {}, skew {}, replies {}), "
               "{} kiss-o'-death; {}",
               s.sent, s.answered, s.lost, s.duplicates, s.unmatched, s.bad_packets, s.upsets,
               s.wrong_source, s.implausible_exchanges + s.implausible_skew + s.implausible_replies,
               s.implausible_exchanges, s.implausible_skew, s.implausible_replies, s.kiss_of_death,
               client.status_json()));
  return s;
}

MappingQueryResult query_mapping(const MappingQueryOptions& o) {
  MappingQueryResult r;
  if (!o.socket_path.empty()) {
    std::string request = "status\n";
    if (!o.to_server_s.empty()) {
      request = fmt::format("to_server {}\n", seconds_field(o.to_server_s, "to_server_s"));
    } else if (!o.to_local_s.empty()) {
      request = fmt::format("to_local {}\n", seconds_field(o.to_local_s, "to_local_s"));
    }
    std::string error;
    const auto reply = query_socket(o.socket_path, request, o.socket_timeout_ms, &error);
    if (!reply) throw std::runtime_error(error);
    r.from_socket = true;
    r.reply = *reply;
    return r;
  }
  const json j = mapping_json(o);
  r.json = j.dump();
  for (auto it = j.begin(); it != j.end(); ++it)
    r.text += fmt::format("{:>14}: {}\n", it.key(), it.value().dump());
  return r;
}

RestampResult restamp_csv(const RestampOptions& o) {
  std::ifstream ex = open_input(o.exchanges);
  const auto csv = cs::read_exchange_csv(ex, o.exchanges);
  if (!csv.ok) throw std::runtime_error(csv.error);
  std::vector<cs::Exchange> xs;
  for (const auto& r : csv.rows) xs.push_back(r.exchange);
  const auto mapping = cs::OfflineMapping::fit(xs);
  RestampResult result;
  result.exchanges = xs.size();
  for (const auto& s : mapping.segments()) result.segments_fitted += s.fitted;
  if (result.segments_fitted == 0)
    throw std::runtime_error(fmt::format("{}: no usable exchanges to fit a mapping", o.exchanges));
  std::ifstream in = open_input(o.input);
  common::AtomicFileWriter writer(o.out);
  Restamper restamper{o, mapping, writer.stream()};
  std::string line;
  while (std::getline(in, line)) restamper.line(line);
  if (in.bad()) throw std::runtime_error(fmt::format("{}: read error", o.input));
  if (!restamper.header)
    throw std::runtime_error(fmt::format("{}: empty file (no header)", o.input));
  writer.commit();
  result.rows = restamper.rows;
  return result;
}

std::string load_summary(const LoadOptions& o, const LoadReport& r) {
  return fmt::format(
      "{} clients x {} Hz for {} s: sent {}, answered {} ({:.3f} % unanswered), {:.0f} req/s; "
      "server turnaround p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us; RTT p50 {:.1f} us, p99 "
      "{:.1f} us\n",
      o.clients, o.rate_hz, o.duration_s, r.sent, r.answered, 100 * r.unanswered_fraction,
      r.achieved_rate_hz, r.turnaround_p50_ns / 1e3, r.turnaround_p99_ns / 1e3,
      r.turnaround_max_ns / 1e3, r.rtt_p50_ns / 1e3, r.rtt_p99_ns / 1e3);
}

}  // namespace chronoscan::net
