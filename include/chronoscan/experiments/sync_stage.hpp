// Stage 1 of `chronoscan demo`: clock synchronisation (thesis ch. 6-8). Two simulated clocks
// on a robot LAN, with an NTP-style step and a frequency change; TICSync+ against its peers,
// the exchange log and the truth behind it, TICSync+'s estimates and two figures.
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"

namespace chronoscan::experiments {

/// The seed of the demo's simulated data (`chronoscan demo --seed`).
inline constexpr std::uint64_t kDemoSeed = 7;

struct SyncStageOptions {
  std::uint64_t seed = kDemoSeed;  ///< of the simulated exchanges
  std::string validate() const { return ""; }
};

/// Writes sync_exchanges.csv, sync_truth.csv, sync_ticsync_estimates.csv, sync_corridor.svg
/// and sync_error.svg into `dir`. `.text` starts with the "== Stage 1 ... ==" header.
StageReport run_sync_stage(const SyncStageOptions& options, common::StagedDirectory& dir,
                           common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
