// `chronoscan demo`, stage 3: the bunny (real scanned geometry, CGAL's data from Debian)
// seen by six simulated range sensors with noise of 0.25 % of its size, reconstructed with
// the thesis's pipeline (ch. 2); the mesh, a picture and the scores against the true surface.
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/cloud/evaluation.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"
#include "chronoscan/experiments/sync_stage.hpp"

namespace chronoscan::experiments {

struct CloudStageOptions {
  std::string mesh = cloud::kDefaultTruthMesh;  ///< the true surface
  std::uint64_t seed = kDemoSeed;               ///< the scans' noise
};

/// Writes cloud_bunny_mesh.ply and cloud_bunny.png into `dir`; returns the table (.text)
/// and the summary["cloud"] entry (.summary). `.text` starts with the "\n== Stage 3 ... =="
/// header. Progress notes go to `log`. A mesh that cannot be read skips the stage:
/// ran = false, .text says why, .summary = {"skipped": why}.
StageReport run_cloud_stage(const CloudStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
