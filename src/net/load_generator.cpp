#include "chronoscan/net/load_generator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <queue>
#include <stdexcept>
#include <vector>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {

std::string LoadOptions::validate() const {
  if (server.len == 0) return "no server address";
  if (clients == 0 || clients > 1'000'000) return "clients must lie in [1, 1000000]";
  if (sockets == 0 || sockets > 1000) return "sockets must lie in [1, 1000]";
  if (!(rate_hz > 0) || !(duration_s > 0) || drain_s < 0) return "rate and duration must be > 0";
  return {};
}

namespace {

double percentile(std::vector<std::int64_t>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]);
}

}  // namespace

std::string LoadReport::json() const {
  char buf[1024];
  std::snprintf(
      buf, sizeof buf,
      "{\"sent\":%llu,\"answered\":%llu,\"send_failures\":%llu,\"unanswered_fraction\":%.6f,"
      "\"achieved_rate_hz\":%.1f,\"turnaround_p50_ns\":%.0f,\"turnaround_p99_ns\":%.0f,"
      "\"turnaround_max_ns\":%.0f,\"rtt_p50_ns\":%.0f,\"rtt_p99_ns\":%.0f,\"late_send_p99_ns\":%."
      "0f}",
      static_cast<unsigned long long>(sent), static_cast<unsigned long long>(answered),
      static_cast<unsigned long long>(send_failures), unanswered_fraction, achieved_rate_hz,
      turnaround_p50_ns, turnaround_p99_ns, turnaround_max_ns, rtt_p50_ns, rtt_p99_ns,
      late_send_p99_ns);
  return buf;
}

LoadReport run_load(const LoadOptions& o, const std::atomic<bool>& stop) {
  if (auto m = o.validate(); !m.empty()) throw std::invalid_argument("LoadOptions: " + m);
  std::vector<UdpSocket> socks;
  std::vector<int> fds;
  for (std::size_t i = 0; i < o.sockets; ++i) {
    socks.push_back(UdpSocket::unbound(o.server.family()));
    socks.back().set_nonblocking(true);
    socks.back().set_receive_buffer(4 << 20);
    fds.push_back(socks.back().fd());
  }
  // Each client c sends with period P, phase c/N of it; client c uses socket c % sockets.
  const auto period = static_cast<std::int64_t>(1e9 / o.rate_hz);
  const std::int64_t start = read_clock_ns(CLOCK_MONOTONIC) + 50'000'000;
  const std::int64_t end = start + static_cast<std::int64_t>(o.duration_s * 1e9);
  const std::int64_t drain_end = end + static_cast<std::int64_t>(o.drain_s * 1e9);
  std::vector<std::int64_t> next(o.clients);
  // Sequences continue from the realtime clock (replay windows outlive a run).
  std::vector<std::uint64_t> seq(o.clients,
                                 static_cast<std::uint64_t>(read_clock_ns(CLOCK_REALTIME)));
  // Outstanding sends per client: a small ring of (sequence, send time).
  constexpr std::size_t kRing = 16;
  struct Pending {
    std::uint64_t seq = 0;
    std::int64_t sent = 0;
  };
  std::vector<Pending> pending(o.clients * kRing);
  using Item = std::pair<std::int64_t, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> due;
  for (std::size_t c = 0; c < o.clients; ++c) {
    next[c] =
        start + static_cast<std::int64_t>(static_cast<double>(period) * static_cast<double>(c) /
                                          static_cast<double>(o.clients));
    due.push({next[c], static_cast<std::uint32_t>(c)});
  }
  LoadReport r;
  std::vector<std::int64_t> turnaround, rtt, late;
  turnaround.reserve(
      static_cast<std::size_t>(o.rate_hz * o.duration_s * static_cast<double>(o.clients)) + 16);
  rtt.reserve(turnaround.capacity());
  std::uint8_t out[128], buf[2048];
  const Key* key = o.key ? &*o.key : nullptr;
  while (!stop.load(std::memory_order_relaxed)) {
    std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
    if (now >= drain_end) break;
    while (!due.empty() && due.top().first <= now && due.top().first < end) {
      const auto [when, c] = due.top();
      due.pop();
      NativePacket p;
      p.type = NativeType::kRequest;
      p.client_id = c + 1;
      p.sequence = ++seq[c];
      p.nonce = key ? p.sequence * 0x9E3779B97F4A7C15ull : 0;
      p.t0 = read_clock_ns(CLOCK_MONOTONIC);
      const std::size_t n = encode_native(p, key, out, sizeof out);
      if (socks[c % o.sockets].send_to(out, n, o.server)) {
        ++r.sent;
        pending[c * kRing + p.sequence % kRing] = Pending{p.sequence, p.t0};
        late.push_back(p.t0 - when);
      } else {
        ++r.send_failures;
      }
      due.push({when + period, c});
    }
    now = read_clock_ns(CLOCK_MONOTONIC);
    const std::int64_t wake = due.empty() || due.top().first >= end ? drain_end : due.top().first;
    const auto ready = wait_readable(
        fds, std::max<std::int64_t>(0, std::min<std::int64_t>(wake - now, 10'000'000)));
    for (std::size_t i : ready) {
      for (int k = 0; k < 512; ++k) {
        const auto d = socks[i].receive(buf, sizeof buf);
        if (!d) break;
        const std::int64_t t = read_clock_ns(CLOCK_MONOTONIC);
        const ParsedNative pr = parse_native(buf, d->size, key);
        if (!pr.ok() || pr.packet.type != NativeType::kResponse) continue;
        const std::uint32_t c = pr.packet.client_id - 1;
        if (c >= o.clients) continue;
        Pending& pe = pending[c * kRing + pr.packet.sequence % kRing];
        if (pe.seq != pr.packet.sequence || pe.sent == 0) continue;  // duplicate or stale
        pe.sent = 0;
        ++r.answered;
        turnaround.push_back(pr.packet.t2 - pr.packet.t1);
        rtt.push_back(t - pr.packet.t0);
      }
    }
  }
  r.unanswered_fraction =
      r.sent ? 1.0 - static_cast<double>(r.answered) / static_cast<double>(r.sent) : 0.0;
  r.achieved_rate_hz = static_cast<double>(r.sent) / o.duration_s;
  r.turnaround_p50_ns = percentile(turnaround, 0.50);
  r.turnaround_p99_ns = percentile(turnaround, 0.99);
  r.turnaround_max_ns =
      turnaround.empty()
          ? 0
          : static_cast<double>(*std::max_element(turnaround.begin(), turnaround.end()));
  r.rtt_p50_ns = percentile(rtt, 0.50);
  r.rtt_p99_ns = percentile(rtt, 0.99);
  r.late_send_p99_ns = percentile(late, 0.99);
  return r;
}

}  // namespace chronoscan::net
