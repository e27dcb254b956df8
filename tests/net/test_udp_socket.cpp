#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <iostream>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/net/udp_socket.hpp"
#include "support/net_helpers.hpp"

namespace cn = chronoscan::net;

namespace {

using chronoscan::testing::ep;
using chronoscan::testing::realtime_ns;

/// Binds [::1]:0, or nullopt when this host has no IPv6 loopback.
std::optional<cn::UdpSocket> bind_v6_loopback() {
  try {
    return cn::UdpSocket::bind(ep("[::1]:0"));
  } catch (const std::runtime_error&) {
    return std::nullopt;
  }
}

/// Waits up to 2 s for `s` to become readable and receives one datagram.
std::optional<cn::Datagram> receive_one(cn::UdpSocket& s, std::uint8_t* buf, std::size_t cap) {
  const auto ready = cn::wait_readable({s.fd()}, 2'000'000'000);
  if (ready.empty()) return std::nullopt;
  return s.receive(buf, cap);
}

TEST(UdpSocket, BindPortZeroGivesAnEphemeralPort) {
  auto s = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  ASSERT_TRUE(s);
  EXPECT_EQ(s.family(), AF_INET);
  const auto local = s.local_endpoint();
  EXPECT_EQ(local.family(), AF_INET);
  EXPECT_NE(local.port(), 0);
  EXPECT_EQ(local.to_string(), "127.0.0.1:" + std::to_string(local.port()));
}

TEST(UdpSocket, BindFailuresNameTheAddressAndTheError) {
  auto s = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  const auto taken = s.local_endpoint();
  try {
    (void)cn::UdpSocket::bind(taken);  // SO_REUSEADDR is off
    FAIL() << "second bind succeeded";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(taken.to_string()), std::string::npos) << what;
    EXPECT_NE(what.find("Address already in use"), std::string::npos) << what;
  }
  try {
    (void)cn::UdpSocket::bind(ep("192.0.2.1:0"));  // TEST-NET-1: not a local address
    std::cout << "[ note     ] bind to 192.0.2.1 succeeded (net.ipv4.ip_nonlocal_bind?)\n";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bind 192.0.2.1:0"), std::string::npos) << what;
    EXPECT_NE(what.find("Cannot assign requested address"), std::string::npos) << what;
  }
  EXPECT_THROW((void)cn::UdpSocket::bind(cn::Endpoint{}), std::invalid_argument);
  EXPECT_THROW((void)cn::UdpSocket::unbound(AF_UNIX), std::invalid_argument);
}

TEST(UdpSocket, MoveTransfersOwnership) {
  auto a = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  const int fd = a.fd();
  cn::UdpSocket b(std::move(a));
  EXPECT_EQ(a.fd(), -1);  // NOLINT(bugprone-use-after-move): documented moved-from state
  EXPECT_FALSE(a);
  EXPECT_EQ(b.fd(), fd);
  cn::UdpSocket c;
  EXPECT_FALSE(c);
  c = std::move(b);
  EXPECT_EQ(c.fd(), fd);
  EXPECT_EQ(b.fd(), -1);  // NOLINT(bugprone-use-after-move)
  { cn::UdpSocket d(std::move(c)); }
  // Destroying the owner closed the descriptor.
  EXPECT_EQ(fcntl(fd, F_GETFD), -1);
  EXPECT_EQ(errno, EBADF);
}

TEST(UdpSocket, ReceiveWithNothingWaitingReturnsNullopt) {
  auto s = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  std::uint8_t buf[16];
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(s.receive(buf, sizeof buf).has_value());
  // Even on a blocking socket: receive() never waits.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(2000));
}

TEST(UdpSocket, LoopbackRoundTripWithKernelTimestamps) {
  auto rx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  ASSERT_TRUE(rx.enable_kernel_timestamps());
  auto tx = cn::UdpSocket::unbound(AF_INET);
  const std::vector<std::uint8_t> payload{1, 2, 3, 4, 5, 6, 7, 8, 9};
  std::uint8_t buf[64];
  // The kernel stamp must lie between a clock reading before the send and one after the
  // receive, every time; it should be within a few ms of the latter (the best of 5 tries,
  // so that one unlucky preemption of this thread does not fail the test).
  std::int64_t best_age = std::numeric_limits<std::int64_t>::max();
  for (int i = 0; i < 5; ++i) {
    const std::int64_t before = realtime_ns();
    ASSERT_TRUE(tx.send_to(payload.data(), payload.size(), rx.local_endpoint()));
    const auto d = receive_one(rx, buf, sizeof buf);
    const std::int64_t after = realtime_ns();
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(d->size, payload.size());
    EXPECT_FALSE(d->truncated);
    EXPECT_TRUE(std::equal(payload.begin(), payload.end(), buf));
    EXPECT_EQ(d->from.family(), AF_INET);
    EXPECT_EQ(d->from.port(), tx.local_endpoint().port());  // auto-bound on the first send
    EXPECT_EQ(d->from, ep("127.0.0.1:" + std::to_string(tx.local_endpoint().port())));
    ASSERT_TRUE(d->kernel_timestamp);
    EXPECT_GE(d->kernel_realtime_ns, before);
    EXPECT_LE(d->kernel_realtime_ns, after);
    best_age = std::min(best_age, after - d->kernel_realtime_ns);
  }
  EXPECT_LT(best_age, 5'000'000) << "kernel stamp " << best_age << " ns before the receive";
}

TEST(UdpSocket, NoKernelTimestampUnlessEnabled) {
  auto rx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  auto tx = cn::UdpSocket::unbound(AF_INET);
  const std::uint8_t byte = 42;
  ASSERT_TRUE(tx.send_to(&byte, 1, rx.local_endpoint()));
  std::uint8_t buf[4];
  const auto d = receive_one(rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_FALSE(d->kernel_timestamp);
  EXPECT_EQ(d->size, 1u);
  EXPECT_EQ(buf[0], 42);
}

TEST(UdpSocket, EmptyDatagramIsADatagram) {
  auto rx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  auto tx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  ASSERT_TRUE(tx.send_to(nullptr, 0, rx.local_endpoint()));
  std::uint8_t buf[4];
  const auto d = receive_one(rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->size, 0u);
  EXPECT_FALSE(d->truncated);
  EXPECT_EQ(d->from, tx.local_endpoint());
  EXPECT_FALSE(rx.receive(buf, sizeof buf).has_value());
}

TEST(UdpSocket, OversizedDatagramIsReportedTruncated) {
  auto rx = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  auto tx = cn::UdpSocket::unbound(AF_INET);
  std::vector<std::uint8_t> payload(1000);
  std::iota(payload.begin(), payload.end(), 0);
  ASSERT_TRUE(tx.send_to(payload.data(), payload.size(), rx.local_endpoint()));
  ASSERT_TRUE(tx.send_to(payload.data(), 10, rx.local_endpoint()));
  std::uint8_t buf[10];
  auto d = receive_one(rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_TRUE(d->truncated);
  EXPECT_EQ(d->size, sizeof buf);
  EXPECT_TRUE(std::equal(buf, buf + sizeof buf, payload.begin()));
  // The rest of that datagram is gone; the next one is whole (exactly the capacity).
  d = receive_one(rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_FALSE(d->truncated);
  EXPECT_EQ(d->size, 10u);
}

TEST(UdpSocket, Ipv6Loopback) {
  auto rx = bind_v6_loopback();
  if (!rx) GTEST_SKIP() << "no IPv6 loopback on this host";
  ASSERT_TRUE(rx->enable_kernel_timestamps());
  const auto to = rx->local_endpoint();
  EXPECT_EQ(to.to_string(), "[::1]:" + std::to_string(to.port()));
  auto tx = cn::UdpSocket::unbound(AF_INET6);
  tx.bind_any();
  const auto from = tx.local_endpoint();
  EXPECT_EQ(from.family(), AF_INET6);
  EXPECT_NE(from.port(), 0);
  const std::uint8_t data[3] = {7, 8, 9};
  ASSERT_TRUE(tx.send_to(data, sizeof data, to));
  std::uint8_t buf[8];
  const auto d = receive_one(*rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->size, 3u);
  EXPECT_EQ(d->from.to_string(), "[::1]:" + std::to_string(from.port()));
  EXPECT_TRUE(d->kernel_timestamp);
}

TEST(UdpSocket, Ipv6WildcardIsDualStack) {
  if (!bind_v6_loopback()) GTEST_SKIP() << "no IPv6 on this host";
  auto rx = cn::UdpSocket::bind(ep("[::]:0"));
  const auto port = rx.local_endpoint().port();
  auto tx = cn::UdpSocket::unbound(AF_INET);
  const std::uint8_t byte = 1;
  ASSERT_TRUE(tx.send_to(&byte, 1, ep("127.0.0.1:" + std::to_string(port))));
  std::uint8_t buf[4];
  const auto d = receive_one(rx, buf, sizeof buf);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->from.to_string(),
            "[::ffff:127.0.0.1]:" + std::to_string(tx.local_endpoint().port()));
  // Replies to the mapped address reach the IPv4 socket.
  ASSERT_TRUE(rx.send_to(&byte, 1, d->from));
  EXPECT_TRUE(receive_one(tx, buf, sizeof buf).has_value());
}

TEST(UdpSocket, SendToTheWrongFamilyThrowsNamingTheDestination) {
  auto s = cn::UdpSocket::unbound(AF_INET);
  const std::uint8_t byte = 0;
  try {
    (void)s.send_to(&byte, 1, ep("[::1]:9"));
    FAIL() << "sendto of an IPv6 address on an IPv4 socket succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("[::1]:9"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)s.send_to(&byte, 1, cn::Endpoint{}), std::invalid_argument);
}

TEST(UdpSocket, NonblockingToggle) {
  auto s = cn::UdpSocket::unbound(AF_INET);
  EXPECT_EQ(fcntl(s.fd(), F_GETFL) & O_NONBLOCK, 0);
  s.set_nonblocking(true);
  EXPECT_NE(fcntl(s.fd(), F_GETFL) & O_NONBLOCK, 0);
  s.set_nonblocking(false);
  EXPECT_EQ(fcntl(s.fd(), F_GETFL) & O_NONBLOCK, 0);
  s.set_receive_buffer(1 << 20);  // best effort, must not throw
  int size = 0;
  socklen_t len = sizeof size;
  ASSERT_EQ(getsockopt(s.fd(), SOL_SOCKET, SO_RCVBUF, &size, &len), 0);
  EXPECT_GT(size, 0);
}

TEST(WaitReadable, ReportsWhichDescriptorIsReady) {
  auto a = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  auto b = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  EXPECT_TRUE(cn::wait_readable({a.fd(), b.fd()}, 0).empty());
  const std::uint8_t byte = 5;
  ASSERT_TRUE(a.send_to(&byte, 1, b.local_endpoint()));
  auto ready = cn::wait_readable({a.fd(), -1, b.fd()}, 2'000'000'000);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0], 2u);
  ASSERT_TRUE(b.send_to(&byte, 1, a.local_endpoint()));
  // Level-triggered: both stay ready until read.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  do {
    ready = cn::wait_readable({a.fd(), b.fd()}, 100'000'000);
  } while (ready.size() < 2 && std::chrono::steady_clock::now() < deadline);
  EXPECT_EQ(ready, (std::vector<std::size_t>{0, 1}));
}

TEST(WaitReadable, TimesOut) {
  auto a = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(cn::wait_readable({a.fd()}, 20'000'000).empty());
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(elapsed, std::chrono::milliseconds(19));
  EXPECT_LT(elapsed, std::chrono::seconds(5));
  EXPECT_TRUE(cn::wait_readable({}, 1'000'000).empty());
}

TEST(WaitReadable, ClosedDescriptorThrows) {
  int fd = -1;
  {
    auto s = cn::UdpSocket::unbound(AF_INET);
    fd = s.fd();
  }
  EXPECT_THROW((void)cn::wait_readable({fd}, 0), std::runtime_error);
}

}  // namespace
