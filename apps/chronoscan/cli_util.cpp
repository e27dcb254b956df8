#include "cli_util.hpp"

#include <fmt/core.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "chronoscan/common/text.hpp"

namespace chronoscan::cli {

namespace {
std::atomic<bool> g_stop{false};

extern "C" void on_stop_signal(int) { g_stop.store(true); }
}  // namespace

std::atomic<bool>& stop_requested() { return g_stop; }

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

sync::WeibullParams parse_weibull_spec(const std::string& spec) {
  const std::string prefix = "weibull:";
  if (spec.rfind(prefix, 0) != 0) {
    throw Error(fmt::format("--delay: expected weibull:k=K,lambda=L, got '{}'", spec));
  }
  sync::WeibullParams p;
  p.location = 0;
  bool have_k = false, have_l = false;
  for (const auto& item : common::split_list(spec.substr(prefix.size()), "--delay")) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw Error(fmt::format("--delay: '{}' is not key=value", item));
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "k") {
      p.shape = common::to_double(value, "--delay k");
      have_k = true;
    } else if (key == "lambda") {
      p.scale = common::to_double(value, "--delay lambda");
      have_l = true;
    } else if (key == "rho") {
      p.location = common::to_double(value, "--delay rho");
    } else {
      throw Error(fmt::format("--delay: unknown parameter '{}' (k, lambda, rho)", key));
    }
  }
  if (!have_k || !have_l) throw Error("--delay: both k and lambda are required");
  if (auto m = p.validate(); !m.empty()) throw Error("--delay: " + m);
  return p;
}

Progress::Progress(std::string what, std::size_t total, bool force)
    : what_(std::move(what)),
      total_(total),
      enabled_(force || ::isatty(STDERR_FILENO)),
      last_(std::chrono::steady_clock::now()) {}

void Progress::update(std::size_t done) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::seconds(1)) return;
  last_ = now;
  std::fprintf(stderr, "\r%s: %zu/%zu", what_.c_str(), done, total_);
  std::fflush(stderr);
}

void Progress::finish() {
  if (!enabled_) return;
  std::fprintf(stderr, "\r%s: %zu/%zu done\n", what_.c_str(), total_, total_);
}

StderrLog::StderrLog(bool force_progress)
    : progress_enabled_(force_progress || ::isatty(STDERR_FILENO)) {}

StderrLog::~StderrLog() { end_progress_line(); }

void StderrLog::end_progress_line() {
  if (progress_open_) std::fputc('\n', stderr);
  progress_open_ = false;
}

void StderrLog::note(std::string_view line) {
  end_progress_line();
  cli::note(line);
}

void StderrLog::progress(std::string_view what, std::size_t done, std::size_t total) {
  if (!progress_enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total && now - last_ < std::chrono::seconds(1)) return;
  last_ = now;
  std::fprintf(stderr, "\r%.*s: %zu/%zu%s", static_cast<int>(what.size()), what.data(), done, total,
               done >= total ? " done" : "");
  progress_open_ = true;
  if (done >= total) end_progress_line();
  std::fflush(stderr);
}

void note(std::string_view line) {
  std::fprintf(stderr, "chronoscan: %.*s\n", static_cast<int>(line.size()), line.data());
}

std::string format_seconds_or_empty(double seconds) {
  if (!std::isfinite(seconds)) return {};
  return fmt::format("{:.9f}", seconds);
}

}  // namespace chronoscan::cli
