// Interoperability of NTP symmetric-key authentication: chronyd -x (it never touches the
// clock) as an authenticated client of `chronoscan sync serve --ntp-keys`, one key file for
// both. chrony is the judge: a source whose replies fail its MAC check never becomes
// reachable, and `chronyc ntpdata` says whether the last reply was authenticated.
//
// chronyd and chronyc are required (scripts/install-deps.sh installs chrony): without them
// these tests fail, they do not skip.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kChronyd = "/usr/sbin/chronyd";
constexpr const char* kChronyc = "/usr/bin/chronyc";

using chronoscan::testing::slurp;
using chronoscan::testing::wait_port;
using Child = chronoscan::testing::ChildProcess;

/// Output of a shell command.
std::string capture(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  ::pclose(p);
  return out;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(s);
  while (std::getline(in, field, sep)) out.push_back(field);
  return out;
}

/// One chrony source and the key it uses.
struct Source {
  std::string address;  ///< 127.0.0.N: one listen address of the server each
  int key_id;
  std::string options;  ///< extra chrony.conf source options
};

class LiveChronyAuth : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::access(kChronyd, X_OK), 0)
        << kChronyd << " is missing: install chrony (scripts/install-deps.sh) to run the "
        << "NTP authentication interop tests";
    ASSERT_EQ(::access(kChronyc, X_OK), 0)
        << kChronyc << " is missing: install chrony (scripts/install-deps.sh)";
    dir_ = fs::temp_directory_path() /
           ("chronoscan-chrony-auth-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // chronyd wants its command socket in a directory only its user can enter.
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::replace);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  void write_keys(const fs::path& path, const std::string& text) {
    std::ofstream(path) << text;
    fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write,
                    fs::perm_options::replace);
  }

  /// `sync serve` on each source's address (ephemeral ports); returns address -> port.
  std::map<std::string, int> start_server(const std::vector<Source>& sources,
                                          std::unique_ptr<Child>* server) {
    std::vector<std::string> argv = {CHRONOSCAN_CLI, "sync", "serve"};
    for (const auto& s : sources) {
      argv.push_back("--listen");
      argv.push_back(s.address + ":0");
    }
    argv.insert(argv.end(), {"--ntp-keys", (dir_ / "server.keys").string(), "--status-json",
                             (dir_ / "status.json").string()});
    *server = std::make_unique<Child>(argv, dir_ / "server.log");
    std::map<std::string, int> ports;
    for (const auto& s : sources) {
      ports[s.address] = wait_port(dir_ / "server.log", "time on " + s.address + ":");
    }
    return ports;
  }

  std::unique_ptr<Child> start_chronyd(const std::vector<Source>& sources,
                                       const std::map<std::string, int>& ports) {
    std::ofstream conf(dir_ / "chrony.conf");
    // chrony 4.3 accepts minpoll/maxpoll down to -7; sub-second polling needs a reachable
    // source with RTT < 10 ms, which loopback is.
    for (const auto& s : sources) {
      conf << "server " << s.address << " port " << ports.at(s.address) << " key " << s.key_id
           << " iburst minpoll -2 maxpoll -2 " << s.options << "\n";
    }
    conf << "keyfile " << (dir_ / "chrony.keys").string() << "\n"
         << "port 0\ncmdport 0\n"
         << "bindcmdaddress " << socket().string() << "\n"
         << "pidfile " << (dir_ / "chronyd.pid").string() << "\n"
         << "driftfile " << (dir_ / "chrony.drift").string() << "\n";
    conf.close();
    return std::make_unique<Child>(std::vector<std::string>{kChronyd, "-x", "-d", "-u", "root",
                                                            "-f", (dir_ / "chrony.conf").string()},
                                   dir_ / "chronyd.log");
  }

  fs::path socket() const { return dir_ / "chronyd.sock"; }

  std::string chronyc(const std::string& args) const {
    return capture(std::string(kChronyc) + " -h '" + socket().string() + "' " + args);
  }

  /// address -> reach register (octal as chronyc prints it), from `chronyc -c -n sources`.
  std::map<std::string, int> reach() const {
    std::map<std::string, int> out;
    for (const auto& line : split(chronyc("-c -n sources"), '\n')) {
      const auto f = split(line, ',');
      if (f.size() >= 6) out[f[2]] = std::stoi(f[5], nullptr, 8);
    }
    return out;
  }

  json status() const {
    const std::string text = slurp(dir_ / "status.json");
    return text.empty() ? json::object() : json::parse(text);
  }

  fs::path dir_;
};

constexpr const char* kServerKeys =
    "# one key file for chronyd and chronoscan sync serve\n"
    "1 SHA256 HEX:7EA62AE64D190114D46D5A082F948EC17EA62AE64D190114D46D5A082F948EC1\n"
    "2 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n"
    "3 SHA1 HEX:933F62BE1D604E68A81B557F18CFA200483F5B70\n"
    "4 SHA512 ASCII:a-passphrase-for-the-sha512-key\n"
    "5 AES256 HEX:37DDCBC67BB902BCB8E995977FAB4D2B5642F5B32EBCEEE421921D97E5CBFE39\n";

// Every key type through chrony, and both truncation rules: SHA256 in NTPv3 (chrony's
// default for digests over 20 bytes: whole 32-byte digest) and SHA512 in NTPv4 ("version 4":
// digest truncated to 20 bytes).
TEST_F(LiveChronyAuth, ChronydAuthenticatesToSyncServe) {
  const std::vector<Source> sources = {
      {"127.0.0.1", 1, ""},          {"127.0.0.2", 2, ""}, {"127.0.0.3", 3, ""},
      {"127.0.0.4", 4, "version 4"}, {"127.0.0.5", 5, ""},
  };
  write_keys(dir_ / "server.keys", kServerKeys);
  write_keys(dir_ / "chrony.keys", kServerKeys);
  std::unique_ptr<Child> server;
  const auto ports = start_server(sources, &server);
  for (const auto& [address, port] : ports) {
    ASSERT_GT(port, 0) << address << "\n" << slurp(dir_ / "server.log");
  }
  const auto chronyd = start_chronyd(sources, ports);

  // Until every source has answered (reach != 0) and chrony has taken several samples.
  std::map<std::string, int> r;
  for (int i = 0; i < 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    r = reach();
    bool all = r.size() == sources.size();
    for (const auto& [address, bits] : r) all = all && (bits & 0x0F) == 0x0F;
    if (all) break;
  }
  const std::string sources_text = chronyc("-n sources");
  const std::string authdata = chronyc("-n authdata");
  std::printf("%s%s", sources_text.c_str(), authdata.c_str());
  ASSERT_EQ(r.size(), sources.size()) << sources_text << slurp(dir_ / "chronyd.log");
  for (const auto& s : sources) {
    SCOPED_TRACE(s.address + " key " + std::to_string(s.key_id));
    EXPECT_EQ(r[s.address] & 0x0F, 0x0F) << sources_text << slurp(dir_ / "chronyd.log");
    const std::string ntpdata = chronyc("-n ntpdata " + s.address);
    EXPECT_NE(ntpdata.find("Authenticated   : Yes"), std::string::npos) << ntpdata;
    if (s.key_id == 1) {
      EXPECT_NE(ntpdata.find("Version         : 3"), std::string::npos) << ntpdata;
    }
    if (s.key_id == 4) {
      EXPECT_NE(ntpdata.find("Version         : 4"), std::string::npos) << ntpdata;
    }
  }
  // chrony's own view: symmetric-key mode with the configured key ids.
  for (const auto& line : split(chronyc("-c -n authdata"), '\n')) {
    const auto f = split(line, ',');
    if (f.size() < 3) continue;
    EXPECT_EQ(f[1], "SK") << line;
  }

  // The server's view: everything answered with a MAC, nothing rejected.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // status rewritten each second
  const json st = status();
  ASSERT_TRUE(st.contains("answered_ntp_authenticated")) << st.dump();
  EXPECT_GE(st["answered_ntp_authenticated"].get<int>(), 4 * static_cast<int>(sources.size()))
      << st.dump();
  EXPECT_EQ(st["answered_ntp_authenticated"], st["answered_ntp"]) << st.dump();
  EXPECT_EQ(st["dropped_ntp_bad_mac"].get<int>(), 0) << st.dump();
  EXPECT_TRUE(server->running());
}

// Negative control: chronyd holds a different key under id 1, and a key id (9) the server
// does not have. The server drops every request (counted), answers nothing, and chrony
// never sees the sources reachable.
TEST_F(LiveChronyAuth, WrongOrUnknownKeyIsNeverAnswered) {
  const std::vector<Source> sources = {{"127.0.0.1", 1, ""}, {"127.0.0.2", 9, ""}};
  write_keys(dir_ / "server.keys", kServerKeys);
  write_keys(dir_ / "chrony.keys",
             "1 SHA256 HEX:0EA62AE64D190114D46D5A082F948EC17EA62AE64D190114D46D5A082F948EC1\n"
             "9 AES128 HEX:7EA62AE64D190114D46D5A082F948EC1\n");
  std::unique_ptr<Child> server;
  const auto ports = start_server(sources, &server);
  for (const auto& [address, port] : ports) {
    ASSERT_GT(port, 0) << address << "\n" << slurp(dir_ / "server.log");
  }
  const auto chronyd = start_chronyd(sources, ports);
  // Long enough for chrony's iburst and a dozen polls to each source.
  json st;
  for (int i = 0; i < 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    st = status();
    if (st.contains("dropped_ntp_bad_mac") && st["dropped_ntp_bad_mac"].get<int>() >= 16) break;
  }
  const std::string sources_text = chronyc("-n sources");
  std::printf("%s", sources_text.c_str());
  const auto r = reach();
  ASSERT_EQ(r.size(), sources.size()) << sources_text << slurp(dir_ / "chronyd.log");
  for (const auto& [address, bits] : r) EXPECT_EQ(bits, 0) << address << "\n" << sources_text;
  ASSERT_TRUE(st.contains("dropped_ntp_bad_mac")) << st.dump();
  EXPECT_GE(st["dropped_ntp_bad_mac"].get<int>(), 16) << st.dump();
  EXPECT_EQ(st["answered_ntp"].get<int>(), 0) << st.dump();
  EXPECT_EQ(st["answered_ntp_authenticated"].get<int>(), 0) << st.dump();
  EXPECT_TRUE(server->running());
}

}  // namespace
