#include "chronoscan/net/sync_client.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/query_socket.hpp"
#include "chronoscan/net/udp_socket.hpp"
#include "chronoscan/sync/exchange_csv.hpp"

namespace chronoscan::net {

namespace cs = chronoscan::sync;

std::string SyncClientOptions::validate() const {
  if (server.len == 0) return "no server address";
  if (!(rate_hz > 0) || !std::isfinite(rate_hz) || rate_hz > 10000)
    return "rate_hz must lie in (0, 10000]";
  if (fast_rate_hz < 0 || fast_rate_hz > 10000 || !std::isfinite(fast_rate_hz))
    return "fast_rate_hz must lie in [0, 10000]";
  if (fast_duration_s < 0 || duration_s < 0) return "durations must be >= 0";
  if (!(request_timeout_s > 0)) return "request_timeout_s must be > 0";
  if (protocol == SyncProtocol::kNtp && key)
    return "authentication is for the native protocol only";
  if (auto m = emulation.validate(); !m.empty()) return "emulation: " + m;
  if (auto m = estimator.validate(); !m.empty()) return "estimator: " + m;
  return {};
}

namespace {

std::int64_t raw_now() { return read_clock_ns(CLOCK_MONOTONIC_RAW); }

std::uint64_t cookie_key(NtpTimestamp t) {
  return (static_cast<std::uint64_t>(t.seconds) << 32) | t.fraction;
}

std::string seconds(std::int64_t ns) { return cs::format_seconds(ns); }

std::string seconds_or_empty(double ns) {
  if (!std::isfinite(ns)) return {};
  return cs::format_seconds(cs::detail::saturating_round(std::ceil(ns)));
}

}  // namespace

struct SyncClient::Impl {
  SyncClientOptions opt;
  LocalClock local;
  clockid_t truth_clock;
  UdpSocket sock;
  std::unique_ptr<MappingPublisher> publisher;
  std::unique_ptr<QueryServer> query;
  std::ofstream exchanges_log, estimates_log;
  cs::TicSyncPlus estimator;

  struct Outstanding {
    std::int64_t t0_local_ns;
    std::int64_t sent_raw_ns;
    std::uint64_t nonce;
  };
  std::unordered_map<std::uint64_t, Outstanding> outstanding;  // by sequence or NTP cookie
  std::unordered_set<std::uint64_t> answered;                  // recent, to tell duplicates
  std::deque<std::uint64_t> answered_order;
  // Sequences start from the realtime clock so that a restarted daemon keeps increasing
  // them (an authenticated server's replay window remembers the highest it has seen).
  std::uint64_t next_sequence = static_cast<std::uint64_t>(read_clock_ns(CLOCK_REALTIME));

  mutable std::mutex mutex;  // stats and snapshot, read from other threads
  SyncClientStats stats;
  MappingSnapshot snap;
  std::int64_t start_raw = 0;
  std::int64_t fast_until_raw = 0;

  std::uint8_t buf[2048];
  std::uint8_t out[128];

  explicit Impl(const SyncClientOptions& o)
      : opt(o),
        local(o.emulation),
        truth_clock(clock_id(o.truth_clock)),
        sock(UdpSocket::unbound(o.server.family())),
        estimator(o.estimator) {
    if (opt.client_id == 0) opt.client_id = static_cast<std::uint32_t>(random_u64() | 1u);
    sock.set_nonblocking(true);
    sock.enable_kernel_timestamps();
    sock.set_receive_buffer(1 << 20);
    if (!opt.shm_name.empty()) publisher = std::make_unique<MappingPublisher>(opt.shm_name);
    if (!opt.socket_path.empty()) {
      query = std::make_unique<QueryServer>(
          opt.socket_path, [this] { return current_snapshot(); }, [this] { return local.now(); });
    }
    if (!opt.log_exchanges.empty()) {
      exchanges_log.open(opt.log_exchanges, std::ios::out | std::ios::trunc);
      if (!exchanges_log) throw std::runtime_error("cannot write " + opt.log_exchanges);
      cs::write_exchange_csv_header(exchanges_log);
    }
    if (!opt.log_estimates.empty()) {
      estimates_log.open(opt.log_estimates, std::ios::out | std::ios::trunc);
      if (!estimates_log) throw std::runtime_error("cannot write " + opt.log_estimates);
      estimates_log << "local_time,server_time,error_bound,offset,skew,event";
      if (opt.emulation.enabled) estimates_log << ",true_server_time";
      estimates_log << '\n';
    }
    snap.local_clock = local.emulation();
    publish();
  }

  MappingSnapshot current_snapshot() const {
    std::lock_guard<std::mutex> lock(mutex);
    return snap;
  }

  void publish() {
    if (publisher) publisher->publish(snap);
  }

  double period_s(std::int64_t now) const {
    const bool fast = opt.fast_rate_hz > 0 && now < fast_until_raw;
    return 1.0 / (fast ? opt.fast_rate_hz : opt.rate_hz);
  }

  void send_request() {
    const std::uint64_t seq = next_sequence++;
    std::size_t n = 0;
    std::uint64_t key = seq;
    const std::uint64_t nonce = opt.key ? random_u64() : 0;
    NtpTimestamp cookie{};
    if (opt.protocol == SyncProtocol::kNtp) {
      const std::uint64_t r = random_u64();
      cookie = NtpTimestamp{static_cast<std::uint32_t>(r >> 32), static_cast<std::uint32_t>(r)};
      key = cookie_key(cookie);
      n = encode_ntp(make_ntp_request(cookie), out, sizeof out);
    }
    // t0 is read as late as possible before the datagram leaves.
    const std::int64_t t0 = local.now().ns();
    if (opt.protocol == SyncProtocol::kNative) {
      NativePacket p;
      p.type = NativeType::kRequest;
      p.client_id = opt.client_id;
      p.sequence = seq;
      p.t0 = t0;
      p.nonce = nonce;
      n = encode_native(p, opt.key ? &*opt.key : nullptr, out, sizeof out);
    }
    const std::int64_t sent_raw = raw_now();
    if (!sock.send_to(out, n, opt.server)) {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.send_failures;
      return;
    }
    outstanding[key] = Outstanding{t0, sent_raw, nonce};
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.sent;
  }

  void remember_answered(std::uint64_t key) {
    answered.insert(key);
    answered_order.push_back(key);
    if (answered_order.size() > 4096) {
      answered.erase(answered_order.front());
      answered_order.pop_front();
    }
  }

  void expire(std::int64_t now) {
    const auto timeout = static_cast<std::int64_t>(opt.request_timeout_s * 1e9);
    for (auto it = outstanding.begin(); it != outstanding.end();) {
      if (now - it->second.sent_raw_ns > timeout) {
        remember_answered(it->first);  // a late reply is then a duplicate, not news
        it = outstanding.erase(it);
        std::lock_guard<std::mutex> lock(mutex);
        ++stats.lost;
      } else {
        ++it;
      }
    }
  }

  void count(std::uint64_t SyncClientStats::*field) {
    std::lock_guard<std::mutex> lock(mutex);
    ++(stats.*field);
  }

  void handle(const Datagram& d) {
    // The local reading and the true server reading at the instant of arrival: the
    // kernel's CLOCK_REALTIME stamp, moved onto the other clocks by the time since.
    const std::int64_t rt = read_clock_ns(CLOCK_REALTIME);
    const std::int64_t raw = raw_now();
    const std::int64_t truth_now = read_clock_ns(truth_clock);
    const std::int64_t since =
        d.kernel_timestamp ? std::max<std::int64_t>(0, rt - d.kernel_realtime_ns) : 0;
    const cs::ClientTime t3 = local.from_raw(raw - since);
    const std::int64_t true_server = truth_clock == CLOCK_REALTIME && d.kernel_timestamp
                                         ? d.kernel_realtime_ns
                                         : truth_now - since;
    if (d.truncated) return count(&SyncClientStats::bad_packets);

    cs::Exchange ex;
    std::uint64_t key = 0;
    if (opt.protocol == SyncProtocol::kNative) {
      const ParsedNative p = parse_native(buf, d.size, opt.key ? &*opt.key : nullptr);
      if (!p.ok() || p.packet.type != NativeType::kResponse ||
          p.packet.client_id != opt.client_id) {
        return count(&SyncClientStats::bad_packets);
      }
      key = p.packet.sequence;
      const auto it = outstanding.find(key);
      if (it == outstanding.end()) {
        return count(answered.count(key) ? &SyncClientStats::duplicates
                                         : &SyncClientStats::unmatched);
      }
      if ((opt.key && p.packet.nonce != it->second.nonce) ||
          p.packet.t0 != it->second.t0_local_ns) {
        return count(&SyncClientStats::bad_packets);  // a replayed or forged reply
      }
      ex = {cs::ClientTime::from_ns(it->second.t0_local_ns), cs::ServerTime::from_ns(p.packet.t1),
            cs::ServerTime::from_ns(p.packet.t2), t3};
    } else {
      const ParsedNtp p = parse_ntp(buf, d.size);
      if (!p.ok()) return count(&SyncClientStats::bad_packets);
      key = cookie_key(p.packet.origin);
      const auto it = outstanding.find(key);
      if (it == outstanding.end()) {
        return count(answered.count(key) ? &SyncClientStats::duplicates
                                         : &SyncClientStats::unmatched);
      }
      const auto times = check_ntp_reply(p.packet, p.packet.origin, rt);
      if (!times) return count(&SyncClientStats::bad_packets);
      ex = {cs::ClientTime::from_ns(it->second.t0_local_ns),
            cs::ServerTime::from_ns(times->t1_unix_ns), cs::ServerTime::from_ns(times->t2_unix_ns),
            t3};
    }
    outstanding.erase(key);
    remember_answered(key);
    use(ex, true_server);
  }

  void use(const cs::Exchange& ex, std::int64_t true_server_ns) {
    const cs::UpdateResult r = estimator.update(ex);
    const bool upset = r.event == cs::SyncEvent::kReset || r.event == cs::SyncEvent::kSkewChange ||
                       r.event == cs::SyncEvent::kSmallReset;
    if (upset) fast_until_raw = raw_now() + static_cast<std::int64_t>(opt.fast_duration_s * 1e9);
    if (exchanges_log.is_open()) cs::write_exchange_csv_row(exchanges_log, ex);
    const auto model = estimator.model();
    if (estimates_log.is_open()) {
      estimates_log << seconds(ex.client_recv.ns()) << ',';
      if (model) {
        const cs::ServerTime s = model->to_server(ex.client_recv);
        const double bound = estimator.error_bound().at(s);
        estimates_log << seconds(s.ns()) << ',' << seconds_or_empty(bound) << ','
                      << seconds(cs::offset_between(ex.client_recv, s).count()) << ',';
        char skew[32];
        std::snprintf(skew, sizeof skew, "%.12e", model->skew);
        estimates_log << skew;
      } else {
        estimates_log << ",,,";
      }
      estimates_log << ',' << cs::to_string(r.event);
      if (opt.emulation.enabled) estimates_log << ',' << seconds(true_server_ns);
      estimates_log << '\n';
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++stats.answered;
      if (!r.accepted()) ++stats.rejected;
      if (upset) ++stats.upsets;
      snap.valid = model.has_value();
      if (model) snap.model = *model;
      snap.bound = estimator.error_bound();
      snap.status = estimator.status();
      snap.exchanges = estimator.stats().exchanges;
      snap.upsets = stats.upsets;
      snap.updated_local_ns = ex.client_recv.ns();
      ++snap.generation;
    }
    publish();
  }

  std::string status() const {
    const MappingSnapshot s = current_snapshot();
    SyncClientStats st;
    {
      std::lock_guard<std::mutex> lock(mutex);
      st = stats;
    }
    const std::int64_t now_local = local.now().ns();
    char buf2[1536];
    double offset_s = NAN, bound_s = NAN;
    std::int64_t server_now = 0;
    if (s.valid) {
      const cs::ServerTime sv = s.model.to_server(cs::ClientTime::from_ns(now_local));
      server_now = sv.ns();
      offset_s = 1e-9 * static_cast<double>(
                            cs::offset_between(cs::ClientTime::from_ns(now_local), sv).count());
      bound_s = 1e-9 * s.bound.at(sv);
    }
    auto num = [](double v) {
      char b[40];
      if (!std::isfinite(v)) return std::string("null");
      std::snprintf(b, sizeof b, "%.9g", v);
      return std::string(b);
    };
    std::snprintf(
        buf2, sizeof buf2,
        "{\"status\":\"%s\",\"valid\":%s,\"server\":\"%s\",\"protocol\":\"%s\","
        "\"client_id\":%u,\"exchanges\":%" PRIu64 ",\"sent\":%" PRIu64 ",\"answered\":%" PRIu64
        ",\"lost\":%" PRIu64 ",\"duplicates\":%" PRIu64 ",\"unmatched\":%" PRIu64
        ",\"bad_packets\":%" PRIu64 ",\"rejected\":%" PRIu64 ",\"upsets\":%" PRIu64
        ",\"skew\":%s,\"offset_s\":%s,\"error_bound_s\":%s,\"local_now_ns\":%" PRId64
        ",\"server_now_ns\":%" PRId64 ",\"updated_local_ns\":%" PRId64 ",\"uptime_s\":%.3f}",
        std::string(cs::to_string(s.status)).c_str(), s.valid ? "true" : "false",
        opt.server.to_string().c_str(), opt.protocol == SyncProtocol::kNtp ? "ntp" : "native",
        opt.client_id, s.exchanges, st.sent, st.answered, st.lost, st.duplicates, st.unmatched,
        st.bad_packets, st.rejected, st.upsets, s.valid ? num(s.model.skew).c_str() : "null",
        num(offset_s).c_str(), num(bound_s).c_str(), now_local, server_now, s.updated_local_ns,
        1e-9 * static_cast<double>(raw_now() - start_raw));
    return buf2;
  }

  void run(const std::atomic<bool>& stop) {
    start_raw = raw_now();
    fast_until_raw = start_raw + static_cast<std::int64_t>(opt.fast_duration_s * 1e9);
    std::int64_t next_send = start_raw;
    std::int64_t next_status = start_raw;
    const auto end = opt.duration_s > 0
                         ? start_raw + static_cast<std::int64_t>(opt.duration_s * 1e9)
                         : std::numeric_limits<std::int64_t>::max();
    std::vector<int> fds = {sock.fd()};
    if (query) fds.push_back(query->fd());
    while (!stop.load(std::memory_order_relaxed)) {
      std::int64_t now = raw_now();
      if (now >= end) break;
      if (now >= next_send) {
        send_request();
        next_send += static_cast<std::int64_t>(period_s(now) * 1e9);
        if (next_send < now) next_send = now + static_cast<std::int64_t>(period_s(now) * 1e9);
      }
      expire(now);
      if (now >= next_status) {
        if (!opt.status_json.empty()) {
          try {
            common::write_file_atomically(opt.status_json, status() + "\n");
          } catch (const std::exception&) {
            // keep serving time; the next attempt may succeed
          }
        }
        if (exchanges_log.is_open()) exchanges_log.flush();
        if (estimates_log.is_open()) estimates_log.flush();
        next_status = now + 1'000'000'000;
      }
      now = raw_now();
      const std::int64_t wake = std::min({next_send, next_status, end});
      const auto ready = wait_readable(
          fds, std::max<std::int64_t>(0, std::min<std::int64_t>(wake - now, 100'000'000)));
      for (std::size_t i : ready) {
        if (i == 0) {
          for (int k = 0; k < 256; ++k) {
            const auto d = sock.receive(buf, sizeof buf);
            if (!d) break;
            handle(*d);
          }
        } else if (query) {
          query->handle();
        }
      }
    }
    if (!opt.status_json.empty()) {
      try {
        common::write_file_atomically(opt.status_json, status() + "\n");
      } catch (const std::exception&) {
      }
    }
    if (exchanges_log.is_open()) exchanges_log.flush();
    if (estimates_log.is_open()) estimates_log.flush();
  }
};

SyncClient::SyncClient(const SyncClientOptions& options) {
  if (auto m = options.validate(); !m.empty())
    throw std::invalid_argument("SyncClientOptions: " + m);
  impl_ = std::make_unique<Impl>(options);
}

SyncClient::~SyncClient() = default;

void SyncClient::run(const std::atomic<bool>& stop) { impl_->run(stop); }

SyncClientStats SyncClient::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

MappingSnapshot SyncClient::snapshot() const { return impl_->current_snapshot(); }

std::string SyncClient::status_json() const { return impl_->status(); }

}  // namespace chronoscan::net
