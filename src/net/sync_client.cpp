#include "chronoscan/net/sync_client.hpp"

#include <netinet/in.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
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
  if (!(max_skew_ppm > 0 && max_skew_ppm <= 1e6)) return "max_skew_ppm must lie in (0, 1e6]";
  if (!(step_threshold_s > 0) || !std::isfinite(step_threshold_s))
    return "step_threshold_s must be > 0";
  if (step_confirmations < 1 || step_confirmations > 100)
    return "step_confirmations must lie in [1, 100]";
  if (!(holdover_wander_ppm >= 0 && holdover_wander_ppm <= 1e4))
    return "holdover_wander_ppm must lie in [0, 1e4]";
  if (!(max_poll_interval_s >= 1.0 / rate_hz) || !std::isfinite(max_poll_interval_s))
    return "max_poll_interval_s must be finite and >= 1 / rate_hz";
  if (auto m = emulation.validate(); !m.empty()) return "emulation: " + m;
  if (auto m = estimator.validate(); !m.empty()) return "estimator: " + m;
  return {};
}

namespace {

std::int64_t raw_now() { return read_clock_ns(CLOCK_MONOTONIC_RAW); }

// The daemon shows readers it is alive at least this often (kWriterTimeoutNs is 2 s).
constexpr std::int64_t kHeartbeatNs = 200'000'000;

std::uint64_t cookie_key(NtpTimestamp t) {
  return (static_cast<std::uint64_t>(t.seconds) << 32) | t.fraction;
}

std::string seconds(std::int64_t ns) { return cs::format_seconds(ns); }

// The IPv4 address inside an IPv4-mapped IPv6 one (::ffff:a.b.c.d), else the endpoint.
Endpoint unmapped(const Endpoint& e) {
  if (e.family() != AF_INET6) return e;
  const auto& a6 = reinterpret_cast<const sockaddr_in6&>(e.addr);
  if (!IN6_IS_ADDR_V4MAPPED(&a6.sin6_addr)) return e;
  sockaddr_in a4{};
  a4.sin_family = AF_INET;
  a4.sin_port = a6.sin6_port;
  std::memcpy(&a4.sin_addr, &a6.sin6_addr.s6_addr[12], 4);
  return Endpoint::from_sockaddr(reinterpret_cast<const sockaddr*>(&a4), sizeof a4);
}

// Whether a datagram from `from` comes from the configured server: same address and port
// (and IPv6 scope), an IPv4-mapped form counting as the plain IPv4 address.
bool same_peer(const Endpoint& from, const Endpoint& server) {
  return from == server || unmapped(from) == unmapped(server);
}

// An NTP kiss code (RFC 5905 sec. 7.4): the reference id's four ASCII characters.
std::string kiss_code(std::uint32_t refid) {
  std::string code;
  for (int shift = 24; shift >= 0; shift -= 8) {
    const char c = static_cast<char>((refid >> shift) & 0xff);
    code += (c >= 0x20 && c < 0x7f) ? c : '?';
  }
  return code;
}

// Midpoints of an exchange: where the offset it implies is measured.
std::int64_t client_mid(const cs::Exchange& e) {
  return e.client_send.ns() + (e.client_recv - e.client_send).count() / 2;
}
std::int64_t server_mid(const cs::Exchange& e) {
  return e.server_recv.ns() + (e.server_send - e.server_recv).count() / 2;
}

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

  // Kiss-o'-death backoff (RFC 5905 sec. 7.4): the polling interval while a server asked
  // us to slow down (0 = none), and the good replies since it last changed.
  double backoff_interval_s = 0;
  int good_since_backoff = 0;
  std::int64_t last_send_raw = 0;
  std::int64_t next_send = 0;

  // Replies far from the model's prediction, held until step_confirmations agree.
  struct Candidate {
    cs::Exchange ex;
    std::int64_t true_server_ns;
  };
  std::vector<Candidate> candidates;

  // Outage: the server time of the last exchange before the latest gap (anchor of the
  // wander allowance) and of the first after it, while the estimate still rests on data
  // from before the gap.
  std::optional<cs::Exchange> last_used;
  std::optional<cs::ServerTime> gap_start, gap_end;
  // Whether a plausible skew has been measured (from two exchanges at least) since the
  // estimator last started from nothing: one exchange says nothing about the skew, so a
  // model resting on one alone is not published as valid. (After an upset TICSync+
  // bridges with the previous, established skew.)
  bool skew_established = false;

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
          opt.socket_path,
          [this] {
            MappingSnapshot s = current_snapshot();
            s.heartbeat_raw_ns = raw_now();  // the writer is this process, alive
            return s;
          },
          [this] { return local.now(); });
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
    snap.holdover_after_ns = holdover_after_ns();
    stats.poll_interval_s = 1.0 / opt.rate_hz;
    publish();
  }

  void event(const std::string& message, bool error) {
    if (error) {
      std::lock_guard<std::mutex> lock(mutex);
      stats.last_error = message;
    }
    if (opt.on_event) opt.on_event(message);
  }

  std::int64_t holdover_after_ns() const {
    const double poll = backoff_interval_s > 0 ? backoff_interval_s : 1.0 / opt.rate_hz;
    return std::max<std::int64_t>(
        1'000'000'000, static_cast<std::int64_t>((3 * poll + opt.request_timeout_s) * 1e9));
  }

  MappingSnapshot current_snapshot() const {
    std::lock_guard<std::mutex> lock(mutex);
    return snap;
  }

  void publish() {
    if (publisher) publisher->publish(snap);
  }

  double period_s(std::int64_t now) const {
    if (backoff_interval_s > 0) return backoff_interval_s;  // no fast start while asked to slow
    const bool fast = opt.fast_rate_hz > 0 && now < fast_until_raw;
    return 1.0 / (fast ? opt.fast_rate_hz : opt.rate_hz);
  }

  void set_backoff(double interval_s) {
    backoff_interval_s = interval_s <= 1.0 / opt.rate_hz ? 0 : interval_s;
    good_since_backoff = 0;
    // The next request waits for the new interval from the last one sent.
    const double poll = backoff_interval_s > 0 ? backoff_interval_s : 1.0 / opt.rate_hz;
    next_send = std::max(next_send, last_send_raw + static_cast<std::int64_t>(poll * 1e9));
    {
      std::lock_guard<std::mutex> lock(mutex);
      stats.poll_interval_s = poll;
      snap.holdover_after_ns = holdover_after_ns();
    }
    publish();
  }

  // RFC 5905 sec. 7.4. Only called for a kiss whose origin matched an outstanding request,
  // so an off-path forger (who cannot see our random cookie) cannot slow us down.
  void kiss(std::uint32_t refid) {
    count(&SyncClientStats::kiss_of_death);
    const std::string code = kiss_code(refid);
    if (code == "RATE") {
      // Double the interval (from the steady rate: no fast start), up to the maximum.
      const double now_poll = backoff_interval_s > 0 ? backoff_interval_s : 1.0 / opt.rate_hz;
      set_backoff(std::min(opt.max_poll_interval_s, 2 * now_poll));
      event("server " + opt.server.to_string() + " sent kiss-o'-death RATE: polling every " +
                std::to_string(backoff_interval_s) + " s",
            false);
    } else if (code == "DENY" || code == "RSTR") {
      // The server refuses us: poll only at the maximum interval, and say so.
      set_backoff(opt.max_poll_interval_s);
      event("server " + opt.server.to_string() + " sent kiss-o'-death " + code +
                " (access denied): polling every " + std::to_string(opt.max_poll_interval_s) + " s",
            true);
    }
    // Other codes: the reply is not used (RFC 5905: a kiss is never a time source).
  }

  // A good reply: after 8 in a row the backoff halves (back to the configured rate in
  // log2(max / base) such steps), so a transient rate limit does not slow us for good.
  void good_reply() {
    if (backoff_interval_s > 0 && ++good_since_backoff >= 8) set_backoff(backoff_interval_s / 2);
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
    last_send_raw = sent_raw;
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
    // Only the configured server's replies (an attacker elsewhere on the path, or a local
    // process, can otherwise answer to our port).
    if (!same_peer(d.from, opt.server)) return count(&SyncClientStats::wrong_source);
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
      if (p.packet.mode == 4 && p.packet.stratum == 0) {  // kiss-o'-death, cookie matched
        outstanding.erase(key);
        remember_answered(key);
        return kiss(p.packet.reference_id);
      }
      const auto times = check_ntp_reply(p.packet, p.packet.origin, rt);
      if (!times) return count(&SyncClientStats::bad_packets);
      ex = {cs::ClientTime::from_ns(it->second.t0_local_ns),
            cs::ServerTime::from_ns(times->t1_unix_ns), cs::ServerTime::from_ns(times->t2_unix_ns),
            t3};
    }
    outstanding.erase(key);
    remember_answered(key);
    consider(ex, true_server);
  }

  // The published bound: the estimator's, growing by the wander term beyond the last
  // exchange and, while the estimate still rests on data from before an outage, by the
  // frequency wander accumulated since the last exchange before it (the estimator's bound
  // assumes a constant skew across the gap, where no data could verify it).
  cs::ErrorBound published_bound() const {
    cs::ErrorBound b = estimator.error_bound();
    b.wander = opt.holdover_wander_ppm * 1e-6;
    if (b.available && gap_start) {
      b.offset_ns += gap_wander() * std::max(0.0, static_cast<double>((b.to - *gap_start).count()));
    }
    return b;
  }

  // The frequency change since the gap that the estimator could still have missed: the
  // wander allowance, or less once a window of the bank entirely after the gap (E_0
  // included, after a restart) has a smaller minimum detectable slope error (Table 8.1):
  // a larger change would have fired its upset test, and a prior skew that TICSync+
  // bridges with after a restart is dropped once it disagrees with E_0 by more.
  double gap_wander() const {
    double w = opt.holdover_wander_ppm * 1e-6;
    if (!gap_end) return w;
    const cs::ServerTime origin = estimator.frame().time_origin();
    for (std::size_t i = 0; i <= estimator.bank_size(); ++i) {
      const auto& m = estimator.member(i);
      if (m.n == 0 || origin + cs::Duration(m.first_t) < *gap_end) continue;
      if (const auto d = estimator.min_detectable_slope_error(i)) w = std::min(w, *d);
    }
    return w;
  }

  // The gap allowance ends once the largest window of the bank (w 2^(S-1) exchanges) is
  // half full of data from after the gap: every upset test then compares post-gap data.
  void update_gap_state() {
    if (!gap_end) return;
    const cs::ServerTime origin = estimator.frame().time_origin();
    const auto& big = estimator.member(estimator.bank_size());
    const bool verified = big.n >= (opt.estimator.min_window << (estimator.bank_size() - 1)) / 2 &&
                          origin + cs::Duration(big.first_t) >= *gap_end;
    if (verified) {
      gap_start.reset();
      gap_end.reset();
    }
  }

  // Checks an exchange before it reaches the estimator.
  void consider(const cs::Exchange& ex, std::int64_t true_server_ns) {
    // A server cannot send before it receives, nor spend longer on a request than the
    // whole exchange took (its clock at most max_skew faster than ours; 2 ns for NTP's
    // 2^-32 s rounding).
    const double max_skew = opt.max_skew_ppm * 1e-6;
    const double turnaround = static_cast<double>((ex.server_send - ex.server_recv).count());
    const double round_trip = static_cast<double>((ex.client_recv - ex.client_send).count());
    if (ex.server_send < ex.server_recv || turnaround > round_trip * (1 + max_skew) + 2) {
      return count(&SyncClientStats::implausible_exchanges);
    }
    // Only a model that could be published is a reference for the replies; an implausible
    // one is left to the skew check in use().
    const auto model = estimator.model();
    if (!model || !skew_established || !(std::fabs(model->skew) <= max_skew)) {
      candidates.clear();
      return use(ex, true_server_ns);
    }
    // The offset this reply implies against the model's prediction at the same instant.
    const cs::ServerTime predicted = model->to_server(cs::ClientTime::from_ns(client_mid(ex)));
    const double diff =
        static_cast<double>(cs::detail::saturating_sub(server_mid(ex), predicted.ns()));
    double bound = published_bound().at(predicted);
    if (!std::isfinite(bound)) bound = 0;
    const double threshold =
        std::max(opt.step_threshold_s * 1e9, 10 * (bound + 0.5 * std::max(0.0, round_trip)));
    if (std::fabs(diff) <= threshold) {
      candidates.clear();
      return use(ex, true_server_ns);
    }
    // Implausible: a step of the server's clock, or a bad reply. Hold it; a step is
    // believed once step_confirmations consecutive replies agree with each other.
    count(&SyncClientStats::implausible_replies);
    auto offset = [](const cs::Exchange& e) {
      return static_cast<double>(cs::detail::saturating_sub(server_mid(e), client_mid(e)));
    };
    if (!candidates.empty() && std::fabs(offset(ex) - offset(candidates.front().ex)) > threshold) {
      candidates.clear();
    }
    candidates.push_back({ex, true_server_ns});
    if (candidates.size() < opt.step_confirmations) {
      if (candidates.size() == 1) {
        event("reply from " + opt.server.to_string() + " " + std::to_string(1e-9 * diff) +
                  " s from the model's prediction: held until confirmed",
              true);
      }
      return;
    }
    count(&SyncClientStats::steps_confirmed);
    event("server " + opt.server.to_string() + " stepped by " + std::to_string(1e-9 * diff) +
              " s (confirmed by " + std::to_string(candidates.size()) + " replies)",
          false);
    // Fed in order to the same estimator: TICSync+ sees its hulls intersect (or, beyond
    // 73 years, its out-of-range limit) and restarts itself with the previous skew
    // (sec. 8.2.3), which a reset() here would throw away.
    std::vector<Candidate> step;
    step.swap(candidates);
    for (const Candidate& c : step) use(c.ex, c.true_server_ns);
  }

  void use(const cs::Exchange& ex, std::int64_t true_server_ns) {
    // An outage: no exchange used for longer than readers wait before holdover.
    if (last_used && (ex.client_recv - last_used->client_recv).count() > holdover_after_ns()) {
      count(&SyncClientStats::outages);
      if (!gap_start) gap_start = last_used->server_send;
      gap_end = ex.server_recv;
    }
    last_used = ex;
    const cs::UpdateResult r = estimator.update(ex);
    const bool upset = r.event == cs::SyncEvent::kReset || r.event == cs::SyncEvent::kSkewChange ||
                       r.event == cs::SyncEvent::kSmallReset;
    if (upset) fast_until_raw = raw_now() + static_cast<std::int64_t>(opt.fast_duration_s * 1e9);
    if (exchanges_log.is_open()) cs::write_exchange_csv_row(exchanges_log, ex);
    update_gap_state();
    auto model = estimator.model();
    // Physically impossible skew (a hostile or broken server): never published as valid;
    // once it is certain (beyond the skew's own bound, or E_0 has a full window behind
    // it) the estimator starts again.
    const double max_skew = opt.max_skew_ppm * 1e-6;
    bool plausible = true;
    if (model && !(std::fabs(model->skew) <= max_skew)) {
      plausible = false;
      const cs::ErrorBound b = estimator.error_bound();
      const double slope = b.available ? b.slope : std::numeric_limits<double>::infinity();
      if (std::fabs(model->skew) - slope > max_skew ||
          estimator.samples() >= opt.estimator.min_window) {
        char msg[160];
        std::snprintf(msg, sizeof msg,
                      "server %s implausible: skew %.6g PPM beyond the %.6g PPM limit; "
                      "estimate discarded",
                      opt.server.to_string().c_str(), model->skew * 1e6, opt.max_skew_ppm);
        count(&SyncClientStats::implausible_skew);
        event(msg, true);
        estimator.reset();
        candidates.clear();
        gap_start.reset();
        gap_end.reset();
        last_used.reset();
        model.reset();
      }
    }
    if (plausible && model && estimator.samples() >= 2) skew_established = true;
    if (!model) skew_established = false;
    if (plausible && r.accepted()) good_reply();
    if (estimates_log.is_open()) {
      estimates_log << seconds(ex.client_recv.ns()) << ',';
      if (model) {
        const cs::ServerTime s = model->to_server(ex.client_recv);
        const double bound = published_bound().at(s);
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
      snap.valid = model.has_value() && plausible && skew_established;
      if (model) snap.model = *model;
      snap.bound = published_bound();
      snap.status = snap.valid ? estimator.status() : cs::SyncStatus::kUnsynchronised;
      snap.holdover_after_ns = holdover_after_ns();
      snap.exchanges = estimator.stats().exchanges;
      snap.upsets = stats.upsets;
      snap.updated_local_ns = ex.client_recv.ns();
      ++snap.generation;
    }
    publish();
  }

  std::string status() const {
    MappingSnapshot s = current_snapshot();
    SyncClientStats st;
    {
      std::lock_guard<std::mutex> lock(mutex);
      st = stats;
    }
    const std::int64_t now_local = local.now().ns();
    double offset_s = NAN, bound_s = NAN;
    std::int64_t server_now = 0;
    if (s.valid) {
      const cs::ServerTime sv = s.model.to_server(cs::ClientTime::from_ns(now_local));
      server_now = sv.ns();
      offset_s = 1e-9 * static_cast<double>(
                            cs::offset_between(cs::ClientTime::from_ns(now_local), sv).count());
      bound_s = 1e-9 * s.bound.at(sv);
    }
    s.heartbeat_raw_ns = raw_now();  // this process is the writer: alive
    const cs::SyncStatus status = effective_status(s, now_local, s.heartbeat_raw_ns);
    auto num = [](double v) {
      char b[40];
      if (!std::isfinite(v)) return std::string("null");
      std::snprintf(b, sizeof b, "%.9g", v);
      return std::string(b);
    };
    // The error message as a JSON string (it quotes nothing but addresses and numbers,
    // but escape anyway).
    std::string err = "\"";
    for (const char c : st.last_error) {
      if (c == '"' || c == '\\') err += '\\';
      err += (static_cast<unsigned char>(c) < 0x20) ? ' ' : c;
    }
    err += '"';
    char buf2[2048];
    std::snprintf(
        buf2, sizeof buf2,
        "{\"status\":\"%s\",\"valid\":%s,\"server\":\"%s\",\"protocol\":\"%s\","
        "\"client_id\":%u,\"exchanges\":%" PRIu64 ",\"sent\":%" PRIu64 ",\"answered\":%" PRIu64
        ",\"lost\":%" PRIu64 ",\"duplicates\":%" PRIu64 ",\"unmatched\":%" PRIu64
        ",\"bad_packets\":%" PRIu64 ",\"rejected\":%" PRIu64 ",\"upsets\":%" PRIu64
        ",\"wrong_source\":%" PRIu64 ",\"implausible_exchanges\":%" PRIu64
        ",\"implausible_skew\":%" PRIu64 ",\"implausible_replies\":%" PRIu64
        ",\"steps_confirmed\":%" PRIu64 ",\"kiss_of_death\":%" PRIu64 ",\"outages\":%" PRIu64
        ",\"poll_interval_s\":%s,\"last_error\":%s"
        ",\"skew\":%s,\"offset_s\":%s,\"error_bound_s\":%s,\"local_now_ns\":%" PRId64
        ",\"server_now_ns\":%" PRId64 ",\"updated_local_ns\":%" PRId64 ",\"uptime_s\":%.3f}",
        std::string(cs::to_string(status)).c_str(), s.valid ? "true" : "false",
        opt.server.to_string().c_str(), opt.protocol == SyncProtocol::kNtp ? "ntp" : "native",
        opt.client_id, s.exchanges, st.sent, st.answered, st.lost, st.duplicates, st.unmatched,
        st.bad_packets, st.rejected, st.upsets, st.wrong_source, st.implausible_exchanges,
        st.implausible_skew, st.implausible_replies, st.steps_confirmed, st.kiss_of_death,
        st.outages, num(st.poll_interval_s).c_str(), err.c_str(),
        s.valid ? num(s.model.skew).c_str() : "null", num(offset_s).c_str(), num(bound_s).c_str(),
        now_local, server_now, s.updated_local_ns,
        1e-9 * static_cast<double>(raw_now() - start_raw));
    return buf2;
  }

  void run(const std::atomic<bool>& stop) {
    start_raw = raw_now();
    fast_until_raw = start_raw + static_cast<std::int64_t>(opt.fast_duration_s * 1e9);
    next_send = start_raw;
    std::int64_t next_status = start_raw;
    std::int64_t next_heartbeat = start_raw;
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
      if (now >= next_heartbeat) {  // readers tell a live writer from a dead one by this
        if (publisher) publisher->heartbeat();
        next_heartbeat = now + kHeartbeatNs;
      }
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
      const std::int64_t wake = std::min({next_send, next_status, next_heartbeat, end});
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

std::int64_t SyncClient::holdover_after_ns() const {
  return impl_->current_snapshot().holdover_after_ns;
}

}  // namespace chronoscan::net
