// Live tests of the network time service: real server, impairment proxy, client daemon
// and chronyd processes on loopback, started and stopped by the tests themselves.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "chronoscan/net/auth.hpp"
#include "chronoscan/net/endpoint.hpp"
#include "chronoscan/net/native_packet.hpp"
#include "chronoscan/net/udp_socket.hpp"
#include "chronoscan/sync/exchange_csv.hpp"
#include "chronoscan/sync/time.hpp"
#include "support/child_process.hpp"

namespace fs = std::filesystem;
namespace cn = chronoscan::net;
namespace cs = chronoscan::sync;
using nlohmann::json;

namespace {

using chronoscan::testing::slurp;
using chronoscan::testing::wait_port;

int run(const std::string& args) {
  const std::string cmd = std::string("'") + CHRONOSCAN_CLI + "' " + args;
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// The CLI with `args` (shell words) in the background, its output appended to `log`.
class Background : public chronoscan::testing::ChildProcess {
 public:
  Background(const std::string& args, const fs::path& log)
      : ChildProcess({"/bin/sh", "-c", std::string("exec '") + CHRONOSCAN_CLI + "' " + args}, log) {
  }
  explicit Background(pid_t pid) : ChildProcess(pid) {}
};

int free_port() {
  auto s = cn::UdpSocket::bind(*cn::parse_endpoint("127.0.0.1:0", nullptr));
  return s.local_endpoint().port();
}

struct Row {
  double t;
  double err_ns;
  double bound_ns;
  std::string event;
};

// An estimates log with a true_server_time column, scored. Read here independently of the
// CLI's scorer (src/net/live_experiment.cpp) on purpose: the log format is the
// contract, and "anyone can compute the errors from the log" is what is tested.
std::vector<Row> read_estimates(const fs::path& path) {
  std::vector<Row> rows;
  std::istringstream in(slurp(path));
  std::string line;
  std::getline(in, line);
  std::optional<std::int64_t> first;
  while (std::getline(in, line)) {
    const auto f = cs::split_csv_line(line);
    if (f.size() < 7) continue;
    const auto local = cs::parse_seconds_ns(f[0]);
    const auto server = cs::parse_seconds_ns(f[1]);
    const auto truth = cs::parse_seconds_ns(f[6]);
    if (!local || !truth) continue;
    if (!first) first = *truth;  // true time: the emulated local clock may jump
    if (!server) continue;
    const auto bound = cs::parse_seconds_ns(f[2]);
    rows.push_back({1e-9 * static_cast<double>(*truth - *first),
                    static_cast<double>(*server - *truth),
                    bound ? static_cast<double>(*bound) : INFINITY, std::string(f[5])});
  }
  return rows;
}

class Live : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-live-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  fs::path dir_;
};

}  // namespace

// The impaired path (Weibull 2.52 / 350 us over 0.5 ms, 10 % loss, 5 % duplicates,
// 10 % reordering), one steady client (100 PPM, 250 ms) and one stepped by +-8 ms,
// +-500 ms and changing frequency by 50 PPM; chronyd alongside when installed. The
// frequency change at 30 s has 40 s before the first step: under the sanitizers, with the
// machine loaded, 32 s was once not enough (release builds take 7-13 s).
TEST_F(Live, ImpairedPathExperiment) {
  const fs::path out = dir_ / "exp";
  ASSERT_EQ(run("sync experiment --duration 106 --upset-spacing 10 --out '" + out.string() +
                "' > '" + (dir_ / "experiment.log").string() + "' 2>&1"),
            0)
      << slurp(dir_ / "experiment.log");
  const json r = json::parse(slurp(out / "results.json"));
  ASSERT_EQ(r["clients"].size(), 3u);
  for (int i : {0, 1}) {  // steady (100 PPM, 250 ms) and plain
    const json& c = r["clients"][i];
    EXPECT_LT(c["max_abs_error_ns_after_5s"].get<double>(), 1e6) << r.dump(2);
    EXPECT_LT(c["max_abs_error_ns_after_60s"].get<double>(), 100e3) << r.dump(2);
    EXPECT_GE(c["bound_coverage_after_10s"].get<double>(), 0.95) << r.dump(2);
  }
  const json& upsets = r["clients"][2];
  ASSERT_EQ(upsets["detections"].size(), 5u);
  for (const auto& d : upsets["detections"]) {
    ASSERT_TRUE(d["detected_after_s"].is_number()) << r.dump(2);
  }
  if (r["chrony"]["ran"].get<bool>()) {
    EXPECT_GT(r["chrony"]["updates"].get<int>(), 10) << r.dump(2);
  }
  const json server = json::parse(slurp(out / "server.json"));
  EXPECT_GT(server["answered_native"].get<int>(), 500);
  // Three clients and chronyd reach the server from the proxy's one address, under the
  // default per-address rate limit: it must not touch them.
  EXPECT_EQ(server.value("dropped_rate_limited", -1), 0) << server.dump();
}

// Hostile packets at a live authenticated server and at its client: all counted and
// dropped, and the client's estimate is untouched.
TEST_F(Live, BadPacketsAreCountedAndDropped) {
  const fs::path key = dir_ / "key";
  std::ofstream(key) << "7 00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n";
  const fs::path wrong_key = dir_ / "wrong";
  std::ofstream(wrong_key)
      << "7 ffeeddccbbaa99887766554433221100ffeeddccbbaa99887766554433221100\n";
  Background server("sync serve --listen 127.0.0.1:0 --key '" + key.string() + "' --status-json '" +
                        (dir_ / "server.json").string() + "'",
                    dir_ / "server.log");
  const int port = wait_port(dir_ / "server.log", "time on 127.0.0.1:");
  ASSERT_GT(port, 0) << slurp(dir_ / "server.log");
  Background client(
      "sync client --server 127.0.0.1:" + std::to_string(port) + " --key '" + key.string() +
          "' --shm none --duration 14 --emulate-skew-ppm 30 --emulate-offset-ms 40 --log-estimates "
          "'" +
          (dir_ / "est.csv").string() + "' --status-json '" + (dir_ / "client.json").string() + "'",
      dir_ / "client.log");
  std::this_thread::sleep_for(std::chrono::seconds(4));

  // Where the client listens: the server saw it.
  const json before = json::parse(slurp(dir_ / "server.json"));
  ASSERT_FALSE(before["busiest_clients"].empty()) << before.dump();
  const auto client_ep =
      cn::parse_endpoint(before["busiest_clients"][0]["address"].get<std::string>(), nullptr);
  ASSERT_TRUE(client_ep.has_value());
  const auto server_ep = *cn::parse_endpoint("127.0.0.1:" + std::to_string(port), nullptr);

  auto attacker = cn::UdpSocket::unbound(AF_INET);
  std::string error;
  const auto good = cn::Key::load(key.string(), &error);
  const auto bad = cn::Key::load(wrong_key.string(), &error);
  ASSERT_TRUE(good && bad) << error;
  std::uint8_t buf[4096] = {};
  cn::NativePacket req;
  req.type = cn::NativeType::kRequest;
  req.client_id = 99;
  req.sequence = 1;
  req.nonce = 5;
  const int n_each = 20;
  for (int i = 0; i < n_each; ++i) {
    attacker.send_to(buf, 10, server_ep);    // truncated
    attacker.send_to(buf, 3000, server_ep);  // oversized
    std::size_t n = cn::encode_native(req, &*good, buf, sizeof buf);
    buf[4] = 9;  // wrong version
    attacker.send_to(buf, n, server_ep);
    req.sequence = 1000 + i;
    n = cn::encode_native(req, &*bad, buf, sizeof buf);  // wrong key
    attacker.send_to(buf, n, server_ep);
    n = cn::encode_native(req, nullptr, buf, sizeof buf);  // unauthenticated
    attacker.send_to(buf, n, server_ep);
    req.sequence = 5000 + i;
    n = cn::encode_native(req, &*good, buf, sizeof buf);  // valid once, then replayed
    attacker.send_to(buf, n, server_ep);
    attacker.send_to(buf, n, server_ep);
    // Forged replies straight at the client: wrong key, and right key with unknown sequence.
    cn::NativePacket resp = req;
    resp.type = cn::NativeType::kResponse;
    resp.t1 = resp.t2 = 123456789;
    n = cn::encode_native(resp, &*bad, buf, sizeof buf);
    attacker.send_to(buf, n, *client_ep);
    n = cn::encode_native(resp, &*good, buf, sizeof buf);
    attacker.send_to(buf, n, *client_ep);
    attacker.send_to(buf, 7, *client_ep);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(client.wait(30));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const json s = json::parse(slurp(dir_ / "server.json"));
  EXPECT_GE(s["dropped_truncated"].get<int>() + s["dropped_malformed"].get<int>(), 3 * n_each)
      << s.dump(2);
  EXPECT_GE(s["dropped_bad_tag"].get<int>(), n_each) << s.dump(2);
  EXPECT_GE(s["dropped_unauthenticated"].get<int>(), n_each) << s.dump(2);
  EXPECT_GE(s["dropped_replay"].get<int>(), n_each) << s.dump(2);
  const json c = json::parse(slurp(dir_ / "client.json"));
  // The forged replies come from the attacker's address, not the server's: since issue 13
  // they are dropped on that ground first (wrong_source), before any parsing.
  EXPECT_GE(c["bad_packets"].get<int>() + c["unmatched"].get<int>() + c.value("wrong_source", 0),
            2 * n_each)
      << c.dump(2);
  EXPECT_GE(c.value("wrong_source", 0), 2 * n_each) << c.dump(2);
  EXPECT_EQ(c["upsets"].get<int>(), 0) << c.dump(2);
  const auto rows = read_estimates(dir_ / "est.csv");
  ASSERT_GT(rows.size(), 50u);
  for (const auto& r : rows) {
    if (r.t > 3) {
      EXPECT_LT(std::fabs(r.err_ns), 1e6) << "at " << r.t;
    }
  }
}

// The client survives a server restart, and a restarted client resynchronises.
TEST_F(Live, ServerAndClientRestartsAreSurvived) {
  const int port = free_port();
  const std::string listen = "127.0.0.1:" + std::to_string(port);
  auto server = std::make_unique<Background>("sync serve --listen " + listen, dir_ / "server1.log");
  ASSERT_GT(wait_port(dir_ / "server1.log", "time on 127.0.0.1:"), 0);
  Background client("sync client --server " + listen +
                        " --shm none --duration 16 --emulate-skew-ppm 50 "
                        "--log-estimates '" +
                        (dir_ / "est.csv").string() + "' --status-json '" +
                        (dir_ / "client.json").string() + "'",
                    dir_ / "client.log");
  std::this_thread::sleep_for(std::chrono::seconds(5));
  EXPECT_EQ(server->stop(), 0);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  server = std::make_unique<Background>("sync serve --listen " + listen, dir_ / "server2.log");
  ASSERT_GT(wait_port(dir_ / "server2.log", "time on 127.0.0.1:"), 0);
  ASSERT_TRUE(client.wait(30));
  EXPECT_EQ(client.status(), 0) << slurp(dir_ / "client.log");
  const json c = json::parse(slurp(dir_ / "client.json"));
  EXPECT_GT(c["lost"].get<int>(), 5) << c.dump(2);
  const auto rows = read_estimates(dir_ / "est.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_GT(rows.back().t, 14);  // estimates resumed after the restart
  EXPECT_LT(std::fabs(rows.back().err_ns), 1e6);
  // A second client process (the daemon restarted) synchronises again.
  Background again("sync client --server " + listen +
                       " --shm none --duration 4 --emulate-skew-ppm 50 "
                       "--log-estimates '" +
                       (dir_ / "est2.csv").string() + "'",
                   dir_ / "client2.log");
  ASSERT_TRUE(again.wait(20));
  const auto rows2 = read_estimates(dir_ / "est2.csv");
  ASSERT_FALSE(rows2.empty());
  EXPECT_LT(std::fabs(rows2.back().err_ns), 1e6);
}

// Any NTP server as the source: chronyd serving its (local) clock on a loopback port.
TEST_F(Live, ChronydAsTheNtpSource) {
  if (::access("/usr/sbin/chronyd", X_OK) != 0) GTEST_SKIP() << "chronyd not installed";
  const int port = free_port();
  std::ofstream(dir_ / "chrony.conf")
      << "port " << port << "\nlocal stratum 1\nallow 127.0.0.1\ncmdport 0\n"
      << "pidfile " << (dir_ / "chronyd.pid").string() << "\n";
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string log = (dir_ / "chronyd.log").string();
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execl("/usr/sbin/chronyd", "chronyd", "-x", "-d", "-u", "root", "-f",
            (dir_ / "chrony.conf").string().c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  Background chronyd(pid);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(
      run("sync client --server 127.0.0.1:" + std::to_string(port) +
          " --protocol ntp --rate 10 --shm none --duration 10 --emulate-skew-ppm 0 --log-estimates "
          "'" +
          (dir_ / "est.csv").string() + "' --status-json '" + (dir_ / "client.json").string() +
          "' > '" + (dir_ / "client.log").string() + "' 2>&1"),
      0)
      << slurp(dir_ / "client.log");
  const auto rows = read_estimates(dir_ / "est.csv");
  ASSERT_GT(rows.size(), 50u) << slurp(dir_ / "client.log") << slurp(dir_ / "chronyd.log");
  for (const auto& r : rows) {
    if (r.t > 3) {
      EXPECT_LT(std::fabs(r.err_ns), 1e6) << "at " << r.t;
    }
  }
}

// The published mapping, read by another process through both interfaces.
TEST_F(Live, QueryOverSocketAndSharedMemory) {
  const int port = free_port();
  Background server("sync serve --listen 127.0.0.1:" + std::to_string(port), dir_ / "server.log");
  ASSERT_GT(wait_port(dir_ / "server.log", "time on 127.0.0.1:"), 0);
  const std::string shm = (dir_ / "mapping").string();
  const std::string sock = (dir_ / "query.sock").string();
  Background client("sync client --server 127.0.0.1:" + std::to_string(port) + " --shm '" + shm +
                        "' --socket '" + sock + "' --duration 8",
                    dir_ / "client.log");
  std::this_thread::sleep_for(std::chrono::seconds(4));
  ASSERT_EQ(run("sync query --socket '" + sock + "' > '" + (dir_ / "q1.json").string() + "'"), 0);
  const json q1 = json::parse(slurp(dir_ / "q1.json"));
  EXPECT_EQ(q1["valid"], true) << q1.dump();
  auto realtime_ns = [] {
    timespec ts{};
    ::clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
  };
  const double before = realtime_ns();
  ASSERT_EQ(run("sync query --shm '" + shm + "' --json > '" + (dir_ / "q2.json").string() + "'"),
            0);
  const double after = realtime_ns();
  const json q2 = json::parse(slurp(dir_ / "q2.json"));
  EXPECT_TRUE(q2["server_now"].is_string()) << q2.dump();
  // The server time it reports is the realtime clock (same machine): inside the interval the
  // query process ran in, within 5 ms (the mapping's error on loopback), however long the
  // process took to start and exit on a loaded machine.
  const auto server_now = cs::parse_seconds_ns(q2["server_now"].get<std::string>());
  ASSERT_TRUE(server_now.has_value());
  const double t = static_cast<double>(*server_now);
  EXPECT_GT(t, before - 5e6) << "query ran " << (after - before) / 1e6 << " ms";
  EXPECT_LT(t, after + 5e6) << "query ran " << (after - before) / 1e6 << " ms";
  ASSERT_TRUE(client.wait(20));
  EXPECT_FALSE(fs::exists(sock));  // cleaned up on exit
}

// One server, 2000 emulated clients at 10 Hz for 10 s: under 1 % unanswered.
TEST_F(Live, TwoThousandClients) {
  // All 2000 emulated clients send from 127.0.0.1 (20 k requests/s): one address to the
  // per-address rate limit, so it is off here.
  Background server("sync serve --listen 127.0.0.1:0 --ratelimit off", dir_ / "server.log");
  const int port = wait_port(dir_ / "server.log", "time on 127.0.0.1:");
  ASSERT_GT(port, 0);
  ASSERT_EQ(run("sync loadgen --server 127.0.0.1:" + std::to_string(port) +
                " --clients 2000 --rate 10 --duration 10 --json '" + (dir_ / "load.json").string() +
                "' > '" + (dir_ / "load.log").string() + "' 2>&1"),
            0)
      << slurp(dir_ / "load.log");
  const json r = json::parse(slurp(dir_ / "load.json"));
  EXPECT_GT(r["sent"].get<int>(), 190000) << r.dump();
  EXPECT_LT(r["unanswered_fraction"].get<double>(), 0.01) << r.dump();
  EXPECT_GT(r["turnaround_p99_ns"].get<double>(), 0) << r.dump();
}

// Issue 13, fault 3: a client daemon killed -9 leaves its last snapshot in the mapping;
// within kWriterTimeoutNs (2 s) of its last heartbeat readers report "holdover", not
// "synchronised" (they did before: the status stayed as published, forever).
TEST_F(Live, KilledDaemonIsSeenAsHoldover) {
  const int port = free_port();
  Background server("sync serve --listen 127.0.0.1:" + std::to_string(port), dir_ / "server.log");
  ASSERT_GT(wait_port(dir_ / "server.log", "time on 127.0.0.1:"), 0);
  const std::string shm = (dir_ / "run" / "sync.mapping").string();  // it creates run/
  Background client("sync client --server 127.0.0.1:" + std::to_string(port) + " --shm '" + shm +
                        "' --duration 60",
                    dir_ / "client.log");
  auto query = [&](const std::string& name) {
    const fs::path out = dir_ / name;
    EXPECT_EQ(run("sync query --shm '" + shm + "' --json > '" + out.string() + "'"), 0)
        << slurp(dir_ / "client.log");
    return json::parse(slurp(out), nullptr, false);
  };
  json before;
  for (int i = 0; i < 40; ++i) {  // synchronised within a few seconds on loopback
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    if (!fs::exists(shm)) continue;
    before = query("before.json");
    if (before.is_object() && before["status"] == "synchronised") break;
  }
  ASSERT_TRUE(before.is_object() && before["status"] == "synchronised")
      << before.dump() << slurp(dir_ / "client.log");
  client.signal(SIGKILL);
  client.stop();  // reaps it
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const json after = query("after.json");
  ASSERT_TRUE(after.is_object());
  EXPECT_EQ(after["status"], "holdover") << after.dump();
  EXPECT_TRUE(after["server_now"].is_string()) << after.dump();  // still an estimate
}
