// Small helpers shared by the chronoscan subcommands.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/common/log.hpp"
#include "chronoscan/common/text.hpp"
#include "chronoscan/sync/weibull.hpp"

namespace chronoscan::cli {

/// A failure the user can fix (bad input, unwritable output): printed as
/// "chronoscan: error: <message>" with exit status 1.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Set by SIGINT/SIGTERM once install_stop_handlers() has run: foreground loops (the
/// daemons, the measurements) poll it and end cleanly (systemd stops services with SIGTERM).
std::atomic<bool>& stop_requested();
/// Installs the SIGINT/SIGTERM handlers that set stop_requested(), and ignores SIGPIPE.
void install_stop_handlers();

/// "weibull:k=2.52,lambda=350e-6" (lambda in seconds; optional rho=<s> for location).
sync::WeibullParams parse_weibull_spec(const std::string& spec);

/// Comma lists and numbers: common/text.hpp (they throw std::invalid_argument naming `what`).
using common::parse_number_list;
using common::split_list;

/// Progress lines on stderr for long work: at most one per second, and only when stderr
/// is a terminal unless forced.
class Progress {
 public:
  Progress(std::string what, std::size_t total, bool force = false);
  void update(std::size_t done);
  void finish();

 private:
  std::string what_;
  std::size_t total_;
  bool enabled_;
  std::chrono::steady_clock::time_point last_;
};

/// The CLI's common::LogSink: notes as "chronoscan: <line>" on stderr; progress as one
/// rewritten line at most once a second, only when stderr is a terminal unless forced.
class StderrLog : public common::LogSink {
 public:
  explicit StderrLog(bool force_progress = false);
  ~StderrLog() override;
  void note(std::string_view line) override;
  void progress(std::string_view what, std::size_t done, std::size_t total) override;

 private:
  void end_progress_line();
  bool progress_enabled_;
  bool progress_open_ = false;
  std::chrono::steady_clock::time_point last_{};
};

/// "chronoscan: <line>" on stderr.
void note(std::string_view line);

/// Seconds as "1.234567890", or "" for a non-finite value.
std::string format_seconds_or_empty(double seconds);

}  // namespace chronoscan::cli
