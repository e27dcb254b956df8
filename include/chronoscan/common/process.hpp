// Child processes for the live experiments and the demo: started with their output in
// files, found ready by a line they print, stopped with SIGTERM (then SIGKILL).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace chronoscan::common {

class ChildProcess {
 public:
  ChildProcess() = default;
  /// Starts argv[0] (a path) with stdout and stderr appended to `log_path`.
  static ChildProcess start(const std::vector<std::string>& argv, const std::string& log_path);
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&& o) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess();  // stops the process if still running

  pid_t pid() const { return pid_; }
  bool running();
  /// SIGTERM, wait up to `grace`, then SIGKILL. Returns the exit status (or -signal).
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  /// Waits for the process to exit on its own; nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  const std::string& log_path() const { return log_; }

 private:
  pid_t pid_ = -1;
  std::string log_;
  int status_ = 0;
  bool exited_ = false;
};

/// Waits until `path` contains a line with `needle`, returning the rest of that line
/// after the needle (e.g. the port after "on 127.0.0.1:"); nullopt on timeout.
std::optional<std::string> wait_for_text(const std::string& path, const std::string& needle,
                                         std::chrono::milliseconds timeout);

/// The path of the running executable (/proc/self/exe).
std::string self_executable();

/// A peer program run as a child (bench/peers/*): `explicit_path` if given (it must be an
/// executable file, else std::invalid_argument "<what> PATH: not an executable"), else
/// `name` next to the running executable if it is there, else "" (not built).
std::string find_sibling_executable(const std::string& explicit_path, const std::string& name,
                                    const std::string& what);

/// The last non-empty line of a text file ("" if there is none or it cannot be read): a
/// child's error message from its log.
std::string last_line_of(const std::string& path);

}  // namespace chronoscan::common
