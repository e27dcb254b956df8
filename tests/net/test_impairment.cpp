// The impairment proxy on loopback, between an echo server and clients run by the test.
//
// Timing assertions only ever bound what the proxy controls with wide margins; counts
// that depend on the seeded decisions are checked against binomial bounds of 4.5 sigma
// (and, the decisions being a pure function of the seed and the datagram order, a seed
// that passes once passes always). Every test traces its seed.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/net/impairment.hpp"
#include "chronoscan/net/udp_socket.hpp"
#include "support/net_helpers.hpp"

namespace cn = chronoscan::net;
using namespace std::chrono_literals;

namespace {

using chronoscan::testing::ep;
using chronoscan::testing::realtime_ns;

/// The test payload: who sent it, its sequence number, CLOCK_REALTIME just before sending.
struct Packet {
  std::uint32_t client = 0;
  std::uint32_t seq = 0;
  std::int64_t sent_ns = 0;
};
constexpr std::size_t kPacketSize = 16;

void encode(const Packet& p, std::uint8_t* out) {
  std::memcpy(out, &p.client, 4);
  std::memcpy(out + 4, &p.seq, 4);
  std::memcpy(out + 8, &p.sent_ns, 8);
}

bool decode(const std::uint8_t* in, std::size_t size, Packet* p) {
  if (size != kPacketSize) return false;
  std::memcpy(&p->client, in, 4);
  std::memcpy(&p->seq, in + 4, 4);
  std::memcpy(&p->sent_ns, in + 8, 8);
  return true;
}

struct Arrival {
  Packet packet;
  std::int64_t stamp_ns = 0;  // kernel receive time, CLOCK_REALTIME
  cn::Endpoint from;
};

/// Echoes every datagram back to its sender, recording what arrived.
class EchoServer {
 public:
  EchoServer() : socket_(cn::UdpSocket::bind(ep("127.0.0.1:0"))) {
    socket_.enable_kernel_timestamps();
    socket_.set_receive_buffer(4 << 20);
    thread_ = std::thread([this] { loop(); });
  }
  ~EchoServer() {
    stop_ = true;
    thread_.join();
  }
  EchoServer(const EchoServer&) = delete;
  EchoServer& operator=(const EchoServer&) = delete;

  cn::Endpoint endpoint() const { return socket_.local_endpoint(); }
  std::vector<Arrival> arrivals() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return arrivals_;
  }
  std::size_t received() const { return received_; }
  std::size_t sent() const { return sent_; }

 private:
  void loop() {
    std::uint8_t buf[2048];
    while (!stop_) {
      if (cn::wait_readable({socket_.fd()}, 20'000'000).empty()) continue;
      while (auto d = socket_.receive(buf, sizeof buf)) {
        Arrival a;
        if (decode(buf, d->size, &a.packet)) {
          a.stamp_ns = d->kernel_realtime_ns;
          a.from = d->from;
          std::lock_guard<std::mutex> lock(mutex_);
          arrivals_.push_back(a);
        }
        ++received_;
        if (socket_.send_to(buf, d->size, d->from)) ++sent_;
      }
    }
  }

  cn::UdpSocket socket_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> received_{0}, sent_{0};
  mutable std::mutex mutex_;
  std::vector<Arrival> arrivals_;
  std::thread thread_;
};

/// An ImpairmentProxy running on its own thread for the lifetime of the object.
class ProxyRunner {
 public:
  ProxyRunner(const cn::ImpairmentOptions& o, const cn::Endpoint& forward,
              const cn::Endpoint& listen = ep("127.0.0.1:0"))
      : proxy_(listen, forward, o) {
    thread_ = std::thread([this] {
      try {
        proxy_.run(stop_);
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }
  ~ProxyRunner() {
    try {
      stop();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "ImpairmentProxy::run threw: " << e.what();
    }
  }
  ProxyRunner(const ProxyRunner&) = delete;
  ProxyRunner& operator=(const ProxyRunner&) = delete;

  /// Stops and joins the relay thread; rethrows what run() threw.
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }
  cn::ImpairmentProxy& proxy() { return proxy_; }
  cn::Endpoint endpoint() const { return proxy_.listen_endpoint(); }
  cn::ImpairmentStats stats() const { return proxy_.stats(); }

 private:
  std::atomic<bool> stop_{false};
  cn::ImpairmentProxy proxy_;
  std::exception_ptr error_;
  std::thread thread_;
};

/// A client socket that sends test packets and collects the replies.
class Client {
 public:
  explicit Client(std::uint32_t id, const std::string& local = "127.0.0.1:0")
      : id_(id), socket_(cn::UdpSocket::bind(ep(local))) {
    socket_.enable_kernel_timestamps();
    socket_.set_receive_buffer(4 << 20);
  }
  void send(std::uint32_t seq, const cn::Endpoint& to) {
    std::uint8_t buf[kPacketSize];
    encode(Packet{id_, seq, realtime_ns()}, buf);
    ASSERT_TRUE(socket_.send_to(buf, sizeof buf, to));
    ++sent_;
  }
  /// Reads whatever replies are waiting.
  void drain() {
    std::uint8_t buf[2048];
    while (auto d = socket_.receive(buf, sizeof buf)) {
      Arrival a;
      if (!decode(buf, d->size, &a.packet)) {
        ++garbage_;
        continue;
      }
      a.stamp_ns = d->kernel_realtime_ns;
      a.from = d->from;
      replies_.push_back(a);
    }
  }
  const std::vector<Arrival>& replies() const { return replies_; }
  std::size_t sent() const { return sent_; }
  std::size_t garbage() const { return garbage_; }
  cn::Endpoint endpoint() const { return socket_.local_endpoint(); }
  cn::UdpSocket& socket() { return socket_; }

 private:
  std::uint32_t id_;
  cn::UdpSocket socket_;
  std::vector<Arrival> replies_;
  std::size_t sent_ = 0, garbage_ = 0;
};

/// Waits (up to 20 s) until everything the clients sent has been through the proxy and
/// the server and nothing is queued, then collects the clients' replies.
void settle(ProxyRunner& proxy, const EchoServer& server, std::vector<Client*> clients) {
  std::size_t sent = 0;
  for (auto* c : clients) sent += c->sent();
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  int stable = 0;
  while (std::chrono::steady_clock::now() < deadline && stable < 3) {
    std::this_thread::sleep_for(5ms);
    for (auto* c : clients) c->drain();
    const auto s = proxy.stats();
    const bool done = s.received_up == sent && s.queued == 0 &&
                      server.received() == s.forwarded_up && s.received_down == server.sent();
    stable = done ? stable + 1 : 0;
  }
  for (auto* c : clients) c->drain();
  ASSERT_EQ(stable, 3) << "the relay did not settle within 20 s";
}

/// Sends packets 0..n-1 from `c` to `to`, one every `gap` (at least), reading replies
/// as they come.
void send_paced(Client& c, const cn::Endpoint& to, std::uint32_t n, std::chrono::microseconds gap) {
  for (std::uint32_t i = 0; i < n; ++i) {
    c.send(i, to);
    c.drain();
    std::this_thread::sleep_for(gap);
  }
}

/// |observed - expected| <= 4.5 sigma of a binomial(n, p) count.
void expect_binomial(std::uint64_t count, std::uint64_t n, double p, const char* what) {
  const double mean = static_cast<double>(n) * p;
  const double sigma = std::sqrt(static_cast<double>(n) * p * (1 - p));
  EXPECT_LE(std::fabs(static_cast<double>(count) - mean), 4.5 * sigma + 1e-9)
      << what << ": " << count << " of " << n << ", expected " << mean << " +- " << 4.5 * sigma;
}

/// A Weibull excess that is effectively zero (the scale must be > 0).
constexpr chronoscan::sync::WeibullParams kNoExcess{2.0, 1e-9, 0};

std::string seed_note(std::uint64_t seed) { return "seed = " + std::to_string(seed); }

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

void print_lateness(const cn::ImpairmentStats& s) {
  const auto n = s.late_count();
  if (n == 0) return;
  std::cout << "[ proxy    ] " << n << " sends, lateness mean "
            << static_cast<double>(s.late_sum_ns) / static_cast<double>(n) / 1e3
            << " us, p50 <= " << s.late_quantile_bound_ns(0.5) / 1e3
            << " us, p99 <= " << s.late_quantile_bound_ns(0.99) / 1e3 << " us, max "
            << static_cast<double>(s.late_max_ns) / 1e3 << " us\n";
}

// ---------------------------------------------------------------------------------

TEST(ImpairmentOptions, Validate) {
  cn::ImpairmentOptions o;
  EXPECT_EQ(o.validate(), "");
  const std::vector<std::pair<std::function<void(cn::ImpairmentOptions&)>, std::string>> bad = {
      {[](auto& x) { x.loss = -0.1; }, "loss"},
      {[](auto& x) { x.loss = 1.5; }, "loss"},
      {[](auto& x) { x.duplicate = NAN; }, "duplicate"},
      {[](auto& x) { x.reorder = 2; }, "reorder"},
      {[](auto& x) { x.reorder_extra_s = -1; }, "reorder_extra_s"},
      {[](auto& x) { x.up.min_delay_s = -1e-3; }, "up.min_delay_s"},
      {[](auto& x) { x.down.min_delay_s = INFINITY; }, "down.min_delay_s"},
      {[](auto& x) { x.up.excess.shape = 0; }, "up.excess"},
      {[](auto& x) { x.down.excess.scale = -1; }, "down.excess"},
      {[](auto& x) { x.max_clients = 0; }, "max_clients"},
      {[](auto& x) { x.max_queue_packets = 0; }, "max_queue_packets"},
      {[](auto& x) { x.max_queue_bytes = 100; }, "max_queue_bytes"},
      {[](auto& x) { x.spin_s = 1; }, "spin_s"},
      {[](auto& x) { x.realtime_priority = 100; }, "realtime_priority"},
  };
  for (const auto& [mutate, word] : bad) {
    cn::ImpairmentOptions x;
    mutate(x);
    const auto m = x.validate();
    EXPECT_NE(m.find(word), std::string::npos) << "'" << m << "' should mention " << word;
    EXPECT_THROW(cn::ImpairmentProxy(ep("127.0.0.1:0"), ep("127.0.0.1:9"), x),
                 std::invalid_argument);
  }
  // The excess's location is ignored, whatever it is.
  o.up.excess.location = -5;
  EXPECT_EQ(o.validate(), "");
  // Probabilities 0 and 1 are fine.
  o.loss = 1;
  o.duplicate = 0;
  EXPECT_EQ(o.validate(), "");
}

TEST(ImpairmentProxy, RejectsUnusableEndpoints) {
  const cn::ImpairmentOptions o;
  EXPECT_THROW(cn::ImpairmentProxy(ep("127.0.0.1:0"), cn::Endpoint{}, o), std::invalid_argument);
  EXPECT_THROW(cn::ImpairmentProxy(ep("127.0.0.1:0"), ep("127.0.0.1:0"), o), std::invalid_argument);
  EXPECT_THROW(cn::ImpairmentProxy(ep("127.0.0.1:0"), ep("0.0.0.0:123"), o), std::invalid_argument);
  // A listening address that is already taken is an OS error naming it.
  auto taken = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  try {
    cn::ImpairmentProxy p(taken.local_endpoint(), ep("127.0.0.1:9"), o);
    FAIL() << "bound a taken port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(taken.local_endpoint().to_string()), std::string::npos)
        << e.what();
  }
  // Forwarding to itself would loop (checked once the listening socket is bound).
  cn::Endpoint free_port;
  {
    auto s = cn::UdpSocket::bind(ep("127.0.0.1:0"));
    free_port = s.local_endpoint();
  }
  EXPECT_THROW(cn::ImpairmentProxy(free_port, free_port, o), std::invalid_argument);
  // Chaining two proxies is fine.
  cn::ImpairmentProxy p(ep("127.0.0.1:0"), ep("127.0.0.1:9"), o);
  cn::ImpairmentProxy q(ep("127.0.0.1:0"), p.listen_endpoint(), o);
  EXPECT_NE(p.listen_endpoint().port(), 0);
  EXPECT_EQ(p.forward_endpoint(), ep("127.0.0.1:9"));
  EXPECT_EQ(q.forward_endpoint(), p.listen_endpoint());
}

TEST(ImpairmentProxy, RelaysBothWaysWhenUnimpaired) {
  const std::uint64_t seed = 11;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.up.min_delay_s = o.down.min_delay_s = 100e-6;
  o.up.excess = o.down.excess = {2.52, 50e-6, 0};
  ProxyRunner proxy(o, server.endpoint());
  Client client(1);
  send_paced(client, proxy.endpoint(), 200, 100us);
  settle(proxy, server, {&client});
  std::multiset<std::uint32_t> seqs;
  for (const auto& r : client.replies()) {
    seqs.insert(r.packet.seq);
    EXPECT_EQ(r.packet.client, 1u);
    EXPECT_EQ(r.from, proxy.endpoint());  // replies come from the proxy's address
  }
  EXPECT_EQ(seqs.size(), 200u);
  for (std::uint32_t i = 0; i < 200; ++i) EXPECT_EQ(seqs.count(i), 1u) << i;
  const auto s = proxy.stats();
  EXPECT_EQ(s.received_up, 200u);
  EXPECT_EQ(s.forwarded_up, 200u);
  EXPECT_EQ(s.received_down, 200u);
  EXPECT_EQ(s.forwarded_down, 200u);
  EXPECT_EQ(s.dropped_loss + s.dropped_queue + s.dropped_send + s.dropped_foreign, 0u);
  EXPECT_EQ(s.duplicated + s.reordered, 0u);
  EXPECT_EQ(s.clients, 1u);
  EXPECT_EQ(s.late_count(), 400u);
  EXPECT_EQ(client.garbage(), 0u);
}

TEST(ImpairmentProxy, LossInEachDirectionIsBinomial) {
  const std::uint64_t seed = 20240601;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.loss = 0.2;
  o.up.min_delay_s = o.down.min_delay_s = 100e-6;
  o.up.excess = o.down.excess = {2.52, 100e-6, 0};
  ProxyRunner proxy(o, server.endpoint());
  Client client(1);
  const std::uint32_t n = 2000;
  send_paced(client, proxy.endpoint(), n, 150us);
  settle(proxy, server, {&client});
  const auto s = proxy.stats();
  const std::size_t at_server = server.received();
  const std::size_t back = client.replies().size();
  EXPECT_EQ(s.received_up, n);
  EXPECT_EQ(server.sent(), at_server);
  expect_binomial(n - at_server, n, 0.2, "lost on the way up");
  expect_binomial(at_server - back, at_server, 0.2, "lost on the way down");
  expect_binomial(n - back, n, 1 - 0.8 * 0.8, "round trips that failed");
  // Every loss is the model's, counted once.
  EXPECT_EQ(s.dropped_loss, (n - at_server) + (at_server - back));
  EXPECT_EQ(s.dropped_queue + s.dropped_send, 0u);
}

TEST(ImpairmentProxy, SameSeedSameDecisions) {
  // Which datagrams are lost depends only on the seed and their order, not on timing.
  auto lost_at_server = [](std::uint64_t seed) {
    EchoServer server;
    cn::ImpairmentOptions o;
    o.seed = seed;
    o.loss = 0.3;
    o.up.min_delay_s = o.down.min_delay_s = 50e-6;
    o.up.excess = o.down.excess = kNoExcess;
    ProxyRunner proxy(o, server.endpoint());
    Client client(1);
    send_paced(client, proxy.endpoint(), 300, 50us);
    settle(proxy, server, {&client});
    std::set<std::uint32_t> arrived;
    for (const auto& a : server.arrivals()) arrived.insert(a.packet.seq);
    std::vector<std::uint32_t> lost;
    for (std::uint32_t i = 0; i < 300; ++i) {
      if (!arrived.count(i)) lost.push_back(i);
    }
    return lost;
  };
  SCOPED_TRACE("seeds 7 and 8");
  const auto a = lost_at_server(7);
  const auto b = lost_at_server(7);
  const auto c = lost_at_server(8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  expect_binomial(a.size(), 300, 0.3, "lost with seed 7");
}

TEST(ImpairmentProxy, DuplicatesArriveTwice) {
  const std::uint64_t seed = 3;
  SCOPED_TRACE(seed_note(seed));
  {
    EchoServer server;
    cn::ImpairmentOptions o;
    o.seed = seed;
    o.duplicate = 1;
    o.up.min_delay_s = o.down.min_delay_s = 100e-6;
    o.up.excess = o.down.excess = {2.52, 100e-6, 0};
    ProxyRunner proxy(o, server.endpoint());
    Client client(1);
    send_paced(client, proxy.endpoint(), 100, 200us);
    settle(proxy, server, {&client});
    std::map<std::uint32_t, int> at_server, at_client;
    for (const auto& a : server.arrivals()) ++at_server[a.packet.seq];
    for (const auto& r : client.replies()) ++at_client[r.packet.seq];
    ASSERT_EQ(at_server.size(), 100u);
    ASSERT_EQ(at_client.size(), 100u);
    for (std::uint32_t i = 0; i < 100; ++i) {
      EXPECT_EQ(at_server[i], 2) << i;  // each request twice
      EXPECT_EQ(at_client[i], 4) << i;  // each of the two replies twice
    }
    const auto s = proxy.stats();
    EXPECT_EQ(s.duplicated, 300u);
    EXPECT_EQ(s.forwarded_up, 200u);
    EXPECT_EQ(s.forwarded_down, 400u);
  }
  {
    EchoServer server;
    cn::ImpairmentOptions o;
    o.seed = seed;
    o.duplicate = 0.25;
    o.up.min_delay_s = o.down.min_delay_s = 100e-6;
    o.up.excess = o.down.excess = {2.52, 100e-6, 0};
    ProxyRunner proxy(o, server.endpoint());
    Client client(1);
    const std::uint32_t n = 400;
    send_paced(client, proxy.endpoint(), n, 100us);
    settle(proxy, server, {&client});
    std::map<std::uint32_t, int> at_server;
    for (const auto& a : server.arrivals()) ++at_server[a.packet.seq];
    std::uint64_t twice = 0;
    for (const auto& [seq, count] : at_server) {
      EXPECT_TRUE(count == 1 || count == 2) << seq << ": " << count;
      twice += count == 2;
    }
    EXPECT_EQ(at_server.size(), n);
    expect_binomial(twice, n, 0.25, "requests duplicated");
    const auto s = proxy.stats();
    EXPECT_EQ(s.forwarded_up, n + twice);
    EXPECT_EQ(s.duplicated, twice + (s.forwarded_down - s.received_down));
  }
}

/// Seqs that arrived after some higher seq had already arrived.
std::size_t overtaken(const std::vector<Arrival>& arrivals) {
  std::size_t count = 0;
  std::int64_t highest = -1;
  for (const auto& a : arrivals) {
    if (static_cast<std::int64_t>(a.packet.seq) < highest) ++count;
    highest = std::max<std::int64_t>(highest, a.packet.seq);
  }
  return count;
}

TEST(ImpairmentProxy, ReorderingLetsLaterPacketsOvertake) {
  const std::uint64_t seed = 5;
  SCOPED_TRACE(seed_note(seed));
  const std::uint32_t n = 300;
  auto run = [&](double reorder, cn::ImpairmentStats* stats) {
    EchoServer server;
    cn::ImpairmentOptions o;
    o.seed = seed;
    o.reorder = reorder;
    o.reorder_extra_s = 5e-3;
    // A constant delay, so that without the option nothing can overtake anything. (Even
    // 10 us of random excess would not do: a descheduled echo thread can answer a backlog
    // of requests within a few us, and then any spread in the delays reorders them.)
    o.up.min_delay_s = o.down.min_delay_s = 200e-6;
    o.up.excess = o.down.excess = kNoExcess;
    ProxyRunner proxy(o, server.endpoint());
    Client client(1);
    send_paced(client, proxy.endpoint(), n, 500us);
    settle(proxy, server, {&client});
    *stats = proxy.stats();
    EXPECT_EQ(server.arrivals().size(), n);
    EXPECT_EQ(client.replies().size(), n);
    return std::make_pair(overtaken(server.arrivals()), overtaken(client.replies()));
  };
  cn::ImpairmentStats s;
  const auto control = run(0, &s);
  EXPECT_EQ(control.first, 0u);
  EXPECT_EQ(control.second, 0u);
  EXPECT_EQ(s.reordered, 0u);

  const auto reordered = run(0.2, &s);
  expect_binomial(s.reordered, 2 * n, 0.2, "held back (both directions)");
  // Each request held back on the way up is overtaken by the next ones (about ten are sent
  // in the 5 ms it is held), and only those are: nothing else can arrive late. A stalled
  // test thread can spoil the odd overtaking, so the lower bound is halved.
  const double held_up = 0.2 * n, sigma = std::sqrt(n * 0.2 * 0.8);
  EXPECT_GT(static_cast<double>(reordered.first), (held_up - 4.5 * sigma) / 2);
  EXPECT_LT(static_cast<double>(reordered.first), held_up + 4.5 * sigma);
  // Replies are overtaken at the client when the request or the reply was held back.
  EXPECT_GT(reordered.second, reordered.first / 2);
}

TEST(ImpairmentProxy, DelayDistributionMatchesTheModel) {
  const std::uint64_t seed = 42;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.up.min_delay_s = 0.5e-3;
  o.up.excess = {2.52, 350e-6, 0};
  o.down.min_delay_s = 0;
  o.down.excess = kNoExcess;
  ProxyRunner proxy(o, server.endpoint());
  Client client(1);
  const std::uint32_t n = 2000;
  send_paced(client, proxy.endpoint(), n, 300us);
  settle(proxy, server, {&client});
  // One-way delay client -> server: the server's kernel receive stamp minus the client's
  // clock reading just before sendto (both CLOCK_REALTIME on this machine).
  std::vector<double> delay;
  for (const auto& a : server.arrivals()) {
    delay.push_back(static_cast<double>(a.stamp_ns - a.packet.sent_ns) * 1e-9);
  }
  ASSERT_EQ(delay.size(), n);
  const double k = o.up.excess.shape, lambda = o.up.excess.scale;
  const double model_median = o.up.min_delay_s + lambda * std::pow(std::log(2.0), 1 / k);
  const double model_p10 = o.up.min_delay_s + lambda * std::pow(-std::log(0.9), 1 / k);
  const double model_p90 = o.up.min_delay_s + lambda * std::pow(-std::log(0.1), 1 / k);
  const double lo = *std::min_element(delay.begin(), delay.end());
  const double p10 = quantile(delay, 0.1), p50 = quantile(delay, 0.5), p90 = quantile(delay, 0.9);
  std::cout << "[ delays   ] min " << lo * 1e6 << " p10 " << p10 * 1e6 << " p50 " << p50 * 1e6
            << " p90 " << p90 * 1e6 << " max " << quantile(delay, 1) * 1e6 << " us; model p10 "
            << model_p10 * 1e6 << " p50 " << model_median * 1e6 << " p90 " << model_p90 * 1e6
            << " us\n";
  print_lateness(proxy.stats());
  // Never below the minimum: the proxy never sends early.
  EXPECT_GE(lo, o.up.min_delay_s);
  // Sampling error of these quantiles is ~5 us at n = 2000. Scheduling jitter and the
  // loopback path only ever add delay, so the windows are lopsided. The lower quantiles
  // are checked because they stay put on a loaded machine, where a few tens of per cent
  // of the sends can be late by milliseconds (which moves p75 and above, see
  // ImpairmentOptions::realtime_priority).
  EXPECT_GT(p10, model_p10 - 50e-6);
  EXPECT_LT(p10, model_p10 + 200e-6);
  EXPECT_GT(p50, model_median - 100e-6);
  EXPECT_LT(p50, model_median + 300e-6);
  // The shape: the excess really is drawn (not constant), at the configured scale.
  EXPECT_GT(p50 - p10, 0.6 * (model_median - model_p10));
  EXPECT_LT(p50 - p10, 2.0 * (model_median - model_p10));
  // Replies (no delay modelled) came back too.
  EXPECT_EQ(client.replies().size(), n);
}

TEST(ImpairmentProxy, RepliesGoBackToTheRightClient) {
  const std::uint64_t seed = 9;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.up.min_delay_s = o.down.min_delay_s = 200e-6;
  o.up.excess = o.down.excess = {1.0, 500e-6, 0};  // heavy mixing between clients
  ProxyRunner proxy(o, server.endpoint());
  std::vector<std::unique_ptr<Client>> clients;
  for (std::uint32_t id = 1; id <= 4; ++id) clients.push_back(std::make_unique<Client>(id));
  const std::uint32_t n = 50;
  for (std::uint32_t i = 0; i < n; ++i) {
    for (auto& c : clients) {
      c->send(i, proxy.endpoint());
      c->drain();
    }
    std::this_thread::sleep_for(100us);
  }
  std::vector<Client*> raw;
  for (auto& c : clients) raw.push_back(c.get());
  settle(proxy, server, raw);
  for (std::uint32_t id = 1; id <= 4; ++id) {
    const auto& c = *clients[id - 1];
    std::set<std::uint32_t> seqs;
    for (const auto& r : c.replies()) {
      EXPECT_EQ(r.packet.client, id) << "client " << id << " got a reply meant for another";
      seqs.insert(r.packet.seq);
    }
    EXPECT_EQ(c.replies().size(), n) << "client " << id;
    EXPECT_EQ(seqs.size(), n) << "client " << id;
  }
  // The server saw one distinct upstream source per client, each carrying one client.
  std::map<std::string, std::set<std::uint32_t>> by_source;
  for (const auto& a : server.arrivals()) by_source[a.from.to_string()].insert(a.packet.client);
  EXPECT_EQ(by_source.size(), 4u);
  for (const auto& [source, ids] : by_source) EXPECT_EQ(ids.size(), 1u) << source;
  EXPECT_EQ(proxy.stats().clients, 4u);
}

TEST(ImpairmentProxy, LeastRecentlyUsedClientsAreEvicted) {
  const std::uint64_t seed = 1;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.max_clients = 2;
  o.up.min_delay_s = o.down.min_delay_s = 50e-6;
  o.up.excess = o.down.excess = kNoExcess;
  ProxyRunner proxy(o, server.endpoint());
  Client a(1), b(2), c(3);
  std::uint32_t seq = 0;
  for (Client* who : {&a, &b, &c, &a, &b, &c}) {
    who->send(seq++, proxy.endpoint());
    settle(proxy, server, {&a, &b, &c});
  }
  EXPECT_EQ(a.replies().size(), 2u);
  EXPECT_EQ(b.replies().size(), 2u);
  EXPECT_EQ(c.replies().size(), 2u);
  for (Client* who : {&a, &b, &c}) {
    for (const auto& r : who->replies())
      EXPECT_EQ(r.packet.client, who == &a ? 1u : who == &b ? 2u : 3u);
  }
  const auto s = proxy.stats();
  EXPECT_EQ(s.clients, 2u);
  EXPECT_EQ(s.clients_evicted, 4u);  // every send after the second needed a new socket
}

TEST(ImpairmentProxy, StopsPromptly) {
  const std::uint64_t seed = 1;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.up.min_delay_s = 30;  // nothing will be due while the test runs
  cn::ImpairmentProxy proxy(ep("127.0.0.1:0"), server.endpoint(), o);
  std::atomic<bool> stop{false};
  std::thread t([&] { proxy.run(stop); });
  Client client(1);
  for (std::uint32_t i = 0; i < 20; ++i) client.send(i, proxy.listen_endpoint());
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (proxy.stats().queued < 20 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(proxy.stats().queued, 20u);
  // A second concurrent run() is refused.
  EXPECT_THROW(proxy.run(stop), std::logic_error);
  const auto t0 = std::chrono::steady_clock::now();
  stop = true;
  t.join();
  const auto took = std::chrono::steady_clock::now() - t0;
  // The flag is checked at least every 50 ms; 1 s leaves room for a loaded machine.
  EXPECT_LT(took, 1s) << std::chrono::duration<double>(took).count() << " s";
  EXPECT_EQ(proxy.stats().queued, 20u);  // still queued for a later run()
  // With the flag already set, run() returns at once.
  const auto t1 = std::chrono::steady_clock::now();
  proxy.run(stop);
  EXPECT_LT(std::chrono::steady_clock::now() - t1, 1s);
  EXPECT_EQ(server.received(), 0u);
}

TEST(ImpairmentProxy, RunRestoresTheThreadsSchedulingSettings) {
  EchoServer server;
  cn::ImpairmentOptions o;
  o.realtime_priority = 1;  // granted when running as root, refused otherwise: both fine
  cn::ImpairmentProxy proxy(ep("127.0.0.1:0"), server.endpoint(), o);
  const int slack_before = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
  int policy_before = -1;
  sched_param param_before{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy_before, &param_before), 0);
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(100ms);
    stop = true;
  });
  proxy.run(stop);
  stopper.join();
  EXPECT_EQ(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), slack_before);
  int policy_after = -1;
  sched_param param_after{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy_after, &param_after), 0);
  EXPECT_EQ(policy_after, policy_before);
  EXPECT_EQ(param_after.sched_priority, param_before.sched_priority);
  std::cout << "[ info     ] SCHED_FIFO " << (proxy.stats().realtime ? "granted" : "refused")
            << "\n";
}

TEST(ImpairmentProxy, QueueBoundDropsAndCounts) {
  const std::uint64_t seed = 1;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.max_queue_packets = 10;
  o.up.min_delay_s = 30;
  ProxyRunner proxy(o, server.endpoint());
  Client client(1);
  for (std::uint32_t i = 0; i < 30; ++i) client.send(i, proxy.endpoint());
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (proxy.stats().received_up < 30 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  const auto s = proxy.stats();
  EXPECT_EQ(s.received_up, 30u);
  EXPECT_EQ(s.queued, 10u);
  EXPECT_EQ(s.dropped_queue, 20u);
}

TEST(ImpairmentProxy, ForeignDatagramsOnUpstreamSocketsAreDropped) {
  const std::uint64_t seed = 1;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  o.up.min_delay_s = o.down.min_delay_s = 50e-6;
  o.up.excess = o.down.excess = kNoExcess;
  ProxyRunner proxy(o, server.endpoint());
  Client client(1);
  client.send(0, proxy.endpoint());
  settle(proxy, server, {&client});
  ASSERT_EQ(server.arrivals().size(), 1u);
  // Someone other than the server writes to the client's upstream socket: dropped.
  const cn::Endpoint upstream = ep("127.0.0.1:" + std::to_string(server.arrivals()[0].from.port()));
  Client stranger(99);
  stranger.send(1, upstream);
  std::uint8_t junk[3] = {1, 2, 3};
  ASSERT_TRUE(stranger.socket().send_to(junk, sizeof junk, upstream));
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (proxy.stats().dropped_foreign < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(proxy.stats().dropped_foreign, 2u);
  // Odd datagrams from clients are relayed untouched, the empty one included.
  ASSERT_TRUE(client.socket().send_to(junk, 0, proxy.endpoint()));
  ASSERT_TRUE(client.socket().send_to(junk, sizeof junk, proxy.endpoint()));
  while (proxy.stats().forwarded_down < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  client.drain();
  EXPECT_EQ(client.replies().size(), 1u);  // the stranger's packet never arrived
  EXPECT_EQ(client.garbage(), 2u);         // the two odd ones came back
  EXPECT_EQ(proxy.stats().received_down, 3u);
}

TEST(ImpairmentProxy, Ipv6ClientsReachAnIpv4Server) {
  try {
    (void)cn::UdpSocket::bind(ep("[::1]:0"));
  } catch (const std::runtime_error&) {
    GTEST_SKIP() << "no IPv6 loopback on this host";
  }
  const std::uint64_t seed = 1;
  SCOPED_TRACE(seed_note(seed));
  EchoServer server;
  cn::ImpairmentOptions o;
  o.seed = seed;
  ProxyRunner proxy(o, server.endpoint(), ep("[::]:0"));
  Client v6(6, "[::1]:0"), v4(4);
  const auto port = std::to_string(proxy.endpoint().port());
  send_paced(v6, ep("[::1]:" + port), 10, 100us);
  send_paced(v4, ep("127.0.0.1:" + port), 10, 100us);
  settle(proxy, server, {&v6, &v4});
  EXPECT_EQ(v6.replies().size(), 10u);
  EXPECT_EQ(v4.replies().size(), 10u);
  for (const auto& r : v6.replies()) EXPECT_EQ(r.packet.client, 6u);
  for (const auto& r : v4.replies()) EXPECT_EQ(r.packet.client, 4u);
}

}  // namespace
