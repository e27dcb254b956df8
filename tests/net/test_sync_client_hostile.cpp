// The client daemon against hostile servers and outages (issue 13, faults 3, 4 and 5).
// Each test runs a SyncClient against a fake server on loopback that answers as the
// test chooses, and checks what the daemon did with it.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/sync_client.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/net/udp_socket.hpp"

namespace chronoscan::net {
namespace {

std::int64_t realtime_ns() { return read_clock_ns(CLOCK_REALTIME); }
std::int64_t raw_ns() { return read_clock_ns(CLOCK_MONOTONIC_RAW); }

Endpoint loopback(std::uint16_t port) {
  return *parse_endpoint("127.0.0.1:" + std::to_string(port), nullptr);
}

// A server on 127.0.0.1 that hands every request to `answer`, which returns the
// datagrams to send back (each from `reply_from`: the listening socket unless another
// socket is given). Records the CLOCK_MONOTONIC_RAW arrival time of every request.
class FakeServer {
 public:
  using Answer = std::function<std::vector<std::vector<std::uint8_t>>(
      const std::uint8_t* data, std::size_t size, std::size_t index)>;

  explicit FakeServer(Answer answer, bool reply_from_other_port = false)
      : sock_(UdpSocket::bind(loopback(0))), answer_(std::move(answer)) {
    if (reply_from_other_port) other_ = UdpSocket::bind(loopback(0));
    thread_ = std::thread([this] { loop(); });
  }
  ~FakeServer() {
    stop_ = true;
    thread_.join();
  }
  Endpoint endpoint() const { return sock_.local_endpoint(); }
  std::vector<std::int64_t> arrivals() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return arrivals_;
  }

 private:
  void loop() {
    std::uint8_t buf[2048];
    while (!stop_) {
      if (wait_readable({sock_.fd()}, 10'000'000).empty()) continue;
      while (const auto d = sock_.receive(buf, sizeof buf)) {
        std::size_t index;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          index = arrivals_.size();
          arrivals_.push_back(raw_ns());
        }
        UdpSocket& out = other_ ? other_ : sock_;
        for (const auto& reply : answer_(buf, d->size, index)) {
          out.send_to(reply.data(), reply.size(), d->from);
        }
      }
    }
  }

  UdpSocket sock_, other_;
  Answer answer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<std::int64_t> arrivals_;
};

// A native reply to a request with the server times t1, t2 from `times` (given the
// request's index and the realtime arrival), or no reply if it returns nullopt.
using NativeTimes =
    std::function<std::optional<std::pair<std::int64_t, std::int64_t>>(std::size_t, std::int64_t)>;

FakeServer::Answer native_answer(NativeTimes times) {
  return [times](const std::uint8_t* data, std::size_t size, std::size_t index) {
    const std::int64_t now = realtime_ns();
    std::vector<std::vector<std::uint8_t>> out;
    const ParsedNative req = parse_native(data, size, nullptr);
    if (!req.ok() || req.packet.type != NativeType::kRequest) return out;
    const auto t = times(index, now);
    if (!t) return out;
    NativePacket p = req.packet;  // echoes client id, sequence and t0
    p.type = NativeType::kResponse;
    p.t1 = t->first;
    p.t2 = t->second;
    std::vector<std::uint8_t> bytes(kNativeAuthSize);
    bytes.resize(encode_native(p, nullptr, bytes.data(), bytes.size()));
    out.push_back(std::move(bytes));
    return out;
  };
}

// An honest server's times: realtime at arrival and a few us later.
std::optional<std::pair<std::int64_t, std::int64_t>> honest(std::size_t, std::int64_t now) {
  return std::make_pair(now, realtime_ns());
}

SyncClientOptions client_options(const Endpoint& server, double duration_s) {
  SyncClientOptions o;
  o.server = server;
  o.shm_name = "";  // nothing published: these tests read the daemon in-process
  o.duration_s = duration_s;
  o.rate_hz = 10;
  o.fast_rate_hz = 50;
  o.request_timeout_s = 0.5;
  return o;
}

// Runs the client for its duration, calling `sample` every 5 ms meanwhile.
void run_client(SyncClient& client, const std::function<void()>& sample = {}) {
  std::atomic<bool> stop{false}, done{false};
  std::thread t([&] {
    client.run(stop);
    done = true;
  });
  while (!done) {
    if (sample) sample();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  t.join();
}

// Fault 4: a port that echoes the sequence and t0 with extreme t1/t2 (a server clock
// that does not move: skew -100 %) was believed: valid = true, skew -1.00005.
TEST(SyncClientHostile, ImpossibleServerClocksAreNeverPublishedValid) {
  const std::int64_t base = realtime_ns() - 75'000'000'000;
  // A server clock that does not move (1 ns per request), and one that races (1000 s
  // per request): skews of about +1e7 and -1.
  for (const std::int64_t per_request : {std::int64_t{1}, std::int64_t{1'000'000'000'000}}) {
    SCOPED_TRACE(per_request);
    FakeServer server(native_answer([base, per_request](std::size_t i, std::int64_t) {
      const auto t = base + per_request * static_cast<std::int64_t>(i);
      return std::make_optional(std::make_pair(t, t));
    }));
    SyncClient client(client_options(server.endpoint(), 1.5));
    bool ever_valid = false;
    run_client(client, [&] { ever_valid = ever_valid || client.snapshot().valid; });
    const SyncClientStats s = client.stats();
    EXPECT_FALSE(ever_valid);
    EXPECT_FALSE(client.snapshot().valid);
    EXPECT_GT(s.implausible_skew, 0u);
    EXPECT_NE(s.last_error.find("implausible"), std::string::npos) << s.last_error;
    EXPECT_NE(client.status_json().find("\"last_error\":\"server"), std::string::npos);
  }
}

// Fault 4, per exchange: t2 before t1, or a turnaround longer than the whole exchange.
TEST(SyncClientHostile, ImpossibleTurnaroundsNeverReachTheEstimator) {
  FakeServer server(native_answer([](std::size_t i, std::int64_t now) {
    return i % 2 ? std::make_optional(std::make_pair(now, now - 1'000'000))
                 : std::make_optional(std::make_pair(now - 2'000'000'000, now));
  }));
  SyncClient client(client_options(server.endpoint(), 1.0));
  bool ever_valid = false;
  run_client(client, [&] { ever_valid = ever_valid || client.snapshot().valid; });
  const SyncClientStats s = client.stats();
  EXPECT_FALSE(ever_valid);
  EXPECT_EQ(s.answered, 0u);
  EXPECT_GT(s.implausible_exchanges, 10u);
}

// Fault 5: replies from another address than the configured server's were used.
TEST(SyncClientHostile, RepliesFromAnotherSourceAreNotUsed) {
  FakeServer server(native_answer(honest), /*reply_from_other_port=*/true);
  SyncClient client(client_options(server.endpoint(), 1.0));
  run_client(client);
  const SyncClientStats s = client.stats();
  EXPECT_GT(s.sent, 10u);
  EXPECT_GT(s.wrong_source, 10u);
  EXPECT_EQ(s.answered, 0u);
  EXPECT_FALSE(client.snapshot().valid);
}

// An NTP reply to `data` (a client request), with `edit` applied.
FakeServer::Answer ntp_answer(std::function<void(NtpPacket&, std::size_t)> edit,
                              bool forged_first = false) {
  return [edit, forged_first](const std::uint8_t* data, std::size_t size, std::size_t index) {
    std::vector<std::vector<std::uint8_t>> out;
    const ParsedNtp req = parse_ntp(data, size);
    if (!req.ok()) return out;
    const std::int64_t now = realtime_ns();
    auto reply = make_ntp_reply(req.packet, now, realtime_ns(), NtpServerParams{});
    if (!reply) return out;
    auto encode = [&](const NtpPacket& p) {
      std::vector<std::uint8_t> bytes(kNtpHeaderSize);
      encode_ntp(p, bytes.data(), bytes.size());
      out.push_back(std::move(bytes));
    };
    edit(*reply, index);
    if (forged_first) {  // what an off-path forger could send: a guessed origin
      NtpPacket forged = *reply;
      forged.origin.fraction ^= 0x5a5a5a5au;
      encode(forged);
    }
    encode(*reply);
    return out;
  };
}

void kiss(NtpPacket& p, const char* code) {
  p.stratum = 0;
  p.reference_id = static_cast<std::uint32_t>(code[0]) << 24 |
                   static_cast<std::uint32_t>(code[1]) << 16 |
                   static_cast<std::uint32_t>(code[2]) << 8 | static_cast<std::uint32_t>(code[3]);
}

// Fault 5: an NTP kiss-o'-death RATE was rejected but the client did not back off.
TEST(SyncClientHostile, RateKissOfDeathBacksOff) {
  FakeServer server(ntp_answer([](NtpPacket& p, std::size_t) { kiss(p, "RATE"); }, true));
  SyncClientOptions o = client_options(server.endpoint(), 3.0);
  o.protocol = SyncProtocol::kNtp;
  o.fast_rate_hz = 0;
  SyncClient client(o);
  run_client(client);
  const SyncClientStats s = client.stats();
  const auto arrivals = server.arrivals();
  // 10 Hz for 3 s is 30 requests; doubling from 0.1 s sends at 0, 0.2, 0.6, 1.4 (3.0) s.
  ASSERT_GE(arrivals.size(), 2u);
  EXPECT_LE(arrivals.size(), 8u);
  EXPECT_GE(arrivals[1] - arrivals[0], 150'000'000);  // the second already waited 0.2 s
  EXPECT_GE(s.kiss_of_death, 2u);
  EXPECT_GE(s.unmatched, 2u);  // the forged kisses were not acted on
  EXPECT_GE(s.poll_interval_s, 0.8);
  EXPECT_EQ(s.answered, 0u);
}

TEST(SyncClientHostile, DenyKissOfDeathBacksOffToTheMaximumAndSaysSo) {
  FakeServer server(ntp_answer([](NtpPacket& p, std::size_t) { kiss(p, "DENY"); }));
  SyncClientOptions o = client_options(server.endpoint(), 2.0);
  o.protocol = SyncProtocol::kNtp;
  o.max_poll_interval_s = 30;
  std::vector<std::string> events;
  o.on_event = [&events](std::string_view m) { events.emplace_back(m); };
  SyncClient client(o);
  run_client(client);
  const SyncClientStats s = client.stats();
  EXPECT_EQ(server.arrivals().size(), 1u);  // 50 Hz fast start would have sent ~100
  EXPECT_EQ(s.kiss_of_death, 1u);
  EXPECT_DOUBLE_EQ(s.poll_interval_s, 30);
  EXPECT_NE(s.last_error.find("DENY"), std::string::npos) << s.last_error;
  ASSERT_EQ(events.size(), 1u);
}

// The estimates log's rows as (local_time, server_time) in ns.
std::vector<std::pair<std::int64_t, std::int64_t>> read_estimates(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::pair<std::int64_t, std::int64_t>> rows;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string local, server;
    std::getline(fields, local, ',');
    std::getline(fields, server, ',');
    if (server.empty()) continue;  // no model yet
    rows.emplace_back(std::llround(std::stold(local) * 1e9),
                      std::llround(std::stold(server) * 1e9));
  }
  return rows;
}

std::string temp_path(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir ? dir : "/tmp") + "/chronoscan-hostile-" + std::to_string(getpid()) + "-" +
         name;
}

// Fault 5: "a reply dated 2036 is used": one reply ten years ahead among good ones made
// the estimator reset onto it.
TEST(SyncClientHostile, SingleReplyFarFromTheModelIsNotUsed) {
  constexpr std::int64_t kTenYears = 315'576'000'000'000'000;
  FakeServer server(native_answer([](std::size_t i, std::int64_t now) {
    const std::int64_t shift = i == 40 ? kTenYears : 0;
    return std::make_optional(std::make_pair(now + shift, realtime_ns() + shift));
  }));
  SyncClientOptions o = client_options(server.endpoint(), 1.5);
  o.log_estimates = temp_path("2036.csv");
  const std::int64_t realtime_minus_raw = realtime_ns() - raw_ns();
  {
    SyncClient client(o);
    run_client(client);
    const SyncClientStats s = client.stats();
    EXPECT_EQ(s.implausible_replies, 1u);
    EXPECT_EQ(s.steps_confirmed, 0u);
    EXPECT_TRUE(client.snapshot().valid);
  }
  const auto rows = read_estimates(o.log_estimates);
  std::remove(o.log_estimates.c_str());
  ASSERT_GT(rows.size(), 40u);
  for (const auto& [local, server_time] : rows) {
    // The estimate stays with realtime (within the realtime clock's slewing meanwhile).
    EXPECT_LT(std::llabs(server_time - local - realtime_minus_raw), 100'000'000) << local;
  }
}

// A genuine step of the server's clock (100 s) is still followed: after three
// consistent replies, which the model alone would have refused.
TEST(SyncClientHostile, ConsistentSteppedRepliesAreAccepted) {
  constexpr std::int64_t kStep = 100'000'000'000;
  FakeServer server(native_answer([](std::size_t i, std::int64_t now) {
    const std::int64_t shift = i >= 40 ? kStep : 0;
    return std::make_optional(std::make_pair(now + shift, realtime_ns() + shift));
  }));
  SyncClient client(client_options(server.endpoint(), 1.5));
  run_client(client);
  const SyncClientStats s = client.stats();
  EXPECT_EQ(s.steps_confirmed, 1u);
  EXPECT_EQ(s.implausible_replies, 3u);  // the three that confirmed it
  const MappingSnapshot snap = client.snapshot();
  ASSERT_TRUE(snap.valid);
  const std::int64_t server_now =
      snap.model.to_server(sync::ClientTime::from_ns(raw_ns())).ns() - realtime_ns();
  EXPECT_NEAR(static_cast<double>(server_now), static_cast<double>(kStep), 10e6);
}

// A small step (the demo's 8 ms) is below the threshold: used at once, not held.
TEST(SyncClientHostile, SmallStepsAreNotHeld) {
  FakeServer server(native_answer([](std::size_t i, std::int64_t now) {
    const std::int64_t shift = i >= 40 ? 8'000'000 : 0;
    return std::make_optional(std::make_pair(now + shift, realtime_ns() + shift));
  }));
  SyncClient client(client_options(server.endpoint(), 1.5));
  run_client(client);
  EXPECT_EQ(client.stats().implausible_replies, 0u);
  EXPECT_GT(client.stats().upsets, 0u);  // TICSync+ saw the step itself
}

// Fault 3 (daemon side): while the server is unreachable the daemon reports holdover,
// and once it answers again, its status recovers.
TEST(SyncClientHostile, OutageShowsHoldoverAndRecovers) {
  TimeServerOptions so;
  so.listen = {loopback(0)};
  auto server = std::make_unique<TimeServer>(so);
  const Endpoint where = server->endpoints().at(0);
  std::atomic<bool> server_stop{false};
  auto server_thread = std::make_unique<std::thread>([&] { server->run(server_stop); });
  auto stop_server = [&] {
    server_stop = true;
    server_thread->join();
    server.reset();
  };

  SyncClientOptions o = client_options(where, 7.0);
  o.request_timeout_s = 0.2;
  SyncClient client(o);
  EXPECT_EQ(client.holdover_after_ns(), 1'000'000'000);  // max(1 s, 3 x 0.1 s + 0.2 s)
  std::atomic<bool> stop{false};
  std::thread t([&] { client.run(stop); });
  auto status = [&] {
    const std::string j = client.status_json();
    const auto at = j.find("\"status\":\"") + 10;
    return j.substr(at, j.find('"', at) - at);
  };
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const std::string before = status();
  stop_server();  // the port now refuses
  int holdover = 0;
  for (int i = 0; i < 30; ++i) {  // 3 s
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    holdover += status() == "holdover";
  }
  server_stop = false;
  so.listen = {where};
  server = std::make_unique<TimeServer>(so);
  server_thread = std::make_unique<std::thread>([&] { server->run(server_stop); });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::string after = status();
  t.join();
  stop_server();
  const SyncClientStats s = client.stats();
  EXPECT_NE(before, "holdover");
  EXPECT_GE(holdover, 15);  // from 1 s after the last exchange to the end of the outage
  EXPECT_NE(after, "holdover");
  EXPECT_EQ(s.outages, 1u);
  EXPECT_TRUE(client.snapshot().valid);
  EXPECT_GT(client.snapshot().bound.wander, 0);
}

}  // namespace
}  // namespace chronoscan::net
