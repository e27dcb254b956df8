// The live experiment of the network time service: a server, the impairment proxy and
// emulated clients (and chronyd, when installed) as real processes on loopback, their
// logs scored against truth. Used by `chronoscan sync experiment` and the demo's stage 2.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/common/log.hpp"

namespace chronoscan::net {

struct LiveClientSpec {
  std::string name;
  double skew_ppm = 100;
  double offset_ms = 250;
  std::vector<std::string> steps;         ///< "S:MS"
  std::vector<std::string> skew_changes;  ///< "S:PPM"
};

struct LiveOptions {
  /// The chronoscan executable run as server, proxy and clients (`sync serve|impair|client`);
  /// required: the library cannot assume the running program is chronoscan (the CLI passes
  /// common::self_executable()).
  std::string executable;
  std::string work_dir;  ///< logs and configs go here (must exist)
  double duration_s = 70;
  double rate_hz = 10;
  double weibull_k = 2.52;
  double weibull_lambda_s = 350e-6;
  double min_delay_s = 0.5e-3;
  double loss = 0.10;
  double duplicate = 0.05;
  double reorder = 0.10;
  double reorder_extra_s = 0.15;  ///< held packets arrive after the next exchange's (10 Hz)
  std::uint64_t seed = 1;
  std::vector<LiveClientSpec> clients = {LiveClientSpec{"client", 100, 250, {}, {}}};
  bool chrony = true;    ///< also run chronyd -x as a client of the same path
  std::string key_file;  ///< authenticate the native protocol

  /// "" or a message naming the first bad field.
  std::string validate() const;
};

/// One row of an estimates log, scored.
struct LiveRow {
  double t_s = 0;       ///< since the client's first exchange
  double error_ns = 0;  ///< estimated minus true server time
  double bound_ns = 0;  ///< reported 95 % bound (infinity when empty)
  std::string event;
};

struct LiveClientResult {
  std::string name;
  std::vector<LiveRow> rows;
  std::optional<double> abs_error_at_5s, abs_error_at_10s, abs_error_at_60s;  ///< ns
  double max_abs_error_after_5s = 0, max_abs_error_after_60s = 0;             ///< ns
  double coverage_after_10s = 0;
  std::size_t bounded_after_10s = 0;
  /// The same after 5 s (10 s for coverage), leaving out each upset's detection time and
  /// one second of recovery after it (from an undetected upset, all until the next one).
  double max_abs_error_settled = 0;  ///< ns
  double coverage_settled = 0;
  struct Detection {
    std::string what;
    double at_s;
    std::optional<double> delay_s;
  };
  std::vector<Detection> detections;
  std::string status_json;  ///< the client's final status file
};

struct ChronyResult {
  bool ran = false;
  std::string note;
  std::vector<std::pair<double, double>> offsets;  ///< (t since start, tracking offset ns)
  std::optional<double> abs_error_at_5s, abs_error_at_10s, abs_error_at_60s;
};

struct LiveResult {
  std::vector<LiveClientResult> clients;
  ChronyResult chrony;
  std::string server_status_json;
  std::string proxy_stats;
};

/// Runs the processes for the duration and scores their logs; progress (seconds elapsed) goes
/// to `log`. Throws std::invalid_argument naming the field if the options do not validate,
/// std::runtime_error when a process cannot be started or does not come up.
LiveResult run_live_experiment(const LiveOptions& options, common::LogSink* log = nullptr);

}  // namespace chronoscan::net
