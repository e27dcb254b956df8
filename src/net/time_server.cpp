#include "chronoscan/net/time_server.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <list>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {

std::string TimeServerOptions::validate() const {
  if (listen.empty()) return "no listen address";
  if (answer_ntp && clock != ServerClockKind::kRealtime) {
    return "NTP needs the realtime (UTC) clock; use --no-ntp with other clocks";
  }
  if (max_tracked_clients == 0) return "max_tracked_clients must be >= 1";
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
  // Replay windows per authenticated client id.
  std::unordered_map<std::uint32_t, ReplayWindow> replay;

  std::uint8_t buf[2048];
  std::uint8_t out[128];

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

  void answer(UdpSocket& sock, const Datagram& d) {
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.received;
    const std::int64_t t1 = arrival_time(d);
    if (d.truncated) {
      ++stats.dropped_truncated;
      return;
    }
    if (looks_native(buf, d.size)) {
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
      if (key && !replay.try_emplace(p.packet.client_id).first->second.accept(p.packet.sequence)) {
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
      if (!sock.send_to(out, n, d.from)) {
        ++stats.send_failures;
        return;
      }
      ++stats.answered_native;
      note_turnaround(r.t2 - r.t1);
      return;
    }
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
    NtpServerParams params = opt.ntp;
    params.reference_unix_ns = t1;  // a server of its own clock: "synchronised now"
    const std::int64_t t2 = read_clock_ns(clock);
    const auto reply = make_ntp_reply(q.packet, t1, t2, params);
    if (!reply) {
      ++stats.dropped_not_request;
      ++rec.dropped;
      return;
    }
    const std::size_t n = encode_ntp(*reply, out, sizeof out);
    if (!sock.send_to(out, n, d.from)) {
      ++stats.send_failures;
      return;
    }
    ++stats.answered_ntp;
    note_turnaround(t2 - t1);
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
  for (const Endpoint& e : options.listen) {
    UdpSocket s = UdpSocket::bind(e);
    s.set_nonblocking(true);
    s.enable_kernel_timestamps();
    s.set_receive_buffer(4 << 20);
    impl_->fds.push_back(s.fd());
    impl_->sockets.push_back(std::move(s));
  }
}

TimeServer::~TimeServer() = default;

std::vector<Endpoint> TimeServer::endpoints() const {
  std::vector<Endpoint> out;
  for (const auto& s : impl_->sockets) out.push_back(s.local_endpoint());
  return out;
}

void TimeServer::poll_once(std::int64_t timeout_ns) {
  const auto ready = wait_readable(impl_->fds, timeout_ns);
  for (std::size_t i : ready) {
    UdpSocket& s = impl_->sockets[i];
    // Drain the socket, answering each request as it is read.
    for (int k = 0; k < 256; ++k) {
      const auto d = s.receive(impl_->buf, sizeof impl_->buf);
      if (!d) break;
      impl_->answer(s, *d);
    }
  }
}

void TimeServer::run(const std::atomic<bool>& stop) {
  while (!stop.load(std::memory_order_relaxed)) poll_once(100'000'000);
}

ServerStats TimeServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ServerStats s = impl_->stats;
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
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "\"received\":%llu,\"answered_native\":%llu,\"answered_ntp\":%llu,"
                "\"dropped_malformed\":%llu,\"dropped_truncated\":%llu,"
                "\"dropped_unauthenticated\":%llu,\"dropped_bad_tag\":%llu,\"dropped_replay\":%llu,"
                "\"dropped_not_request\":%llu,\"send_failures\":%llu,\"kernel_timestamps\":%llu,"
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
                static_cast<unsigned long long>(s.send_failures),
                static_cast<unsigned long long>(s.kernel_timestamps),
                static_cast<unsigned long long>(s.clients), s.turnaround_p50_ns,
                s.turnaround_p99_ns, s.turnaround_max_ns);
  out += buf;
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
