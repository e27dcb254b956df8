// The outage measurement (issue 13, "stale time is reported as synchronised"): a time
// server, the client daemon with an emulated local clock and an application reading the
// published mapping, all in one process on loopback. The server is destroyed for a while
// (its port then refuses: ICMP port unreachable) and the local clock's frequency changes
// at that instant; a new server then binds the same port. The application samples
// TimeClient::now_server() against the true server time throughout, and the result says
// per phase how often the published bound covered the true error and how often the
// status was holdover.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/net/sync_client.hpp"
#include "chronoscan/sync/estimator.hpp"

namespace chronoscan::net {

struct OutageExperimentOptions {
  double before_s = 30;        ///< server up
  double outage_s = 25;        ///< server gone (port refusing)
  double after_s = 30;         ///< server back on the same port
  double skew_change_ppm = 2;  ///< the local clock's frequency change at the outage start
  double skew_ppm = 50;        ///< the emulated local clock's initial skew, PPM
  double offset_ms = 250;      ///< its initial offset from CLOCK_MONOTONIC_RAW, ms
  double rate_hz = 10;         ///< the daemon's polling rate
  double sample_hz = 10;       ///< the application's sampling rate
  double holdover_wander_ppm = SyncClientOptions{}.holdover_wander_ppm;
  std::uint64_t seed = 1;  ///< the daemon's client id (nothing else is random)
  std::string work_dir;    ///< mapping and logs go here ("" = a new private temp dir,
                           ///< removed afterwards)
  std::string validate() const;
};

enum class OutagePhase : unsigned char { kBefore, kDuring, kAfter };
std::string_view to_string(OutagePhase p);

/// One application reading.
struct OutageSample {
  OutagePhase phase = OutagePhase::kBefore;
  double t_s = 0;  ///< since the start
  bool valid = false;
  sync::SyncStatus status = sync::SyncStatus::kUnsynchronised;
  double error_ns = 0;       ///< read server time - true server time
  double read_error_ns = 0;  ///< half the true clock's bracket around the read
  double bound_ns = 0;       ///< the published bound at that instant
  bool covered() const { return valid && std::abs(error_ns) <= bound_ns + read_error_ns; }
};

struct OutagePhaseResult {
  OutagePhase phase = OutagePhase::kBefore;
  std::size_t samples = 0;
  std::size_t valid = 0;
  double covered_fraction = 0;   ///< of the valid samples, |error| <= bound (+ read error)
  double holdover_fraction = 0;  ///< of all samples, status holdover
  double max_abs_error_ns = 0;
  double max_bound_ns = 0;
  // The daemon's own exchanges (its estimates log: the estimate after each exchange
  // against the true server time at its arrival).
  std::size_t exchanges = 0;
  double exchanges_covered_fraction = 0;
};

struct OutageExperimentResult {
  std::array<OutagePhaseResult, 3> phases{};
  SyncClientStats client;
  std::vector<OutageSample> samples;
  std::string mapping_error;  ///< why the application could not attach ("" = it did)
};

/// Runs the experiment (before_s + outage_s + after_s of wall time). Throws
/// std::invalid_argument for invalid options and std::runtime_error if the server, the
/// daemon or the temp dir cannot be set up.
OutageExperimentResult run_outage_experiment(const OutageExperimentOptions& options);

/// The reports of `sync outage`: the line announcing the run (before it), the table per
/// phase with the client's counters (after it), and the JSON file with every sample.
std::string outage_plan(const OutageExperimentOptions& options);
std::string outage_report(const OutageExperimentResult& result);
std::string outage_json(const OutageExperimentOptions& options,
                        const OutageExperimentResult& result);

}  // namespace chronoscan::net
