#include "chronoscan/common/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace chronoscan::common {

ChildProcess ChildProcess::start(const std::vector<std::string>& argv,
                                 const std::string& log_path) {
  if (argv.empty()) throw std::invalid_argument("ChildProcess::start: empty argv");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  ChildProcess p;
  p.log_ = log_path;
  const int rc = posix_spawn(&p.pid_, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  return p;
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept { *this = std::move(o); }

ChildProcess& ChildProcess::operator=(ChildProcess&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0 && !exited_) stop();
    pid_ = o.pid_;
    log_ = std::move(o.log_);
    status_ = o.status_;
    exited_ = o.exited_;
    o.pid_ = -1;
    o.exited_ = true;
  }
  return *this;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !exited_) stop();
}

bool ChildProcess::running() {
  if (pid_ <= 0 || exited_) return false;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    return false;
  }
  return true;
}

std::optional<int> ChildProcess::wait(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (running()) {
    if (std::chrono::steady_clock::now() >= until) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return status_;
}

int ChildProcess::stop(std::chrono::milliseconds grace) {
  if (pid_ <= 0) return status_;
  if (running()) {
    ::kill(pid_, SIGTERM);
    if (!wait(grace)) {
      ::kill(pid_, SIGKILL);
      wait(std::chrono::milliseconds(2000));
    }
  }
  return status_;
}

std::optional<std::string> wait_for_text(const std::string& path, const std::string& needle,
                                         std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  do {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      const auto at = line.find(needle);
      if (at != std::string::npos) return line.substr(at + needle.size());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < until);
  return std::nullopt;
}

std::string self_executable() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0)
    throw std::runtime_error(std::string("readlink /proc/self/exe: ") + std::strerror(errno));
  return std::string(buf, static_cast<std::size_t>(n));
}

std::string find_sibling_executable(const std::string& explicit_path, const std::string& name,
                                    const std::string& what) {
  namespace fs = std::filesystem;
  if (!explicit_path.empty()) {
    std::error_code ec;
    if (::access(explicit_path.c_str(), X_OK) != 0 || fs::is_directory(explicit_path, ec))
      throw std::invalid_argument(what + " " + explicit_path + ": not an executable");
    return explicit_path;
  }
  try {
    const auto p = fs::path(self_executable()).parent_path() / name;
    if (::access(p.c_str(), X_OK) == 0) return p.string();
  } catch (const std::exception&) {
  }
  return {};
}

std::string last_line_of(const std::string& path) {
  std::ifstream f(path);
  std::string line, last;
  while (std::getline(f, line))
    if (!line.empty()) last = line;
  return last;
}

}  // namespace chronoscan::common
