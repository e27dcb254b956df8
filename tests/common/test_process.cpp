#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>

#include "chronoscan/common/process.hpp"

namespace cc = chronoscan::common;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

std::string log_path(const char* name) {
  return (fs::temp_directory_path() /
          ("chronoscan-process-" + std::string(name) + "-" + std::to_string(::getpid()) + ".log"))
      .string();
}

}  // namespace

TEST(ChildProcess, WaitsForTextAndStops) {
  const std::string log = log_path("ready");
  fs::remove(log);
  auto child = cc::ChildProcess::start({"/bin/sh", "-c", "echo ready on port:4242; sleep 5"}, log);
  EXPECT_GT(child.pid(), 0);
  const auto rest = cc::wait_for_text(log, "on port:", 5000ms);
  ASSERT_TRUE(rest.has_value());
  EXPECT_EQ(*rest, "4242");
  EXPECT_TRUE(child.running());
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(child.stop(), -SIGTERM);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3000ms);
  EXPECT_FALSE(child.running());
  EXPECT_FALSE(cc::wait_for_text(log, "never printed", 50ms).has_value());
  fs::remove(log);
}

TEST(ChildProcess, WaitReturnsTheExitStatus) {
  const std::string log = log_path("true");
  auto ok = cc::ChildProcess::start({"/bin/true"}, log);
  EXPECT_EQ(ok.wait(5000ms), 0);
  auto bad = cc::ChildProcess::start({"/bin/sh", "-c", "exit 3"}, log);
  EXPECT_EQ(bad.wait(5000ms), 3);
  fs::remove(log);
}

TEST(ChildProcess, SelfExecutable) { EXPECT_TRUE(fs::exists(cc::self_executable())); }
