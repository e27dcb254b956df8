#include "chronoscan/net/flood_experiment.hpp"

#include <sys/socket.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <thread>
#include <vector>

#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {

namespace {

Endpoint source_endpoint(const std::string& address, const char* what) {
  const std::string text =
      address.find(':') == std::string::npos ? address + ":0" : "[" + address + "]:0";
  std::string error;
  const auto e = parse_endpoint(text, &error);
  if (!e)
    throw std::invalid_argument(std::string("FloodExperimentOptions: ") + what + ": " + error);
  return *e;
}

double percentile(std::vector<std::int64_t> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  return static_cast<double>(v[std::min(k, v.size() - 1)]);
}

void sleep_until(std::int64_t monotonic_ns) {
  timespec ts{static_cast<time_t>(monotonic_ns / 1'000'000'000),
              static_cast<long>(monotonic_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool stopped(const std::atomic<bool>* stop) { return stop && stop->load(); }

double thread_cpu_s() { return static_cast<double>(read_clock_ns(CLOCK_THREAD_CPUTIME_ID)) / 1e9; }

}  // namespace

std::string FloodExperimentOptions::validate() const {
  if (!(duration_s > 0 && duration_s <= 3600)) return "duration_s must lie in (0, 3600]";
  if (!(flood_rate_hz >= 0 && flood_rate_hz <= 1e7)) return "flood_rate_hz must lie in [0, 1e7]";
  if (!(good_rate_hz > 0 && good_rate_hz <= 1000)) return "good_rate_hz must lie in (0, 1000]";
  if (batch < 1 || batch > 1024) return "batch must lie in [1, 1024]";
  if (flood_client_ids < 1) return "flood_client_ids must be >= 1";
  if (!(good_timeout_s > 0 && good_timeout_s <= 60)) return "good_timeout_s must lie in (0, 60]";
  if (server.listen.size() > 1) return "server.listen: at most one address";
  return {};
}

std::string FloodExperimentResult::json() const {
  const ServerStats& s = server;
  char buf[2048];
  std::snprintf(
      buf, sizeof buf,
      "{\"duration_s\":%.3f,\"wall_s\":%.3f,\"server_cpu_s\":%.3f,\"flood_cpu_s\":%.3f,"
      "\"rate_limit\":\"%s\",\"flood_sent\":%llu,"
      "\"flood_send_failures\":%llu,\"flood_rate_hz\":%.1f,\"good_sent\":%llu,"
      "\"good_answered\":%llu,\"good_answered_fraction\":%.6f,\"good_rtt_p50_ns\":%.0f,"
      "\"good_rtt_p99_ns\":%.0f,\"good_rtt_max_ns\":%.0f,\"server\":{\"received\":%llu,"
      "\"answered_native\":%llu,\"dropped_rate_limited\":%llu,\"leaked\":%llu,"
      "\"dropped_denied\":%llu,\"dropped_malformed\":%llu,\"send_failures\":%llu,"
      "\"rate_limit_evicted\":%llu,\"turnaround_p50_ns\":%.0f,\"turnaround_p99_ns\":%.0f,"
      "\"turnaround_max_ns\":%.0f}}",
      duration_s, wall_s, server_cpu_s, flood_cpu_s, rate_limit.c_str(),
      static_cast<unsigned long long>(flood_sent),
      static_cast<unsigned long long>(flood_send_failures), flood_rate_hz,
      static_cast<unsigned long long>(good_sent), static_cast<unsigned long long>(good_answered),
      good_answered_fraction, good_rtt_p50_ns, good_rtt_p99_ns, good_rtt_max_ns,
      static_cast<unsigned long long>(s.received),
      static_cast<unsigned long long>(s.answered_native),
      static_cast<unsigned long long>(s.dropped_rate_limited),
      static_cast<unsigned long long>(s.leaked), static_cast<unsigned long long>(s.dropped_denied),
      static_cast<unsigned long long>(s.dropped_malformed),
      static_cast<unsigned long long>(s.send_failures),
      static_cast<unsigned long long>(s.rate_limit_evicted), s.turnaround_p50_ns,
      s.turnaround_p99_ns, s.turnaround_max_ns);
  return buf;
}

FloodExperimentResult run_flood_experiment(const FloodExperimentOptions& o,
                                           const std::atomic<bool>* stop) {
  if (auto m = o.validate(); !m.empty())
    throw std::invalid_argument("FloodExperimentOptions: " + m);
  TimeServerOptions so = o.server;
  if (so.listen.empty()) so.listen.push_back(*parse_endpoint("127.0.0.1:0", nullptr));
  TimeServer server(so);
  const Endpoint target = server.endpoints().at(0);

  UdpSocket flood_sock = UdpSocket::bind(source_endpoint(o.flood_source, "flood_source"));
  UdpSocket good_sock = UdpSocket::bind(source_endpoint(o.good_source, "good_source"));
  good_sock.set_nonblocking(true);
  good_sock.set_receive_buffer(1 << 20);

  FloodExperimentResult r;
  const std::int64_t wall_start = read_clock_ns(CLOCK_MONOTONIC);
  std::atomic<bool> server_stop{false}, abort{false};
  std::exception_ptr server_error;
  std::thread server_thread([&] {
    try {
      server.run(server_stop);
      r.server_cpu_s = thread_cpu_s();
    } catch (...) {
      server_error = std::current_exception();
      abort.store(true);
    }
  });

  const std::int64_t start = read_clock_ns(CLOCK_MONOTONIC) + 100'000'000;  // all set up
  const std::int64_t end = start + static_cast<std::int64_t>(o.duration_s * 1e9);
  const auto timeout_ns = static_cast<std::int64_t>(o.good_timeout_s * 1e9);

  // The flooder: batches of valid requests, as many as the clock says are due.
  std::thread flooder;
  if (o.flood_rate_hz > 0) {
    flooder = std::thread([&] {
      std::vector<std::uint8_t> bufs(o.batch * kNativeSize);
      std::vector<iovec> iov(o.batch);
      std::vector<mmsghdr> msgs(o.batch);
      for (std::size_t i = 0; i < o.batch; ++i) {
        iov[i] = {bufs.data() + i * kNativeSize, kNativeSize};
        msgs[i] = {};
        msgs[i].msg_hdr.msg_name = const_cast<sockaddr*>(target.sockaddr_ptr());
        msgs[i].msg_hdr.msg_namelen = target.len;
        msgs[i].msg_hdr.msg_iov = &iov[i];
        msgs[i].msg_hdr.msg_iovlen = 1;
      }
      NativePacket p;
      p.type = NativeType::kRequest;
      const auto period_ns = 1e9 / o.flood_rate_hz;
      std::uint64_t seq = 0;
      sleep_until(start);
      for (;;) {
        const std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
        if (now >= end || stopped(stop) || abort.load()) break;
        const auto due =
            static_cast<std::uint64_t>(static_cast<double>(now - start) / period_ns) + 1;
        const std::uint64_t done = r.flood_sent + r.flood_send_failures;
        if (due <= done) {  // ahead: sleep until the next batch is due
          sleep_until(start + static_cast<std::int64_t>(static_cast<double>(done + o.batch - 1) *
                                                        period_ns));
          continue;
        }
        const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(due - done, o.batch));
        for (std::size_t i = 0; i < n; ++i) {
          ++seq;
          p.client_id = 1'000'000 + static_cast<std::uint32_t>(seq % o.flood_client_ids);
          p.sequence = seq;
          p.t0 = now;
          encode_native(p, nullptr, bufs.data() + i * kNativeSize, kNativeSize);
        }
        const int sent = ::sendmmsg(flood_sock.fd(), msgs.data(), static_cast<unsigned>(n), 0);
        if (sent > 0) {
          r.flood_sent += static_cast<std::uint64_t>(sent);
          r.flood_send_failures += n - static_cast<std::size_t>(sent);
        } else {
          r.flood_send_failures += n;
        }
      }
      r.flood_cpu_s = thread_cpu_s();
    });
  }

  // Both threads are joined on every way out (a joinable std::thread must not be destroyed).
  struct Joiner {
    std::atomic<bool>& abort;
    std::atomic<bool>& server_stop;
    std::thread& flooder;
    std::thread& server_thread;
    ~Joiner() {
      abort.store(true);
      if (flooder.joinable()) flooder.join();
      server_stop.store(true);
      if (server_thread.joinable()) server_thread.join();
    }
  } joiner{abort, server_stop, flooder, server_thread};

  // The good client, in this thread.
  std::vector<std::int64_t> sent_at;  // by sequence - 1; 0 once answered
  std::vector<std::int64_t> rtts;
  const auto period = static_cast<std::int64_t>(1e9 / o.good_rate_hz);
  sent_at.reserve(static_cast<std::size_t>(o.duration_s * o.good_rate_hz) + 2);
  std::uint8_t out[kNativeSize], in[2048];
  std::int64_t next = start;
  for (;;) {
    std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
    if (stopped(stop) || abort.load() || now >= end + timeout_ns) break;
    if (now >= next && next < end) {
      NativePacket p;
      p.type = NativeType::kRequest;
      p.client_id = 1;
      p.sequence = sent_at.size() + 1;
      p.t0 = read_clock_ns(CLOCK_MONOTONIC);
      encode_native(p, nullptr, out, sizeof out);
      sent_at.push_back(good_sock.send_to(out, sizeof out, target) ? p.t0 : -1);
      next += period;
      continue;
    }
    const std::int64_t wake = next < end ? next : end + timeout_ns;
    if (wait_readable({good_sock.fd()}, std::max<std::int64_t>(0, wake - now)).empty()) continue;
    while (const auto d = good_sock.receive(in, sizeof in)) {
      now = read_clock_ns(CLOCK_MONOTONIC);
      const ParsedNative pr = parse_native(in, d->size, nullptr);
      if (!pr.ok() || pr.packet.type != NativeType::kResponse || pr.packet.client_id != 1) continue;
      const std::uint64_t s = pr.packet.sequence;
      if (s < 1 || s > sent_at.size() || sent_at[s - 1] <= 0) continue;  // stale or duplicate
      const std::int64_t rtt = now - sent_at[s - 1];
      sent_at[s - 1] = 0;
      if (rtt <= timeout_ns) rtts.push_back(rtt);
    }
  }
  if (flooder.joinable()) flooder.join();
  server_stop.store(true);
  server_thread.join();
  if (server_error) std::rethrow_exception(server_error);

  r.duration_s = o.duration_s;
  r.wall_s = static_cast<double>(read_clock_ns(CLOCK_MONOTONIC) - wall_start) / 1e9;
  r.flood_rate_hz = static_cast<double>(r.flood_sent) / o.duration_s;
  r.good_sent = static_cast<std::uint64_t>(
      std::count_if(sent_at.begin(), sent_at.end(), [](std::int64_t t) { return t != -1; }));
  r.good_answered = rtts.size();
  r.good_answered_fraction =
      r.good_sent ? static_cast<double>(r.good_answered) / static_cast<double>(r.good_sent) : 0;
  r.good_rtt_p50_ns = percentile(rtts, 0.50);
  r.good_rtt_p99_ns = percentile(rtts, 0.99);
  r.good_rtt_max_ns =
      rtts.empty() ? 0 : static_cast<double>(*std::max_element(rtts.begin(), rtts.end()));
  r.server = server.stats();
  r.rate_limit = to_string(so.rate_limit);
  return r;
}

}  // namespace chronoscan::net
