#include "cli_util.hpp"

#include <fmt/core.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace chronoscan::cli {

namespace {
std::atomic<bool> g_stop{false};

extern "C" void on_stop_signal(int) { g_stop.store(true); }

double parse_number(const std::string& s, const char* what) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v)) {
    throw Error(fmt::format("{}: '{}' is not a number", what, s));
  }
  return v;
}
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
  for (const auto& item : split_list(spec.substr(prefix.size()), "--delay")) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw Error(fmt::format("--delay: '{}' is not key=value", item));
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "k") {
      p.shape = parse_number(value, "--delay k");
      have_k = true;
    } else if (key == "lambda") {
      p.scale = parse_number(value, "--delay lambda");
      have_l = true;
    } else if (key == "rho") {
      p.location = parse_number(value, "--delay rho");
    } else {
      throw Error(fmt::format("--delay: unknown parameter '{}' (k, lambda, rho)", key));
    }
  }
  if (!have_k || !have_l) throw Error("--delay: both k and lambda are required");
  if (auto m = p.validate(); !m.empty()) throw Error("--delay: " + m);
  return p;
}

std::vector<std::string> split_list(const std::string& text, const char* what) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = text.find(',', start);
    std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (item.empty()) throw Error(fmt::format("{}: empty item in '{}'", what, text));
    out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::vector<double> parse_number_list(const std::string& text, const char* what) {
  std::vector<double> out;
  for (const auto& item : split_list(text, what)) out.push_back(parse_number(item, what));
  return out;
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

std::string format_seconds_or_empty(double seconds) {
  if (!std::isfinite(seconds)) return {};
  return fmt::format("{:.9f}", seconds);
}

}  // namespace chronoscan::cli
