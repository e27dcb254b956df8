#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "chronoscan/net/flood_experiment.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/rate_limiter.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace cn = chronoscan::net;

namespace {

constexpr std::int64_t kMs = 1'000'000;

cn::Endpoint ep(const std::string& text) {
  const auto e = cn::parse_endpoint(text, nullptr);
  EXPECT_TRUE(e.has_value()) << text;
  return e.value_or(cn::Endpoint{});
}

cn::RateLimitOptions tight(unsigned burst = 4, double interval_s = 0.010) {
  cn::RateLimitOptions o;
  o.interval_s = interval_s;
  o.burst = burst;
  o.seed = 7;
  return o;
}

}  // namespace

TEST(RateLimiter, BurstThenOnePerInterval) {
  cn::RateLimiter rl(tight());
  const auto a = ep("192.0.2.1:1000");
  const std::int64_t t0 = 1'000'000 * kMs;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(rl.check(a, t0), cn::RateDecision::kAnswer) << i;
  EXPECT_EQ(rl.check(a, t0), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(a, t0 + 9 * kMs), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(a, t0 + 10 * kMs), cn::RateDecision::kAnswer);
  EXPECT_EQ(rl.check(a, t0 + 10 * kMs), cn::RateDecision::kLimited);
  // A 1 kHz flood for 1 s: answered at the mean rate (100 Hz), not more.
  cn::RateLimiter flood(tight());
  int answered = 0;
  for (int i = 0; i < 1000; ++i)
    answered += flood.check(a, t0 + i * kMs) == cn::RateDecision::kAnswer;
  EXPECT_EQ(answered, 4 + 99);
  EXPECT_EQ(flood.stats().limited, 1000u - 103u);
  EXPECT_EQ(flood.stats().answered, 103u);
  // After a quiet spell the full burst is back.
  for (int i = 0; i < 4; ++i) EXPECT_EQ(flood.check(a, t0 + 2000 * kMs), cn::RateDecision::kAnswer);
  EXPECT_EQ(flood.check(a, t0 + 2000 * kMs), cn::RateDecision::kLimited);
}

TEST(RateLimiter, KeyedByAddressNotPort) {
  cn::RateLimiter rl(tight(1));
  EXPECT_EQ(rl.check(ep("192.0.2.1:1000"), 0), cn::RateDecision::kAnswer);
  EXPECT_EQ(rl.check(ep("192.0.2.1:1001"), 0), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(ep("[::ffff:192.0.2.1]:1002"), 0), cn::RateDecision::kLimited);  // mapped
  EXPECT_EQ(rl.check(ep("192.0.2.2:1000"), 0), cn::RateDecision::kAnswer);
  // IPv6 by the /64 prefix.
  EXPECT_EQ(rl.check(ep("[2001:db8:0:1::1]:1"), 0), cn::RateDecision::kAnswer);
  EXPECT_EQ(rl.check(ep("[2001:db8:0:1:ffff::2]:1"), 0), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(ep("[2001:db8:0:2::1]:1"), 0), cn::RateDecision::kAnswer);
  // ... or whole addresses when asked.
  auto o = tight(1);
  o.ipv6_prefix = 128;
  cn::RateLimiter full(o);
  EXPECT_EQ(full.check(ep("[2001:db8::1]:1"), 0), cn::RateDecision::kAnswer);
  EXPECT_EQ(full.check(ep("[2001:db8::2]:1"), 0), cn::RateDecision::kAnswer);
  EXPECT_EQ(full.check(ep("[2001:db8::2]:1"), 0), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(cn::Endpoint{}, 0), cn::RateDecision::kLimited);
}

TEST(RateLimiter, LeaksOneInTwoToTheLeak) {
  for (unsigned leak : {0u, 1u, 3u}) {
    SCOPED_TRACE(leak);
    auto o = tight(1);
    o.leak = leak;
    cn::RateLimiter rl(o);
    const auto a = ep("198.51.100.9:9");
    for (int i = 0; i < 16001; ++i) rl.check(a, 0);
    const auto& s = rl.stats();
    EXPECT_EQ(s.answered, 1u);
    EXPECT_EQ(s.limited + s.leaked, 16000u);
    const double expected = leak == 0 ? 0.0 : 16000.0 / (1u << leak);
    EXPECT_NEAR(static_cast<double>(s.leaked), expected, 0.1 * expected + 1e-9);
  }
}

TEST(RateLimiter, DisabledAnswersEverything) {
  auto o = tight(1);
  o.enabled = false;
  cn::RateLimiter rl(o);
  for (int i = 0; i < 1000; ++i)
    EXPECT_EQ(rl.check(ep("192.0.2.1:1"), 0), cn::RateDecision::kAnswer);
  EXPECT_EQ(rl.stats().limited, 0u);
  EXPECT_EQ(rl.stats().clients, 0u);
}

TEST(RateLimiter, TimeSteppingBackIsNoTimePassing) {
  cn::RateLimiter rl(tight(1));
  const auto a = ep("192.0.2.1:1");
  EXPECT_EQ(rl.check(a, 100 * kMs), cn::RateDecision::kAnswer);
  EXPECT_EQ(rl.check(a, 0), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(a, 105 * kMs), cn::RateDecision::kLimited);
  EXPECT_EQ(rl.check(a, 110 * kMs), cn::RateDecision::kAnswer);
}

// The table stays bounded, and many one-off sources (as a spoofing attacker would send) do
// not evict an active flooder's entry: it stays limited throughout.
TEST(RateLimiter, BoundedTableKeepsTheActiveFlooder) {
  auto o = tight(4);
  o.max_clients = 64;
  cn::RateLimiter rl(o);
  const auto flooder = ep("203.0.113.1:1");
  int flooder_answered = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::int64_t t = i * kMs / 10;  // 10 kHz for 2 s
    flooder_answered += rl.check(flooder, t) == cn::RateDecision::kAnswer;
    cn::IpAddress other;
    other.bytes = {10, static_cast<std::uint8_t>(i >> 16), static_cast<std::uint8_t>(i >> 8),
                   static_cast<std::uint8_t>(i)};
    EXPECT_EQ(rl.check(other, t), cn::RateDecision::kAnswer);  // each new: a fresh burst
  }
  EXPECT_EQ(flooder_answered, 4 + 199);
  const auto& s = rl.stats();
  EXPECT_LE(s.clients, 64u);
  EXPECT_EQ(s.clients + s.evicted, 20001u);
  const auto top = rl.most_limited(3);
  ASSERT_EQ(top.size(), 1u);
  EXPECT_EQ(top[0].address, "203.0.113.1");
  EXPECT_EQ(top[0].requests, 20000u);
  EXPECT_EQ(top[0].limited, 20000u - 203u);
}

TEST(RateLimiter, OptionsValidateNamingTheField) {
  const std::pair<void (*)(cn::RateLimitOptions&), const char*> bad[] = {
      {[](cn::RateLimitOptions& o) { o.interval_s = 0; }, "interval_s"},
      {[](cn::RateLimitOptions& o) { o.interval_s = NAN; }, "interval_s"},
      {[](cn::RateLimitOptions& o) { o.burst = 0; }, "burst"},
      {[](cn::RateLimitOptions& o) { o.leak = 17; }, "leak"},
      {[](cn::RateLimitOptions& o) { o.max_clients = 0; }, "max_clients"},
      {[](cn::RateLimitOptions& o) { o.ipv4_prefix = 33; }, "ipv4_prefix"},
      {[](cn::RateLimitOptions& o) { o.ipv6_prefix = 129; }, "ipv6_prefix"},
  };
  EXPECT_EQ(cn::RateLimitOptions{}.validate(), "");
  for (const auto& [change, field] : bad) {
    cn::RateLimitOptions o;
    change(o);
    EXPECT_NE(o.validate().find(field), std::string::npos) << o.validate();
    try {
      cn::RateLimiter rl(o);
      ADD_FAILURE() << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

TEST(ParseRateLimit, Forms) {
  const cn::RateLimitOptions base;
  std::string error;
  auto o = cn::parse_rate_limit("off", base, &error);
  ASSERT_TRUE(o) << error;
  EXPECT_FALSE(o->enabled);
  EXPECT_EQ(cn::to_string(*o), "off");
  o = cn::parse_rate_limit("on", base, &error);
  ASSERT_TRUE(o) << error;
  EXPECT_TRUE(o->enabled);
  EXPECT_EQ(cn::to_string(*o), "interval=0.0078125,burst=256,leak=0,clients=65536");
  o = cn::parse_rate_limit("interval=0.5,burst=8,leak=2", base, &error);
  ASSERT_TRUE(o) << error;
  EXPECT_EQ(o->interval_s, 0.5);
  EXPECT_EQ(o->burst, 8u);
  EXPECT_EQ(o->leak, 2u);
  EXPECT_EQ(o->max_clients, base.max_clients);
  o = cn::parse_rate_limit("clients=100,ipv4-prefix=24,ipv6-prefix=48,burst=1", base, &error);
  ASSERT_TRUE(o) << error;
  EXPECT_EQ(o->max_clients, 100u);
  EXPECT_EQ(o->ipv4_prefix, 24u);
  EXPECT_EQ(o->ipv6_prefix, 48u);
  EXPECT_EQ(o->burst, 1u);
  const std::pair<const char*, const char*> bad[] = {
      {"interval=abc", "interval"},
      {"interval=0", "interval"},
      {"interval=", "interval"},
      {"burst=-1", "burst"},
      {"burst=0", "burst"},
      {"burst=1.5", "burst"},
      {"leak=17", "leak"},
      {"clients=0", "clients"},
      {"foo=1", "foo"},
      {"interval", "interval"},
      {"", "FIELD=VALUE"},
      {"burst=8,", "FIELD=VALUE"},
      {"ipv4-prefix=33", "ipv4_prefix"},
      {"OFF", "OFF"},
  };
  for (const auto& [text, field] : bad) {
    SCOPED_TRACE(text);
    EXPECT_FALSE(cn::parse_rate_limit(text, base, &error).has_value());
    EXPECT_NE(error.find(field), std::string::npos) << error;
  }
}

namespace {

// Sends `n` native requests from a socket bound to `source`, lets the server answer them
// and returns how many replies came back.
int exchange(cn::TimeServer& server, const std::string& source, int n) {
  cn::UdpSocket s = cn::UdpSocket::bind(ep(source + ":0"));
  s.set_nonblocking(true);
  const cn::Endpoint to = server.endpoints().at(0);
  std::uint8_t out[cn::kNativeSize], in[2048];
  for (int i = 0; i < n; ++i) {
    cn::NativePacket p;
    p.client_id = 77;
    p.sequence = static_cast<std::uint64_t>(i) + 1;
    p.t0 = 1;
    cn::encode_native(p, nullptr, out, sizeof out);
    EXPECT_TRUE(s.send_to(out, sizeof out, to));
  }
  int replies = 0;
  for (int round = 0; round < 50; ++round) {
    server.poll_once(round == 0 ? 100'000'000 : 2'000'000);
    while (s.receive(in, sizeof in)) ++replies;
    if (replies == n) break;
  }
  return replies;
}

cn::TimeServerOptions server_options() {
  cn::TimeServerOptions o;
  o.listen.push_back(ep("127.0.0.1:0"));
  return o;
}

}  // namespace

// Access list, then rate limit, both before parsing; each a counted drop.
TEST(TimeServerPolicy, DeniedSourcesAreCountedAndNotAnswered) {
  auto o = server_options();
  ASSERT_TRUE(o.access.add(false, "127.0.0.2", nullptr));
  cn::TimeServer server(o);
  EXPECT_EQ(exchange(server, "127.0.0.2", 5), 0);
  EXPECT_EQ(exchange(server, "127.0.0.3", 5), 5);
  const auto s = server.stats();
  EXPECT_EQ(s.dropped_denied, 5u);
  EXPECT_EQ(s.answered_native, 5u);
  EXPECT_NE(server.status_json().find("\"dropped_denied\":5"), std::string::npos);
  // With an allow rule, everything else is denied.
  auto only = server_options();
  ASSERT_TRUE(only.access.add(true, "127.0.0.4/32", nullptr));
  cn::TimeServer strict(only);
  EXPECT_EQ(exchange(strict, "127.0.0.5", 3), 0);
  EXPECT_EQ(exchange(strict, "127.0.0.4", 3), 3);
  EXPECT_EQ(strict.stats().dropped_denied, 3u);
}

TEST(TimeServerPolicy, RequestsOverTheLimitAreCountedAndNotAnswered) {
  auto o = server_options();
  o.rate_limit = tight(5, 100);  // 5 back to back, then one per 100 s
  cn::TimeServer server(o);
  EXPECT_EQ(exchange(server, "127.0.0.2", 20), 5);
  EXPECT_EQ(exchange(server, "127.0.0.3", 3), 3);  // another address is not affected
  const auto s = server.stats();
  EXPECT_EQ(s.dropped_rate_limited, 15u);
  EXPECT_EQ(s.answered_native, 8u);
  EXPECT_EQ(s.dropped_malformed, 0u);
  const std::string j = server.status_json();
  EXPECT_NE(j.find("\"dropped_rate_limited\":15"), std::string::npos) << j;
  EXPECT_NE(j.find("{\"address\":\"127.0.0.2\",\"requests\":20,\"limited\":15}"), std::string::npos)
      << j;
  // The default limit lets a burst of 256 through; off lets everything through.
  cn::TimeServer dflt(server_options());
  EXPECT_EQ(exchange(dflt, "127.0.0.2", 200), 200);
  auto off = server_options();
  off.rate_limit = tight(1, 100);
  off.rate_limit.enabled = false;
  cn::TimeServer open(off);
  EXPECT_EQ(exchange(open, "127.0.0.2", 20), 20);
  // Invalid limits are refused naming the field.
  auto bad = server_options();
  bad.rate_limit.burst = 0;
  EXPECT_NE(bad.validate().find("rate_limit: burst"), std::string::npos) << bad.validate();
}

// A short, slow flood against a tight limit: the flooder is counted as limited and the
// good client is answered. Counts only, with wide margins (not a timing goal).
TEST(FloodExperiment, FlooderIsLimitedAndTheGoodClientAnswered) {
  cn::FloodExperimentOptions o;
  o.duration_s = 1;
  o.flood_rate_hz = 2000;
  o.good_rate_hz = 10;
  o.batch = 8;
  o.server.rate_limit = tight(10, 0.01);  // the flooder: ~10 + 100 answers in 1 s
  const auto r = cn::run_flood_experiment(o);
  EXPECT_GT(r.flood_sent, 1000u) << r.json();
  EXPECT_GT(r.server.dropped_rate_limited, 700u) << r.json();
  EXPECT_LT(r.server.answered_native, 400u) << r.json();
  EXPECT_GE(r.good_sent, 9u) << r.json();
  EXPECT_GE(r.good_answered, r.good_sent - 1) << r.json();
  EXPECT_NE(r.json().find("\"dropped_rate_limited\":"), std::string::npos);
}

// The server's recvmmsg path: a batch keeps each datagram's size, sender, truncation and
// kernel timestamp.
TEST(UdpSocketBatch, ReceiveManyDescribesEachDatagram) {
  cn::UdpSocket rx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  ASSERT_TRUE(rx.enable_kernel_timestamps());
  cn::UdpSocket tx = cn::UdpSocket::bind(ep("127.0.0.9:0"));
  std::uint8_t payload[3000] = {};
  for (int i = 0; i < 70; ++i) {
    payload[0] = static_cast<std::uint8_t>(i);
    ASSERT_TRUE(tx.send_to(payload, i == 5 ? 3000 : 10 + i, rx.local_endpoint()));
  }
  constexpr std::size_t kCap = 2048;
  std::vector<std::uint8_t> bufs(cn::UdpSocket::kMaxBatch * kCap);
  cn::Datagram d[cn::UdpSocket::kMaxBatch];
  ASSERT_EQ(cn::wait_readable({rx.fd()}, 1'000'000'000).size(), 1u);
  std::size_t got = 0;
  for (int round = 0; round < 3 && got < 70; ++round) {
    const std::size_t n = rx.receive_many(bufs.data(), kCap, d, cn::UdpSocket::kMaxBatch);
    ASSERT_LE(n, cn::UdpSocket::kMaxBatch);
    for (std::size_t j = 0; j < n; ++j, ++got) {
      SCOPED_TRACE(got);
      EXPECT_EQ(bufs[j * kCap], static_cast<std::uint8_t>(got));
      EXPECT_EQ(d[j].size, got == 5 ? kCap : 10 + got);
      EXPECT_EQ(d[j].truncated, got == 5);
      EXPECT_EQ(d[j].from, tx.local_endpoint());
      EXPECT_TRUE(d[j].kernel_timestamp);
    }
  }
  EXPECT_EQ(got, 70u);
  EXPECT_EQ(rx.receive_many(bufs.data(), kCap, d, cn::UdpSocket::kMaxBatch), 0u);
}
