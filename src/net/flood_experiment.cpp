#include "chronoscan/net/flood_experiment.hpp"

#include <fmt/core.h>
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

namespace {

/// The stages of run_flood_experiment(): the server thread, the flooder thread and the
/// good client (in the calling thread), sharing the sockets, the schedule and the result.
class FloodRun {
 public:
  FloodRun(const FloodExperimentOptions& o, const std::atomic<bool>* stop)
      : o_(o),
        stop_(stop),
        server_(server_options(o)),
        target_(server_.endpoints().at(0)),
        flood_sock_(UdpSocket::bind(source_endpoint(o.flood_source, "flood_source"))),
        good_sock_(UdpSocket::bind(source_endpoint(o.good_source, "good_source"))) {
    good_sock_.set_nonblocking(true);
    good_sock_.set_receive_buffer(1 << 20);
  }
  // Both threads are joined on every way out (a joinable std::thread must not be destroyed).
  ~FloodRun() { join(); }
  FloodRun(const FloodRun&) = delete;
  FloodRun& operator=(const FloodRun&) = delete;

  FloodExperimentResult run() {
    wall_start_ = read_clock_ns(CLOCK_MONOTONIC);
    server_thread_ = std::thread([this] { serve(); });
    start_ = read_clock_ns(CLOCK_MONOTONIC) + 100'000'000;  // all set up
    end_ = start_ + static_cast<std::int64_t>(o_.duration_s * 1e9);
    timeout_ns_ = static_cast<std::int64_t>(o_.good_timeout_s * 1e9);
    if (o_.flood_rate_hz > 0) flooder_ = std::thread([this] { flood(); });
    good_client();
    if (flooder_.joinable()) flooder_.join();
    join();
    if (server_error_) std::rethrow_exception(server_error_);
    return finish();
  }

 private:
  static TimeServerOptions server_options(const FloodExperimentOptions& o) {
    TimeServerOptions so = o.server;
    if (so.listen.empty()) so.listen.push_back(*parse_endpoint("127.0.0.1:0", nullptr));
    return so;
  }

  bool over() const { return stopped(stop_) || abort_.load(); }

  void join() {
    abort_.store(true);
    if (flooder_.joinable()) flooder_.join();
    server_stop_.store(true);
    if (server_thread_.joinable()) server_thread_.join();
  }

  void serve() {
    try {
      server_.run(server_stop_);
      r_.server_cpu_s = thread_cpu_s();
    } catch (...) {
      server_error_ = std::current_exception();
      abort_.store(true);
    }
  }

  /// The flooder: batches of valid requests, as many as the clock says are due.
  void flood() {
    std::vector<std::uint8_t> bufs(o_.batch * kNativeSize);
    std::vector<iovec> iov(o_.batch);
    std::vector<mmsghdr> msgs(o_.batch);
    for (std::size_t i = 0; i < o_.batch; ++i) {
      iov[i] = {bufs.data() + i * kNativeSize, kNativeSize};
      msgs[i] = {};
      msgs[i].msg_hdr.msg_name = const_cast<sockaddr*>(target_.sockaddr_ptr());
      msgs[i].msg_hdr.msg_namelen = target_.len;
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
    }
    NativePacket p;
    p.type = NativeType::kRequest;
    const auto period_ns = 1e9 / o_.flood_rate_hz;
    std::uint64_t seq = 0;
    sleep_until(start_);
    for (;;) {
      const std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
      if (now >= end_ || over()) break;
      const auto due =
          static_cast<std::uint64_t>(static_cast<double>(now - start_) / period_ns) + 1;
      const std::uint64_t done = r_.flood_sent + r_.flood_send_failures;
      if (due <= done) {  // ahead: sleep until the next batch is due
        sleep_until(start_ + static_cast<std::int64_t>(static_cast<double>(done + o_.batch - 1) *
                                                       period_ns));
        continue;
      }
      const auto n = static_cast<std::size_t>(std::min<std::uint64_t>(due - done, o_.batch));
      for (std::size_t i = 0; i < n; ++i) {
        ++seq;
        p.client_id = 1'000'000 + static_cast<std::uint32_t>(seq % o_.flood_client_ids);
        p.sequence = seq;
        p.t0 = now;
        encode_native(p, nullptr, bufs.data() + i * kNativeSize, kNativeSize);
      }
      const int sent = ::sendmmsg(flood_sock_.fd(), msgs.data(), static_cast<unsigned>(n), 0);
      if (sent > 0) {
        r_.flood_sent += static_cast<std::uint64_t>(sent);
        r_.flood_send_failures += n - static_cast<std::size_t>(sent);
      } else {
        r_.flood_send_failures += n;
      }
    }
    r_.flood_cpu_s = thread_cpu_s();
  }

  void send_good_request() {
    std::uint8_t out[kNativeSize];
    NativePacket p;
    p.type = NativeType::kRequest;
    p.client_id = 1;
    p.sequence = sent_at_.size() + 1;
    p.t0 = read_clock_ns(CLOCK_MONOTONIC);
    encode_native(p, nullptr, out, sizeof out);
    sent_at_.push_back(good_sock_.send_to(out, sizeof out, target_) ? p.t0 : -1);
  }

  void receive_good_replies() {
    std::uint8_t in[2048];
    while (const auto d = good_sock_.receive(in, sizeof in)) {
      const std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
      const ParsedNative pr = parse_native(in, d->size, nullptr);
      if (!pr.ok() || pr.packet.type != NativeType::kResponse || pr.packet.client_id != 1) continue;
      const std::uint64_t s = pr.packet.sequence;
      if (s < 1 || s > sent_at_.size() || sent_at_[s - 1] <= 0) continue;  // stale or duplicate
      const std::int64_t rtt = now - sent_at_[s - 1];
      sent_at_[s - 1] = 0;
      if (rtt <= timeout_ns_) rtts_.push_back(rtt);
    }
  }

  /// The good client, in the calling thread: one request per period, replies timed.
  void good_client() {
    const auto period = static_cast<std::int64_t>(1e9 / o_.good_rate_hz);
    sent_at_.reserve(static_cast<std::size_t>(o_.duration_s * o_.good_rate_hz) + 2);
    std::int64_t next = start_;
    for (;;) {
      const std::int64_t now = read_clock_ns(CLOCK_MONOTONIC);
      if (over() || now >= end_ + timeout_ns_) break;
      if (now >= next && next < end_) {
        send_good_request();
        next += period;
        continue;
      }
      const std::int64_t wake = next < end_ ? next : end_ + timeout_ns_;
      if (wait_readable({good_sock_.fd()}, std::max<std::int64_t>(0, wake - now)).empty()) continue;
      receive_good_replies();
    }
  }

  FloodExperimentResult finish() {
    FloodExperimentResult& r = r_;
    r.duration_s = o_.duration_s;
    r.wall_s = static_cast<double>(read_clock_ns(CLOCK_MONOTONIC) - wall_start_) / 1e9;
    r.flood_rate_hz = static_cast<double>(r.flood_sent) / o_.duration_s;
    r.good_sent = static_cast<std::uint64_t>(
        std::count_if(sent_at_.begin(), sent_at_.end(), [](std::int64_t t) { return t != -1; }));
    r.good_answered = rtts_.size();
    r.good_answered_fraction =
        r.good_sent ? static_cast<double>(r.good_answered) / static_cast<double>(r.good_sent) : 0;
    r.good_rtt_p50_ns = percentile(rtts_, 0.50);
    r.good_rtt_p99_ns = percentile(rtts_, 0.99);
    r.good_rtt_max_ns =
        rtts_.empty() ? 0 : static_cast<double>(*std::max_element(rtts_.begin(), rtts_.end()));
    r.server = server_.stats();
    r.rate_limit = to_string(server_options(o_).rate_limit);
    return r;
  }

  const FloodExperimentOptions& o_;
  const std::atomic<bool>* stop_;
  TimeServer server_;
  const Endpoint target_;
  UdpSocket flood_sock_, good_sock_;
  FloodExperimentResult r_;
  std::int64_t wall_start_ = 0, start_ = 0, end_ = 0, timeout_ns_ = 0;
  std::atomic<bool> server_stop_{false}, abort_{false};
  std::exception_ptr server_error_;
  std::thread server_thread_, flooder_;
  std::vector<std::int64_t> sent_at_;  // by sequence - 1; 0 once answered
  std::vector<std::int64_t> rtts_;
};

}  // namespace

FloodExperimentResult run_flood_experiment(const FloodExperimentOptions& o,
                                           const std::atomic<bool>* stop) {
  if (auto m = o.validate(); !m.empty())
    throw std::invalid_argument("FloodExperimentOptions: " + m);
  FloodRun run(o, stop);
  return run.run();
}

std::string flood_summary(const FloodExperimentOptions& o, const FloodExperimentResult& r) {
  return fmt::format(
      "flood from {} for {} s: {} sent ({:.0f} req/s achieved of {:.0f} asked), {} send "
      "failures; rate limit {}\n"
      "server: {} received, {} answered, {} rate-limited, {} leaked, {} send failures; "
      "turnaround p99 {:.1f} us; server thread CPU {:.2f} s, flooder's {:.2f} s\n"
      "good client {} at {} Hz: {} of {} answered ({:.2f} %), RTT p50 {:.3f} ms, p99 {:.3f} ms, "
      "max {:.3f} ms\n",
      o.flood_source, o.duration_s, r.flood_sent, r.flood_rate_hz, o.flood_rate_hz,
      r.flood_send_failures, r.rate_limit, r.server.received, r.server.answered_native,
      r.server.dropped_rate_limited, r.server.leaked, r.server.send_failures,
      r.server.turnaround_p99_ns / 1e3, r.server_cpu_s, r.flood_cpu_s, o.good_source,
      o.good_rate_hz, r.good_answered, r.good_sent, 100 * r.good_answered_fraction,
      r.good_rtt_p50_ns / 1e6, r.good_rtt_p99_ns / 1e6, r.good_rtt_max_ns / 1e6);
}

}  // namespace chronoscan::net
