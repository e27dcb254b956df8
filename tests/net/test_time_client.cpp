#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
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
  EXPECT_STREQ(cn::kDefaultMappingName, "/chronoscan-sync");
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
