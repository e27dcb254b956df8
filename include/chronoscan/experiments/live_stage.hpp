// Stage 2 of `chronoscan demo`: the time service live on loopback (thesis sec. 6.1, 6.5):
// server, impairment proxy, two emulated clients (one stepped by NTP), and chronyd alongside
// when it is installed, as real processes (net::run_live_experiment).
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"
#include "chronoscan/experiments/sync_stage.hpp"

namespace chronoscan::experiments {

struct LiveStageOptions {
  double seconds = 20;             ///< length of the run, s (the demo skips the stage at 0)
  std::uint64_t seed = kDemoSeed;  ///< of the impairment proxy
  /// The chronoscan executable that runs the processes (required; the CLI passes
  /// common::self_executable()).
  std::string executable;
  std::string validate() const;
};

/// Runs the processes in `dir`/live/ and writes live_error.svg. `.text` starts with the
/// "\n== Stage 2 ... ==" header. Progress goes to `log`.
StageReport run_live_stage(const LiveStageOptions& options, common::StagedDirectory& dir,
                           common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
