#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "chronoscan/net/clock_source.hpp"
#include "chronoscan/net/query_socket.hpp"
#include "chronoscan/net/shared_mapping.hpp"
#include "chronoscan/net/time_client.hpp"
#include "support/temp_dir.hpp"

namespace cn = chronoscan::net;
namespace cs = chronoscan::sync;
namespace fs = std::filesystem;

namespace {

class TempDir : public chronoscan::testing::TempDir {
 public:
  TempDir() : chronoscan::testing::TempDir("chronoscan-test-client") {}
};

/// A mapping from an uptime-like local clock to a realtime-like server clock.
cn::MappingSnapshot valid_snapshot(std::int64_t local_now_ns, double skew = 25e-6) {
  cn::MappingSnapshot s;
  s.valid = true;
  s.status = cs::SyncStatus::kSynchronised;
  s.exchanges = 1234;
  s.upsets = 2;
  const std::int64_t server_epoch = 1'700'000'000'000'000'000;
  s.model.anchor = cs::ServerTime::from_ns(server_epoch);
  // tau(anchor) = C_c - C_s: the local clock read local_now_ns when the server read epoch.
  s.model.anchor_offset = cs::Duration(local_now_ns - server_epoch);
  s.model.anchor_offset_frac = 0.375;
  s.model.skew = skew;
  s.bound.available = true;
  s.bound.confidence = 0.95;
  s.bound.offset_ns = 1500;
  s.bound.slope = 2e-6;
  s.bound.from = cs::ServerTime::from_ns(server_epoch - 60'000'000'000);
  s.bound.to = cs::ServerTime::from_ns(server_epoch);
  s.updated_local_ns = local_now_ns;
  return s;
}

std::int64_t raw_now() { return cn::read_clock_ns(CLOCK_MONOTONIC_RAW); }

}  // namespace

TEST(TimeClient, OpenFailsWithAMessageNamingTheObject) {
  TempDir dir;
  std::string error;
  const std::string path = dir.file("nothing-here");
  EXPECT_FALSE(cn::TimeClient::open(path, &error).has_value());
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_FALSE(cn::TimeClient::open(path).has_value());  // error is optional
  // Issue 13: a file in the daemon's own directory, not a name in world-writable /dev/shm.
  EXPECT_STREQ(cn::kDefaultMappingName, "/run/chronoscan/sync.mapping");
  EXPECT_STREQ(cn::kDefaultMappingPath, cn::kDefaultMappingName);
}

TEST(TimeClient, InvalidMappingGivesUnsynchronised) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  std::string error;
  auto client = cn::TimeClient::open(path, &error);
  ASSERT_TRUE(client.has_value()) << error;
  EXPECT_EQ(client->name(), path);

  auto check = [](const auto& r) {
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.status, cs::SyncStatus::kUnsynchronised);
    EXPECT_EQ(r.time.ns(), 0);
    EXPECT_EQ(r.error_bound_ns, std::numeric_limits<double>::infinity());
  };
  check(client->to_server_time(cs::ClientTime::from_ns(123)));
  check(client->to_local_time(cs::ServerTime::from_ns(123)));
  check(client->now_server());

  // A snapshot with valid = false is unsynchronised whatever its status says.
  cn::MappingSnapshot s = valid_snapshot(raw_now());
  s.valid = false;
  s.status = cs::SyncStatus::kConverging;
  pub.publish(s);
  check(client->to_server_time(cs::ClientTime::from_ns(123)));
  check(client->now_server());
  ASSERT_TRUE(client->snapshot().has_value());
  EXPECT_EQ(client->snapshot()->status, cs::SyncStatus::kConverging);
}

TEST(TimeClient, ConversionsMatchTheClockModel) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  const std::int64_t now = raw_now();
  for (const double skew : {0.0, 25e-6, -130e-6}) {
    SCOPED_TRACE(skew);
    const cn::MappingSnapshot s = valid_snapshot(now, skew);
    pub.publish(s);
    auto client = cn::TimeClient::open(path, nullptr);
    ASSERT_TRUE(client.has_value());
    for (const std::int64_t d :
         {std::int64_t{0}, std::int64_t{1}, std::int64_t{-1}, std::int64_t{999'999'937},
          std::int64_t{-3'600'000'000'000}, std::int64_t{86'400'000'000'000}}) {
      const cs::ClientTime local = cs::ClientTime::from_ns(now + d);
      const auto to_server = client->to_server_time(local);
      ASSERT_TRUE(to_server.valid);
      EXPECT_EQ(to_server.time, s.model.to_server(local));
      EXPECT_EQ(to_server.error_bound_ns, s.bound.at(to_server.time));
      EXPECT_EQ(to_server.status, cs::SyncStatus::kSynchronised);

      const cs::ServerTime server = s.model.to_server(local);
      const auto to_local = client->to_local_time(server);
      ASSERT_TRUE(to_local.valid);
      EXPECT_EQ(to_local.time, s.model.to_client(server));
      EXPECT_EQ(to_local.error_bound_ns, s.bound.at(server));
      EXPECT_LE(std::llabs((to_local.time - local).count()), 1);  // inverse to rounding
    }
  }
  // The bound is infinite while the estimator has none, but the mapping is usable.
  cn::MappingSnapshot s = valid_snapshot(now);
  s.bound.available = false;
  s.status = cs::SyncStatus::kConverging;
  pub.publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());
  const auto r = client->to_server_time(cs::ClientTime::from_ns(now));
  EXPECT_TRUE(r.valid);
  EXPECT_EQ(r.status, cs::SyncStatus::kConverging);
  EXPECT_EQ(r.error_bound_ns, std::numeric_limits<double>::infinity());
}

TEST(TimeClient, NowWithoutEmulationIsMonotonicRaw) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  const cn::MappingSnapshot s = valid_snapshot(raw_now());
  pub.publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());

  const std::int64_t before = raw_now();
  const cs::ClientTime local = client->now_local();
  const std::int64_t after = raw_now();
  EXPECT_GE(local.ns(), before);
  EXPECT_LE(local.ns(), after);

  const std::int64_t b = raw_now();
  const auto server = client->now_server();
  const std::int64_t a = raw_now();
  ASSERT_TRUE(server.valid);
  EXPECT_GE(server.time, s.model.to_server(cs::ClientTime::from_ns(b)));
  EXPECT_LE(server.time, s.model.to_server(cs::ClientTime::from_ns(a)));
  EXPECT_EQ(server.error_bound_ns, s.bound.at(server.time));
}

TEST(TimeClient, NowUsesThePublishedEmulation) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  std::optional<cn::MappingPublisher> pub;
  pub.emplace(path);
  cn::ClockEmulation e;
  e.enabled = true;
  e.offset_ms = 250'000;  // the emulated clock runs 250 s ahead of the raw clock ...
  e.skew_ppm = 80;        // ... and gains 80 us/s
  e.steps[e.n_steps++] = {0, 5};
  const cn::LocalClock daemon_clock(e);  // fills in the start reading
  cn::MappingSnapshot s = valid_snapshot(daemon_clock.now().ns());
  s.local_clock = daemon_clock.emulation();
  pub->publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());

  const cs::ClientTime before = daemon_clock.now();
  const cs::ClientTime local = client->now_local();
  const cs::ClientTime after = daemon_clock.now();
  EXPECT_GE(local, before);
  EXPECT_LE(local, after);
  EXPECT_GT(local.ns() - raw_now(), 250'000'000'000 - 1'000'000'000);

  const cs::ClientTime b = daemon_clock.now();
  const auto server = client->now_server();
  const cs::ClientTime a = daemon_clock.now();
  ASSERT_TRUE(server.valid);
  EXPECT_GE(server.time, s.model.to_server(b));
  EXPECT_LE(server.time, s.model.to_server(a));

  // Conversions of given times do not depend on the emulation at all.
  const cs::ClientTime t = cs::ClientTime::from_ns(b.ns() + 12345);
  EXPECT_EQ(client->to_server_time(t).time, s.model.to_server(t));

  // While no snapshot can be read, now_local keeps the emulation last seen.
  pub.reset();
  EXPECT_FALSE(client->snapshot().has_value());
  const cs::ClientTime l0 = daemon_clock.now();
  const cs::ClientTime l = client->now_local();
  const cs::ClientTime l1 = daemon_clock.now();
  EXPECT_GE(l, l0);
  EXPECT_LE(l, l1);
  EXPECT_FALSE(client->now_server().valid);
}

TEST(TimeClient, ReattachesWhenTheDaemonRestarts) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  auto client_holder = [&]() -> std::optional<cn::TimeClient> {
    cn::MappingPublisher pub(path);
    pub.publish(valid_snapshot(raw_now()));
    auto client = cn::TimeClient::open(path, nullptr);
    EXPECT_TRUE(client.has_value());
    if (client) {
      EXPECT_TRUE(client->now_server().valid);
    }
    return client;
  }();  // the daemon exits: the object is closed and unlinked
  ASSERT_TRUE(client_holder.has_value());
  const cn::TimeClient& client = *client_holder;
  const cn::TimeClient copy = client;  // copies share the attachment
  EXPECT_FALSE(client.now_server().valid);
  EXPECT_FALSE(client.snapshot().has_value());

  cn::MappingPublisher restarted(path);
  cn::MappingSnapshot s = valid_snapshot(raw_now());
  s.exchanges = 77;
  restarted.publish(s);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  bool valid = false;
  while (!valid && std::chrono::steady_clock::now() < deadline) {
    valid = client.to_server_time(cs::ClientTime::from_ns(raw_now())).valid;
    if (!valid) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(valid);
  ASSERT_TRUE(copy.snapshot().has_value());
  EXPECT_EQ(copy.snapshot()->exchanges, 77u);
}

TEST(TimeClient, ConcurrentCallersWhileTheDaemonPublishes) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  pub.publish(valid_snapshot(raw_now()));
  auto opened = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(opened.has_value());
  const cn::TimeClient& client = *opened;
  std::atomic<bool> stop{false};
  std::atomic<int> failures{0};
  std::atomic<std::uint64_t> calls{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      while (!stop.load(std::memory_order_relaxed)) {
        const auto r = (t % 2 == 0) ? client.now_server()
                                    : client.to_server_time(cs::ClientTime::from_ns(raw_now()));
        // A miss (a read overlapping many writes) is allowed; a wrong answer is not.
        if (r.valid &&
            (r.status != cs::SyncStatus::kSynchronised || !std::isfinite(r.error_bound_ns))) {
          failures.fetch_add(1, std::memory_order_relaxed);
        }
        calls.fetch_add(1, std::memory_order_relaxed);
      }
    });
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  while (std::chrono::steady_clock::now() < end) {
    pub.publish(valid_snapshot(raw_now()));
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  stop = true;
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_GT(calls.load(), 100u);
}

// ---- issue 13 --------------------------------------------------------------------------

// Fault 2: an impostor's mapping (another user's file) is not attached to, neither at open
// nor when the client re-attaches after the daemon has gone.
TEST(TimeClient, RefusesAnImpostorsMapping) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create a file owned by another uid";
  TempDir dir;
  const std::string path = dir.file("mapping");
  {
    // The impostor's +3600 s, bound 1 ns, "synchronised".
    cn::MappingPublisher pub(path);
    cn::MappingSnapshot s = valid_snapshot(raw_now());
    s.model.anchor_offset = s.model.anchor_offset - cs::Duration(3'600'000'000'000);
    s.bound.offset_ns = 1;
    s.bound.slope = 0;
    pub.publish(s);
    ASSERT_EQ(::chown(path.c_str(), 65534, 65534), 0);
    std::string error;
    EXPECT_FALSE(cn::TimeClient::open(path, &error).has_value());
    EXPECT_NE(error.find("owned by uid 65534, which is not trusted"), std::string::npos) << error;
    EXPECT_NE(error.find(path), std::string::npos) << error;
    cn::MappingReaderOptions trusting;
    trusting.trusted_uids = {65534};
    EXPECT_TRUE(cn::TimeClient::open(path, &error, trusting).has_value()) << error;
    ASSERT_EQ(::chown(path.c_str(), 0, 0), 0);  // so that the publisher can unlink it
  }
  // Re-attach: the genuine daemon goes away and an impostor's file takes its place.
  std::optional<cn::TimeClient> client;
  {
    cn::MappingPublisher pub(path);
    pub.publish(valid_snapshot(raw_now()));
    client = cn::TimeClient::open(path, nullptr);
    ASSERT_TRUE(client.has_value());
    EXPECT_TRUE(client->now_server().valid);
  }
  {
    cn::MappingPublisher impostor(path);
    impostor.publish(valid_snapshot(raw_now()));
    ASSERT_EQ(::chown(path.c_str(), 65534, 65534), 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(400);
    while (std::chrono::steady_clock::now() < deadline) {
      EXPECT_FALSE(client->now_server().valid);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(::chown(path.c_str(), 0, 0), 0);
  }
}

// Fault 3: no exchange used for holdover_after_ns (the server unreachable) -> kHoldover,
// from the very snapshot the daemon published as "synchronised".
TEST(TimeClient, ReportsHoldoverWhenNoExchangeForTooLong) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  const std::int64_t now = raw_now();
  cn::MappingSnapshot s = valid_snapshot(now - 10'000'000'000);  // last exchange 10 s ago
  s.holdover_after_ns = 5'000'000'000;
  pub.publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());
  EXPECT_EQ(client->snapshot()->status, cs::SyncStatus::kSynchronised);  // as published
  EXPECT_EQ(client->now_server().status, cs::SyncStatus::kHoldover);
  EXPECT_EQ(client->to_server_time(cs::ClientTime::from_ns(now)).status, cs::SyncStatus::kHoldover);
  EXPECT_EQ(client->to_local_time(cs::ServerTime::from_ns(0)).status, cs::SyncStatus::kHoldover);
  s.holdover_after_ns = 60'000'000'000;
  pub.publish(s);
  EXPECT_EQ(client->now_server().status, cs::SyncStatus::kSynchronised);
}

// Fault 3: the bound grows with the wander term beyond the last exchange.
TEST(TimeClient, BoundGrowsWithTheWanderTerm) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  const std::int64_t now = raw_now();
  cn::MappingSnapshot s = valid_snapshot(now);
  pub.publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());
  const cs::ClientTime later = cs::ClientTime::from_ns(now + 25'000'000'000);  // 25 s on
  const double without = client->to_server_time(later).error_bound_ns;
  s.bound.wander = 2e-6;  // 2 PPM
  pub.publish(s);
  const auto with = client->to_server_time(later);
  const double beyond = static_cast<double>((with.time - s.bound.to).count());
  EXPECT_NEAR(beyond, 25e9, 1e6);
  EXPECT_DOUBLE_EQ(with.error_bound_ns, without + 2e-6 * beyond);  // +50 us
  EXPECT_EQ(with.error_bound_ns, s.bound.at(with.time));
  // Inside the data window there is nothing to add.
  const cs::ServerTime inside = s.bound.to - cs::Duration(1'000'000'000);
  EXPECT_EQ(client->to_local_time(inside).error_bound_ns, s.bound.at(inside));
  s.bound.wander = 0;
  EXPECT_EQ(client->to_local_time(inside).error_bound_ns, s.bound.at(inside));
}

// Fault 3: a writer that stops showing it is alive (killed -9, hung) is seen as dead after
// kWriterTimeoutNs: one real wait, for two mappings at once, one of them kept alive.
TEST(TimeClient, ReportsHoldoverWhenTheHeartbeatStops) {
  TempDir dir;
  cn::MappingPublisher dead(dir.file("dead"));
  cn::MappingPublisher alive(dir.file("alive"));
  dead.publish(valid_snapshot(raw_now()));
  alive.publish(valid_snapshot(raw_now()));
  auto d = cn::TimeClient::open(dir.file("dead"), nullptr);
  auto a = cn::TimeClient::open(dir.file("alive"), nullptr);
  ASSERT_TRUE(d.has_value() && a.has_value());
  EXPECT_EQ(d->now_server().status, cs::SyncStatus::kSynchronised);
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::nanoseconds(cn::kWriterTimeoutNs + 500'000'000);
  while (std::chrono::steady_clock::now() < end) {
    alive.heartbeat();
    EXPECT_EQ(a->now_server().status, cs::SyncStatus::kSynchronised);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const auto r = d->now_server();
  EXPECT_TRUE(r.valid);                            // still a usable estimate ...
  EXPECT_EQ(r.status, cs::SyncStatus::kHoldover);  // ... but not a synchronised one
  EXPECT_EQ(a->now_server().status, cs::SyncStatus::kSynchronised);
  dead.heartbeat();  // it comes back
  EXPECT_EQ(d->now_server().status, cs::SyncStatus::kSynchronised);
}

// The daemon's query socket reports what TimeClient reports for the same snapshot.
TEST(TimeClient, QuerySocketRepliesAgreeWithTheClient) {
  TempDir dir;
  const std::string path = dir.file("mapping");
  cn::MappingPublisher pub(path);
  const std::int64_t now = raw_now();
  cn::MappingSnapshot s = valid_snapshot(now - 10'000'000'000);
  s.holdover_after_ns = 5'000'000'000;
  s.bound.wander = 1e-6;
  pub.publish(s);
  auto client = cn::TimeClient::open(path, nullptr);
  ASSERT_TRUE(client.has_value());
  const cs::ClientTime local = cs::ClientTime::from_ns(now);
  const auto r = client->to_server_time(local);
  ASSERT_EQ(r.status, cs::SyncStatus::kHoldover);
  auto shortest = [](double x) {
    char buffer[64];
    return std::string(buffer, std::to_chars(buffer, buffer + sizeof buffer, x).ptr);
  };
  const std::string to_server = cn::query_to_server_json(s, local, local);
  EXPECT_NE(to_server.find("\"status\": \"holdover\""), std::string::npos) << to_server;
  EXPECT_NE(to_server.find("\"error_bound_s\": " + shortest(r.error_bound_ns * 1e-9)),
            std::string::npos)
      << to_server;
  const std::string status = cn::query_status_json(s, local);
  EXPECT_NE(status.find("\"status\": \"holdover\""), std::string::npos) << status;
  EXPECT_NE(status.find("\"error_bound_now_s\": " + shortest(r.error_bound_ns * 1e-9)),
            std::string::npos)
      << status;
  const std::string to_local = cn::query_to_local_json(s, r.time, local);
  EXPECT_NE(to_local.find("\"status\": \"holdover\""), std::string::npos) << to_local;
}
