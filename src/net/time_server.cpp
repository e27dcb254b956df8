#include "chronoscan/net/time_server.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <list>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/replay_state.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {

std::string TimeServerOptions::validate() const {
  if (listen.empty()) return "no listen address";
  if (answer_ntp && clock != ServerClockKind::kRealtime) {
    return "NTP needs the realtime (UTC) clock; use --no-ntp with other clocks";
  }
  if (max_tracked_clients == 0) return "max_tracked_clients must be >= 1";
  if (ntp_require_auth && !ntp_keys) return "ntp_require_auth needs ntp_keys";
  if (!replay_state_path.empty() && !key) {
    return "replay_state_path needs a key (replay protection is for authenticated requests)";
  }
  if (auto m = rate_limit.validate(); !m.empty()) return "rate_limit: " + m;
  return {};
}

namespace {

// Turnaround histogram: 1 us bins up to 100 ms.
constexpr std::size_t kBins = 100000;

std::string json_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

struct TimeServer::Impl {
  TimeServerOptions opt;
  clockid_t clock;
  std::vector<UdpSocket> sockets;
  std::vector<int> fds;
  mutable std::mutex mutex;  // guards stats, clients, histogram (read by other threads)
  ServerStats stats;
  std::vector<std::uint32_t> histogram = std::vector<std::uint32_t>(kBins + 1);
  double turnaround_max = 0;
  // Per-client statistics, most recently seen last (LRU eviction beyond the limit).
  struct ClientKey {
    bool ntp;
    std::uint32_t id;
    std::string address;
    bool operator==(const ClientKey& o) const {
      return ntp == o.ntp && id == o.id && address == o.address;
    }
  };
  struct KeyHash {
    std::size_t operator()(const ClientKey& k) const {
      return std::hash<std::string>()(k.address) ^ (static_cast<std::size_t>(k.id) << 1) ^ k.ntp;
    }
  };
  std::list<ClientRecord> lru;
  std::unordered_map<ClientKey, std::list<ClientRecord>::iterator, KeyHash> by_key;
  // Replay windows per authenticated client id, with floors restored from the state file.
  std::unique_ptr<ReplayTable> replay;
  std::int64_t last_replay_save_ns = 0;  // CLOCK_MONOTONIC
  std::string replay_save_error;         // the latest failure, for status_json
  std::unique_ptr<RateLimiter> limiter;  // per-address rate limit (rate_limiter.hpp)

  std::uint8_t buf[2048];
  std::uint8_t out[128];
  // recvmmsg batches (poll_once): each datagram is copied to buf before it is answered.
  std::vector<std::uint8_t> batch = std::vector<std::uint8_t>(UdpSocket::kMaxBatch * sizeof buf);
  Datagram batch_datagrams[UdpSocket::kMaxBatch];

  ClientRecord& record(bool ntp, std::uint32_t id, const Endpoint& from) {
    // NTP clients are known by address; native clients by id (addresses may change).
    ClientKey k{ntp, ntp ? 0u : id, ntp ? from.to_string() : std::string()};
    auto it = by_key.find(k);
    if (it != by_key.end()) {
      lru.splice(lru.end(), lru, it->second);
      return *it->second;
    }
    if (lru.size() >= opt.max_tracked_clients) {
      const ClientRecord& old = lru.front();
      by_key.erase(
          ClientKey{old.ntp, old.ntp ? 0u : old.client_id, old.ntp ? old.address : std::string()});
      lru.pop_front();
    }
    ++stats.clients;
    lru.push_back(ClientRecord{from.to_string(), ntp ? 0u : id, ntp, 0, 0, 0});
    by_key.emplace(k, std::prev(lru.end()));
    return lru.back();
  }

  void note_turnaround(std::int64_t ns) {
    const std::size_t bin =
        ns <= 0 ? 0 : std::min<std::size_t>(static_cast<std::size_t>(ns / 1000), kBins);
    ++histogram[bin];
    turnaround_max = std::max(turnaround_max, static_cast<double>(ns));
  }

  // The server reading at the instant the kernel stamped the datagram: the elapsed time
  // since then, measured on CLOCK_REALTIME, is taken off the served clock now.
  std::int64_t arrival_time(const Datagram& d) {
    const std::int64_t now = read_clock_ns(clock);
    if (!d.kernel_timestamp) return now;
    ++stats.kernel_timestamps;
    if (clock == CLOCK_REALTIME) return d.kernel_realtime_ns;
    const std::int64_t elapsed = read_clock_ns(CLOCK_REALTIME) - d.kernel_realtime_ns;
    return now - std::max<std::int64_t>(0, elapsed);
  }

  // ---- the request path: admit source -> classify -> native / NTP handler -> send ----

  /// Stage 1: a reply to a port-0 or non-unicast source could not be sent (sendto fails
  /// with EINVAL/EACCES) or would be a reflection towards a broadcast or multicast group,
  /// so such datagrams are dropped before anything else is done with them.
  bool admit_source(const Datagram& d) {
    if (is_unicast_source(d.from)) return true;
    ++stats.dropped_bad_source;
    return false;
  }

  /// Stage 2, before any parsing: the access list, then the per-address rate limit (so a
  /// denied flooder does not take rate-limit entries from others).
  bool admit_policy(const Datagram& d) {
    if (!opt.access.empty() && !opt.access.permits(d.from)) {
      ++stats.dropped_denied;
      return false;
    }
    if (!opt.rate_limit.enabled) return true;
    const RateDecision r = limiter->check(d.from, read_clock_ns(CLOCK_MONOTONIC));
    if (r == RateDecision::kLimited) {
      ++stats.dropped_rate_limited;
      return false;
    }
    if (r == RateDecision::kLeaked) ++stats.leaked;
    return true;
  }

  /// The last stage of both handlers: a per-datagram send error is counted, never thrown.
  bool send_reply(UdpSocket& sock, const std::uint8_t* data, std::size_t size, const Endpoint& to) {
    int err = 0;
    if (sock.send_to(data, size, to, &err)) return true;
    ++stats.send_failures;
    if (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS || err == ENOMEM) {
      ++stats.send_failures_no_buffer;
    } else {
      ++stats.send_failures_refused;
    }
    stats.last_send_errno = err;
    return false;
  }

  void answer_native(UdpSocket& sock, const Datagram& d, std::int64_t t1) {
    const Key* key = opt.key ? &*opt.key : nullptr;
    const ParsedNative p = parse_native(buf, d.size, key);
    switch (p.error) {
      case PacketError::kNone:
        break;
      case PacketError::kUnauthenticated:
      case PacketError::kNoKey:
        ++stats.dropped_unauthenticated;
        return;
      case PacketError::kWrongKeyId:
      case PacketError::kBadTag:
        ++stats.dropped_bad_tag;
        return;
      default:
        ++stats.dropped_malformed;
        return;
    }
    if (p.packet.type != NativeType::kRequest) {
      ++stats.dropped_not_request;
      return;
    }
    ClientRecord& rec = record(false, p.packet.client_id, d.from);
    rec.address = d.from.to_string();
    rec.last_seen_server_ns = t1;
    ++rec.requests;
    if (key && !replay->accept(p.packet.client_id, p.packet.sequence)) {
      ++stats.dropped_replay;
      ++rec.dropped;
      return;
    }
    NativePacket r = p.packet;
    r.type = NativeType::kResponse;
    r.t1 = t1;
    r.t3 = 0;
    r.t2 = read_clock_ns(clock);
    const std::size_t n = encode_native(r, key, out, sizeof out);
    if (!send_reply(sock, out, n, d.from)) return;
    ++stats.answered_native;
    note_turnaround(r.t2 - r.t1);
  }

  void answer_ntp(UdpSocket& sock, const Datagram& d, std::int64_t t1) {
    if (!opt.answer_ntp) {
      ++stats.dropped_malformed;
      return;
    }
    const ParsedNtp q = parse_ntp(buf, d.size);
    if (!q.ok()) {
      ++stats.dropped_malformed;
      return;
    }
    ClientRecord& rec = record(true, 0, d.from);
    rec.last_seen_server_ns = t1;
    ++rec.requests;
    // Symmetric-key authentication (RFC 5905 sec. 7.3/9.2, chrony-compatible: ntp_auth.hpp).
    const NtpKey* mac_key = nullptr;
    if (opt.ntp_keys) {
      std::uint32_t key_id = 0;
      const NtpAuthResult auth =
          opt.ntp_keys->verify(buf, d.size, q.mac_offset, q.packet.version, &key_id);
      if (auth == NtpAuthResult::kNoMac && opt.ntp_require_auth) {
        ++stats.dropped_ntp_unauthenticated;
        ++rec.dropped;
        return;
      }
      if (auth == NtpAuthResult::kUnknownKey || auth == NtpAuthResult::kBadMac) {
        ++stats.dropped_ntp_bad_mac;
        ++rec.dropped;
        return;
      }
      if (auth == NtpAuthResult::kOk) mac_key = opt.ntp_keys->find(key_id);
    }
    NtpServerParams params = opt.ntp;
    params.reference_unix_ns = t1;  // a server of its own clock: "synchronised now"
    const std::int64_t t2 = read_clock_ns(clock);
    const auto reply = make_ntp_reply(q.packet, t1, t2, params);
    if (!reply) {
      ++stats.dropped_not_request;
      ++rec.dropped;
      return;
    }
    std::size_t n = encode_ntp(*reply, out, sizeof out);
    // With the request's key and version: no longer than the request (<= 48 + 68 bytes).
    if (mac_key) n = append_ntp_mac(*mac_key, reply->version, out, n, sizeof out);
    if (!send_reply(sock, out, n, d.from)) return;
    ++stats.answered_ntp;
    if (mac_key) ++stats.answered_ntp_authenticated;
    note_turnaround(t2 - t1);
  }

  void answer(UdpSocket& sock, const Datagram& d) {
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.received;
    if (!admit_source(d)) return;
    if (!admit_policy(d)) return;
    const std::int64_t t1 = arrival_time(d);
    if (d.truncated) {
      ++stats.dropped_truncated;
      return;
    }
    if (looks_native(buf, d.size)) {
      answer_native(sock, d, t1);
    } else {
      answer_ntp(sock, d, t1);
    }
  }

  /// Writes the replay table if it changed. The snapshot is taken under the lock and
  /// written outside it, so readers of the statistics are not held up by the fsync.
  void save_replay_state() {
    if (opt.replay_state_path.empty()) return;
    std::string text;
    {
      std::lock_guard<std::mutex> lock(mutex);
      last_replay_save_ns = read_clock_ns(CLOCK_MONOTONIC);
      if (!replay->dirty()) return;
      text = format_replay_state(replay->entries());
      replay->clear_dirty();
    }
    try {
      common::write_file_atomically(opt.replay_state_path, text);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex);
      replay->mark_dirty();
      ++stats.replay_state_save_failures;
      replay_save_error = e.what();
      throw;
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.replay_state_saves;
    replay_save_error.clear();
  }

  /// From poll_once: about once a second, never throwing (the failure is counted).
  void maybe_save_replay_state() {
    if (opt.replay_state_path.empty()) return;
    if (read_clock_ns(CLOCK_MONOTONIC) - last_replay_save_ns < 1'000'000'000) return;
    try {
      save_replay_state();
    } catch (const std::exception&) {
      // Counted and kept in replay_save_error; retried a second later.
    }
  }

  double percentile(double q) const {
    std::uint64_t total = 0;
    for (auto c : histogram) total += c;
    if (total == 0) return 0;
    const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
    std::uint64_t run = 0;
    for (std::size_t b = 0; b < histogram.size(); ++b) {
      run += histogram[b];
      if (run >= target) return static_cast<double>(b + 1) * 1000.0;  // upper edge of the bin
    }
    return static_cast<double>(kBins) * 1000.0;
  }
};

TimeServer::TimeServer(const TimeServerOptions& options) : impl_(std::make_unique<Impl>()) {
  if (auto m = options.validate(); !m.empty())
    throw std::invalid_argument("TimeServerOptions: " + m);
  impl_->opt = options;
  impl_->clock = clock_id(options.clock);
  impl_->replay = std::make_unique<ReplayTable>(options.max_tracked_clients);
  impl_->limiter = std::make_unique<RateLimiter>(options.rate_limit);
  if (!options.replay_state_path.empty()) {
    if (!load_replay_state(options.replay_state_path, options.max_tracked_clients,
                           *impl_->replay)) {
      // A first start: create the file now, so an unwritable place fails here, not later.
      common::write_file_atomically(options.replay_state_path, format_replay_state({}));
    }
    impl_->last_replay_save_ns = read_clock_ns(CLOCK_MONOTONIC);
  }
  for (const Endpoint& e : options.listen) {
    UdpSocket s = UdpSocket::bind(e);
    s.set_nonblocking(true);
    s.enable_kernel_timestamps();
    s.set_receive_buffer(4 << 20);
    impl_->fds.push_back(s.fd());
    impl_->sockets.push_back(std::move(s));
  }
}

TimeServer::~TimeServer() {
  try {
    impl_->save_replay_state();
  } catch (const std::exception&) {
    // A destructor cannot report it; run() and save_replay_state() do.
  }
}

std::vector<Endpoint> TimeServer::endpoints() const {
  std::vector<Endpoint> out;
  for (const auto& s : impl_->sockets) out.push_back(s.local_endpoint());
  return out;
}

void TimeServer::poll_once(std::int64_t timeout_ns) {
  const auto ready = wait_readable(impl_->fds, timeout_ns);
  for (std::size_t i : ready) {
    UdpSocket& s = impl_->sockets[i];
    // Drain the socket (up to 256 datagrams), one recvmmsg call per batch of 64: under a
    // flood the system call, not the answer, is most of a datagram's cost.
    for (int k = 0; k < 4; ++k) {
      const std::size_t n = s.receive_many(impl_->batch.data(), sizeof impl_->buf,
                                           impl_->batch_datagrams, UdpSocket::kMaxBatch);
      for (std::size_t j = 0; j < n; ++j) {
        std::memcpy(impl_->buf, impl_->batch.data() + j * sizeof impl_->buf,
                    impl_->batch_datagrams[j].size);
        impl_->answer(s, impl_->batch_datagrams[j]);
      }
      if (n < UdpSocket::kMaxBatch) break;
    }
  }
  impl_->maybe_save_replay_state();
}

void TimeServer::save_replay_state() { impl_->save_replay_state(); }

void TimeServer::run(const std::atomic<bool>& stop) {
  while (!stop.load(std::memory_order_relaxed)) poll_once(100'000'000);
  impl_->save_replay_state();
}

ServerStats TimeServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ServerStats s = impl_->stats;
  s.rate_limit_evicted = impl_->limiter->stats().evicted;
  s.turnaround_p50_ns = impl_->percentile(0.50);
  s.turnaround_p99_ns = impl_->percentile(0.99);
  s.turnaround_max_ns = impl_->turnaround_max;
  return s;
}

std::vector<ClientRecord> TimeServer::clients() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return {impl_->lru.begin(), impl_->lru.end()};
}

std::string TimeServer::status_json(std::size_t max_clients) const {
  const ServerStats s = stats();
  auto list = clients();
  std::sort(list.begin(), list.end(),
            [](const auto& a, const auto& b) { return a.requests > b.requests; });
  if (list.size() > max_clients) list.resize(max_clients);
  std::string out = "{";
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "\"received\":%llu,\"answered_native\":%llu,\"answered_ntp\":%llu,"
                "\"dropped_malformed\":%llu,\"dropped_truncated\":%llu,"
                "\"dropped_unauthenticated\":%llu,\"dropped_bad_tag\":%llu,\"dropped_replay\":%llu,"
                "\"dropped_not_request\":%llu,\"dropped_bad_source\":%llu,"
                "\"send_failures\":%llu,\"send_failures_no_buffer\":%llu,"
                "\"send_failures_refused\":%llu,\"last_send_errno\":%d,\"kernel_timestamps\":%llu,"
                "\"clients\":%llu,\"turnaround_p50_ns\":%.0f,\"turnaround_p99_ns\":%.0f,"
                "\"turnaround_max_ns\":%.0f,",
                static_cast<unsigned long long>(s.received),
                static_cast<unsigned long long>(s.answered_native),
                static_cast<unsigned long long>(s.answered_ntp),
                static_cast<unsigned long long>(s.dropped_malformed),
                static_cast<unsigned long long>(s.dropped_truncated),
                static_cast<unsigned long long>(s.dropped_unauthenticated),
                static_cast<unsigned long long>(s.dropped_bad_tag),
                static_cast<unsigned long long>(s.dropped_replay),
                static_cast<unsigned long long>(s.dropped_not_request),
                static_cast<unsigned long long>(s.dropped_bad_source),
                static_cast<unsigned long long>(s.send_failures),
                static_cast<unsigned long long>(s.send_failures_no_buffer),
                static_cast<unsigned long long>(s.send_failures_refused), s.last_send_errno,
                static_cast<unsigned long long>(s.kernel_timestamps),
                static_cast<unsigned long long>(s.clients), s.turnaround_p50_ns,
                s.turnaround_p99_ns, s.turnaround_max_ns);
  out += buf;
  std::string save_error;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    save_error = impl_->replay_save_error;
  }
  std::snprintf(buf, sizeof buf, "\"replay_state_saves\":%llu,\"replay_state_save_failures\":%llu,",
                static_cast<unsigned long long>(s.replay_state_saves),
                static_cast<unsigned long long>(s.replay_state_save_failures));
  out += buf;
  out += "\"replay_state_error\":\"" + json_escape(save_error) + "\",";
  std::snprintf(buf, sizeof buf,
                "\"answered_ntp_authenticated\":%llu,\"dropped_ntp_bad_mac\":%llu,"
                "\"dropped_ntp_unauthenticated\":%llu,",
                static_cast<unsigned long long>(s.answered_ntp_authenticated),
                static_cast<unsigned long long>(s.dropped_ntp_bad_mac),
                static_cast<unsigned long long>(s.dropped_ntp_unauthenticated));
  out += buf;
  std::snprintf(buf, sizeof buf,
                "\"dropped_denied\":%llu,\"dropped_rate_limited\":%llu,\"leaked\":%llu,"
                "\"rate_limit_evicted\":%llu,",
                static_cast<unsigned long long>(s.dropped_denied),
                static_cast<unsigned long long>(s.dropped_rate_limited),
                static_cast<unsigned long long>(s.leaked),
                static_cast<unsigned long long>(s.rate_limit_evicted));
  out += buf;
  out += "\"rate_limit\":\"" + to_string(impl_->opt.rate_limit) + "\",";
  out += "\"access\":\"" + json_escape(impl_->opt.access.to_string()) + "\",";
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    const auto limited = impl_->limiter->most_limited(std::min<std::size_t>(max_clients, 10));
    out += "\"rate_limited_clients\":[";
    for (std::size_t i = 0; i < limited.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s{\"address\":\"%s\",\"requests\":%llu,\"limited\":%llu}",
                    i ? "," : "", json_escape(limited[i].address).c_str(),
                    static_cast<unsigned long long>(limited[i].requests),
                    static_cast<unsigned long long>(limited[i].limited));
      out += buf;
    }
    out += "],";
  }
  out += "\"busiest_clients\":[";
  for (std::size_t i = 0; i < list.size(); ++i) {
    std::snprintf(buf, sizeof buf,
                  "%s{\"address\":\"%s\",\"client_id\":%u,\"protocol\":\"%s\",\"requests\":%llu,"
                  "\"dropped\":%llu}",
                  i ? "," : "", json_escape(list[i].address).c_str(), list[i].client_id,
                  list[i].ntp ? "ntp" : "native", static_cast<unsigned long long>(list[i].requests),
                  static_cast<unsigned long long>(list[i].dropped));
    out += buf;
  }
  out += "]}";
  return out;
}

}  // namespace chronoscan::net
