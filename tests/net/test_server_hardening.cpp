// Issue 13, fault 1: one datagram must never stop the server, and replay protection must
// survive a restart.
//
// A request "from port 0" or from a broadcast address cannot be sent with an ordinary
// socket, so those tests run in a child process inside a fresh network namespace
// (unshare(CLONE_NEWNET), needs CAP_SYS_ADMIN: skipped with the reason otherwise) and
// send hand-built IPv4+UDP datagrams through a raw socket (IP_HDRINCL) over its `lo`.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/ntp_packet.hpp"
#include "chronoscan/net/replay_state.hpp"
#include "chronoscan/net/time_server.hpp"
#include "chronoscan/net/udp_socket.hpp"
#include "support/raw_udp.hpp"

namespace cn = chronoscan::net;
namespace fs = std::filesystem;

namespace {

cn::Endpoint ep(const std::string& text) {
  std::string error;
  const auto e = cn::parse_endpoint(text, &error);
  if (!e) throw std::invalid_argument(error);
  return *e;
}

cn::Key test_key() {
  std::string error;
  auto k = cn::Key::from_hex("00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff", 7,
                             &error);
  if (!k) throw std::runtime_error(error);
  return *k;
}

std::vector<std::uint8_t> native_request(const cn::Key* key, std::uint32_t client_id,
                                         std::uint64_t sequence) {
  cn::NativePacket p;
  p.type = cn::NativeType::kRequest;
  p.client_id = client_id;
  p.sequence = sequence;
  p.t0 = 1'000'000'000LL + static_cast<std::int64_t>(sequence);
  p.nonce = sequence * 0x9E3779B97F4A7C15ull;
  std::vector<std::uint8_t> out(cn::kNativeAuthSize);
  out.resize(cn::encode_native(p, key, out.data(), out.size()));
  return out;
}

std::vector<std::uint8_t> ntp_request() {
  const cn::NtpPacket q = cn::make_ntp_request(cn::NtpTimestamp{0x12345678u, 0x9abcdef0u});
  std::vector<std::uint8_t> out(128);
  out.resize(cn::encode_ntp(q, out.data(), out.size()));
  return out;
}

/// Polls `server` and reads `client` for up to ~1 s; true when a reply arrived.
bool exchange(cn::TimeServer& server, cn::UdpSocket& client, const std::vector<std::uint8_t>& req,
              const cn::Endpoint& to) {
  if (!client.send_to(req.data(), req.size(), to)) return false;
  std::uint8_t buf[256];
  for (int i = 0; i < 100; ++i) {
    server.poll_once(10'000'000);
    if (client.receive(buf, sizeof buf)) return true;
  }
  return false;
}

// ---- the child side of the namespace tests -------------------------------------------

/// Brings `lo` up in the current network namespace; "" or the error.
std::string bring_loopback_up() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::string("socket for SIOCSIFFLAGS: ") + std::strerror(errno);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  std::string error;
  if (::ioctl(fd, SIOCGIFFLAGS, &ifr) != 0) {
    error = std::string("SIOCGIFFLAGS lo: ") + std::strerror(errno);
  } else {
    ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP | IFF_RUNNING);
    if (::ioctl(fd, SIOCSIFFLAGS, &ifr) != 0) {
      error = std::string("SIOCSIFFLAGS lo up: ") + std::strerror(errno);
    }
  }
  ::close(fd);
  return error;
}

/// Sends `payload` as UDP from src_ip:src_port to 127.0.0.1:dst_port through a raw
/// socket. "" or the error.
std::string send_raw(const char* src_ip, std::uint16_t src_port, std::uint16_t dst_port,
                     const std::vector<std::uint8_t>& payload) {
  in_addr src{}, dst{};
  src.s_addr = inet_addr(src_ip);
  dst.s_addr = inet_addr("127.0.0.1");
  const std::string error = chronoscan::testing::send_raw_udp(src, src_port, dst, dst_port, 1,
                                                              [&](long) { return payload; });
  return error.empty() ? error : std::string("from ") + src_ip + ": " + error;
}

constexpr int kChildSkip = 77;

/// Runs `body` in a forked child inside a new network namespace with `lo` up. The child's
/// message (failure or skip reason) comes back through a pipe.
void run_in_netns(const std::function<std::string()>& body) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0) << std::strerror(errno);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0) << std::strerror(errno);
  if (pid == 0) {
    ::close(p[0]);
    int code = 0;
    std::string message;
    if (::unshare(CLONE_NEWNET) != 0) {
      message = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno) +
                " (needs CAP_SYS_ADMIN; run the tests as root)";
      code = kChildSkip;
    } else if (message = bring_loopback_up(); !message.empty()) {
      code = 1;
    } else {
      try {
        message = body();
      } catch (const std::exception& e) {
        message = std::string("exception: ") + e.what();
      }
      code = message.empty() ? 0 : 1;
    }
    (void)!::write(p[1], message.data(), message.size());
    ::close(p[1]);
    ::_exit(code);
  }
  ::close(p[1]);
  std::string message;
  char buf[512];
  for (ssize_t n; (n = ::read(p[0], buf, sizeof buf)) > 0;) message.append(buf, buf + n);
  ::close(p[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "child died (signal " << WTERMSIG(status) << ") " << message;
  if (WEXITSTATUS(status) == kChildSkip) GTEST_SKIP() << message;
  EXPECT_EQ(WEXITSTATUS(status), 0) << message;
}

std::string expect_counter(const char* what, std::uint64_t got, std::uint64_t want) {
  if (got == want) return {};
  return std::string(what) + " = " + std::to_string(got) + ", expected " + std::to_string(want);
}

}  // namespace

// ---- the unicast-source check --------------------------------------------------------

TEST(UnicastSource, AcceptsOrdinaryUnicastAddresses) {
  for (const char* s :
       {"127.0.0.1:123", "10.1.2.3:40000", "192.168.1.255:5", "223.255.255.254:1", "1.0.0.0:1",
        "[::1]:123", "[2001:db8::1]:9", "[fe80::1]:9", "[::ffff:127.0.0.1]:9"}) {
    EXPECT_TRUE(cn::is_unicast_source(ep(s))) << s;
  }
}

TEST(UnicastSource, RejectsPortZeroAndNonUnicastAddresses) {
  for (const char* s :
       {"127.0.0.1:0", "[::1]:0", "0.0.0.0:123", "0.1.2.3:123", "255.255.255.255:123",
        "224.0.0.1:123", "239.255.255.250:1900", "240.0.0.1:5", "[::]:123", "[ff02::1]:123",
        "[ff05::101]:9", "[::ffff:255.255.255.255]:9", "[::ffff:224.0.0.1]:9",
        "[::ffff:0.0.0.0]:9"}) {
    EXPECT_FALSE(cn::is_unicast_source(ep(s))) << s;
  }
  EXPECT_FALSE(cn::is_unicast_source(cn::Endpoint{}));
}

// ---- per-datagram send errors --------------------------------------------------------

TEST(UdpSocketSend, RefusedDestinationsReturnFalseWithTheErrnoInsteadOfThrowing) {
  auto s = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  const std::uint8_t byte = 0;
  int err = -1;
  // Port 0 (EINVAL) and the limited broadcast without SO_BROADCAST (EACCES): what a server
  // meets when it answers a spoofed source. Before the fix both threw.
  EXPECT_FALSE(s.send_to(&byte, 1, ep("127.0.0.1:0"), &err));
  EXPECT_EQ(err, EINVAL);
  auto any = cn::UdpSocket::bind(ep("0.0.0.0:0"));
  err = -1;
  EXPECT_FALSE(any.send_to(&byte, 1, ep("255.255.255.255:9"), &err));
  EXPECT_EQ(err, EACCES);
  EXPECT_TRUE(cn::is_per_datagram_send_error(EPERM));
  EXPECT_TRUE(cn::is_per_datagram_send_error(EHOSTUNREACH));
  EXPECT_FALSE(cn::is_per_datagram_send_error(EBADF));
  err = -1;
  EXPECT_TRUE(s.send_to(&byte, 1, s.local_endpoint(), &err));
  EXPECT_EQ(err, 0);
}

// ---- the server fed spoofed sources (network namespace + raw socket) -----------------

TEST(ServerHardening, RequestsFromPortZeroOrBroadcastAreDroppedAndTheServerKeepsServing) {
  run_in_netns([]() -> std::string {
    cn::TimeServerOptions o;
    o.listen = {ep("127.0.0.1:0")};
    cn::TimeServer server(o);
    const std::uint16_t port = server.endpoints().at(0).port();
    const auto native = native_request(nullptr, 11, 1);
    const auto ntp = ntp_request();
    // Each of these made the old server's sendto fail (EINVAL for port 0, EACCES for the
    // broadcast source) and the exception left poll_once.
    for (const auto& payload : {native, ntp}) {
      if (auto e = send_raw("127.0.0.1", 0, port, payload); !e.empty()) return e;
      if (auto e = send_raw("255.255.255.255", 40000, port, payload); !e.empty()) return e;
      if (auto e = send_raw("224.0.0.1", 40000, port, payload); !e.empty()) return e;
    }
    for (int i = 0; i < 20; ++i) server.poll_once(10'000'000);
    cn::ServerStats s = server.stats();
    // The kernel may drop martian sources on the way; port 0 always arrives over lo.
    if (s.received < 2) return "only " + std::to_string(s.received) + " spoofed datagrams arrived";
    if (auto e = expect_counter("dropped_bad_source", s.dropped_bad_source, s.received);
        !e.empty()) {
      return e;
    }
    if (s.answered_native + s.answered_ntp + s.send_failures != 0) {
      return "a spoofed request was worked on (answered or sent)";
    }
    if (server.status_json().find("\"dropped_bad_source\":" + std::to_string(s.received)) ==
        std::string::npos) {
      return "status_json lacks dropped_bad_source: " + server.status_json();
    }
    // Still serving an ordinary client, both protocols.
    auto client = cn::UdpSocket::bind(ep("127.0.0.1:0"));
    if (!exchange(server, client, native_request(nullptr, 12, 1), server.endpoints()[0])) {
      return "no native answer after the spoofed datagrams";
    }
    if (!exchange(server, client, ntp, server.endpoints()[0])) {
      return "no NTP answer after the spoofed datagrams";
    }
    return {};
  });
}

TEST(ServerHardening, KeyedNoNtpServerSurvivesAuthenticatedRequestsFromPortZeroAndReplays) {
  run_in_netns([]() -> std::string {
    const cn::Key key = test_key();
    cn::TimeServerOptions o;
    o.listen = {ep("127.0.0.1:0")};
    o.key = key;
    o.answer_ntp = false;
    cn::TimeServer server(o);
    const cn::Endpoint to = server.endpoints().at(0);
    // A captured authenticated request, first injected from port 0 (before the real one
    // arrives, so its sequence is new): the old server tried to answer it and threw.
    const auto captured = native_request(&key, 21, 5);
    if (auto e = send_raw("127.0.0.1", 0, to.port(), captured); !e.empty()) return e;
    for (int i = 0; i < 10; ++i) server.poll_once(10'000'000);
    if (auto e = expect_counter("dropped_bad_source", server.stats().dropped_bad_source, 1);
        !e.empty()) {
      return e;
    }
    // The genuine request is still answered (the spoofed copy consumed no sequence)...
    auto client = cn::UdpSocket::bind(ep("127.0.0.1:0"));
    if (!exchange(server, client, captured, to)) return "the genuine request was not answered";
    // ... and its replay, from an ordinary port or from port 0, is dropped.
    if (exchange(server, client, captured, to)) return "a replay was answered";
    if (auto e = send_raw("127.0.0.1", 0, to.port(), captured); !e.empty()) return e;
    for (int i = 0; i < 10; ++i) server.poll_once(10'000'000);
    const cn::ServerStats s = server.stats();
    if (auto e = expect_counter("dropped_replay", s.dropped_replay, 1); !e.empty()) return e;
    if (auto e = expect_counter("dropped_bad_source", s.dropped_bad_source, 2); !e.empty()) {
      return e;
    }
    if (!exchange(server, client, native_request(&key, 21, 6), to)) {
      return "the next sequence was not answered";
    }
    return {};
  });
}

// ---- the persistent replay window ----------------------------------------------------

namespace {

class ReplayStateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-replay-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  cn::TimeServerOptions options() const {
    cn::TimeServerOptions o;
    o.listen = {ep("127.0.0.1:0")};
    o.key = test_key();
    o.answer_ntp = false;
    o.replay_state_path = (dir_ / "replay.state").string();
    return o;
  }
  void write(const std::string& text) const {
    std::ofstream(dir_ / "replay.state", std::ios::binary) << text;
  }

  fs::path dir_;
};

}  // namespace

TEST_F(ReplayStateTest, RequestsCapturedBeforeARestartAreNotAnsweredAfterIt) {
  const cn::Key key = test_key();
  const auto captured = native_request(&key, 31, 1'000);
  auto client = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  {
    cn::TimeServer first(options());
    ASSERT_TRUE(exchange(first, client, captured, first.endpoints()[0]));
    ASSERT_TRUE(exchange(first, client, native_request(&key, 32, 7), first.endpoints()[0]));
  }  // destroyed: the state is saved
  ASSERT_TRUE(fs::exists(dir_ / "replay.state"));

  cn::TimeServer second(options());
  const cn::Endpoint to = second.endpoints()[0];
  EXPECT_FALSE(exchange(second, client, captured, to)) << "replayed after the restart";
  // Below the restored highest but never seen: also refused (the floor is the highest).
  EXPECT_FALSE(exchange(second, client, native_request(&key, 31, 999), to));
  EXPECT_EQ(second.stats().dropped_replay, 2u);
  EXPECT_TRUE(exchange(second, client, native_request(&key, 31, 1'001), to));
  EXPECT_TRUE(exchange(second, client, native_request(&key, 32, 8), to));
  EXPECT_TRUE(exchange(second, client, native_request(&key, 33, 1), to));  // a new client
  second.save_replay_state();
  const std::string saved = chronoscan::common::read_file((dir_ / "replay.state").string());
  EXPECT_NE(saved.find("\n31 1001\n"), std::string::npos) << saved;
  EXPECT_NE(saved.find("\n33 1\n"), std::string::npos) << saved;
}

TEST_F(ReplayStateTest, SavedFromTheServingLoopAboutOnceASecondWhileItChanges) {
  const cn::Key key = test_key();
  auto client = cn::UdpSocket::bind(ep("127.0.0.1:0"));
  cn::TimeServer server(options());
  ASSERT_TRUE(exchange(server, client, native_request(&key, 41, 5), server.endpoints()[0]));
  // No saving call from here: only the serving loop (poll_once) may write the file.
  for (int i = 0; i < 300 && server.stats().replay_state_saves == 0; ++i) {
    server.poll_once(10'000'000);
  }
  ASSERT_EQ(server.stats().replay_state_saves, 1u);
  const std::string saved = chronoscan::common::read_file((dir_ / "replay.state").string());
  EXPECT_NE(saved.find("\n41 5\n"), std::string::npos) << saved;
}

TEST_F(ReplayStateTest, ACorruptStateFileRefusesStartNamingFileAndLine) {
  write("chronoscan-replay-state 1\n# ok\n12 34\n12 x5\n");
  try {
    cn::TimeServer server(options());
    FAIL() << "started from a corrupt state file";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((dir_ / "replay.state").string() + ":4:"), std::string::npos) << what;
  }
  write("not a state file\n");
  EXPECT_THROW(cn::TimeServer{options()}, std::runtime_error);
  write("");
  EXPECT_THROW(cn::TimeServer{options()}, std::runtime_error);
  // A missing file is a first start, and the file is created at once...
  fs::remove(dir_ / "replay.state");
  EXPECT_NO_THROW(cn::TimeServer{options()});
  EXPECT_TRUE(fs::exists(dir_ / "replay.state"));
  // ... so a place where it cannot be written fails at start, naming it.
  cn::TimeServerOptions o = options();
  o.replay_state_path = (dir_ / "no-such-dir" / "replay.state").string();
  try {
    cn::TimeServer server(o);
    FAIL() << "started with an unwritable state file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(o.replay_state_path), std::string::npos) << e.what();
  }
}

TEST_F(ReplayStateTest, NeedsAKey) {
  cn::TimeServerOptions o = options();
  o.key.reset();
  EXPECT_NE(o.validate().find("replay_state_path"), std::string::npos);
  EXPECT_THROW(cn::TimeServer{o}, std::invalid_argument);
}

TEST(ReplayStateFormat, RoundTripsAndRejectsEveryDeviationWithTheLine) {
  const std::vector<cn::ReplayStateEntry> entries = {
      {0, 0}, {4294967295u, ~std::uint64_t{0}}, {17, 123456789}};
  std::string error;
  const auto back = cn::parse_replay_state(cn::format_replay_state(entries), 10, &error);
  ASSERT_TRUE(back) << error;
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[1].client_id, 4294967295u);
  EXPECT_EQ((*back)[1].highest_sequence, ~std::uint64_t{0});
  EXPECT_TRUE(cn::parse_replay_state("chronoscan-replay-state 1\r\n\n  # c\n 5\t6 \n", 1, &error));

  const struct {
    const char* text;
    const char* line;
  } bad[] = {
      {"", "line 1:"},
      {"chronoscan-replay-state 2\n1 2\n", "line 1:"},
      {"chronoscan-replay-state 1\n1\n", "line 2:"},
      {"chronoscan-replay-state 1\n1 2 3\n", "line 2:"},
      {"chronoscan-replay-state 1\n4294967296 2\n", "line 2:"},
      {"chronoscan-replay-state 1\n1 18446744073709551616\n", "line 2:"},
      {"chronoscan-replay-state 1\n-1 2\n", "line 2:"},
      {"chronoscan-replay-state 1\n1 +2\n", "line 2:"},
      {"chronoscan-replay-state 1\n1 2\n\n1 3\n", "line 4:"},
      {"chronoscan-replay-state 1\n1 2\n2 2\n3 2\n", "line 4:"},  // over the limit of 2
      {"chronoscan-replay-state 1\n1 2x\n", "line 2:"},
  };
  for (const auto& b : bad) {
    error.clear();
    EXPECT_FALSE(cn::parse_replay_state(b.text, 2, &error)) << b.text;
    EXPECT_EQ(error.rfind(b.line, 0), 0u) << b.text << " -> " << error;
  }
}

TEST(ReplayTable, FloorsWindowsAndABoundedTable) {
  cn::ReplayTable t(2, 64);
  t.restore({{1, 100}});
  EXPECT_FALSE(t.accept(1, 100));
  EXPECT_FALSE(t.accept(1, 50));
  EXPECT_FALSE(t.dirty());
  EXPECT_TRUE(t.accept(1, 101));
  EXPECT_TRUE(t.dirty());
  EXPECT_FALSE(t.accept(1, 101));
  EXPECT_TRUE(t.accept(2, 1));
  EXPECT_TRUE(t.accept(3, 1));  // evicts client 1, the least recently accepted
  EXPECT_EQ(t.size(), 2u);
  EXPECT_EQ(t.evicted(), 1u);
  const auto e = t.entries();
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].client_id, 2u);
  EXPECT_EQ(e[1].client_id, 3u);
  EXPECT_THROW(cn::ReplayTable(0), std::invalid_argument);
}
