// Child processes for the live tests: start one, wait for it, stop it (SIGTERM, then
// SIGKILL), and read the port it printed in its log.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace chronoscan::testing {

/// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A child process: argv[0] is a path (execv), stdout and stderr are appended to `log`.
/// Stopped on destruction: SIGTERM, then SIGKILL after 3 s.
class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::filesystem::path& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  /// Takes over a child started elsewhere.
  explicit ChildProcess(pid_t pid) : pid_(pid) {}
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Stops the child (SIGTERM, SIGKILL after 3 s) and returns its exit status (-1 if it
  /// did not exit normally); the status of an earlier exit if it has already been reaped.
  int stop() {
    if (pid_ <= 0) return status_;
    ::kill(pid_, SIGTERM);
    int st = 0;
    for (int i = 0; i < 300 && ::waitpid(pid_, &st, WNOHANG) == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (::waitpid(pid_, &st, WNOHANG) == 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &st, 0);
    }
    reaped(st);
    return status_;
  }
  /// Waits up to `seconds` for the child to exit by itself; true if it did.
  bool wait(int seconds) {
    int st = 0;
    for (int i = 0; i < seconds * 100; ++i) {
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        reaped(st);
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  int status() const { return status_; }
  bool running() const { return pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0; }
  void signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }

 private:
  void reaped(int st) {
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    pid_ = -1;
  }

  pid_t pid_ = -1;
  int status_ = -1;
};

/// The port a process printed right after `needle` in its log, or -1 after 10 s.
inline int wait_port(const std::filesystem::path& log, const std::string& needle) {
  for (int i = 0; i < 1000; ++i) {
    const std::string text = slurp(log);
    const auto at = text.find(needle);
    if (at != std::string::npos) return std::atoi(text.c_str() + at + needle.size());
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1;
}

}  // namespace chronoscan::testing
