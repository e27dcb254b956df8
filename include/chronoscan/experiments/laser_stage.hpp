// `chronoscan demo`, stage 5: the nodding laser (thesis ch. 3) -- a simulated capture with a
// 27 ms timing offset, its temporal and mechanical calibration, the cloud before and after,
// and the calibrated cloud reconstructed as a surface (thesis ch. 2).
#pragma once

#include <cstdint>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"

namespace chronoscan::experiments {

struct LaserStageOptions {
  double timing_offset_ms = 27;  ///< the capture's true laser-minus-encoder latency, ms
  double seconds = 10;           ///< capture length, s
  std::uint64_t seed = 7;
  bool reconstruct = true;  ///< feed the calibrated cloud to the surface reconstruction
};

/// Writes laser_area_curve.svg, laser_cloud_before.png, laser_cloud_after.png,
/// laser_slice_before.png, laser_slice_after.png, laser_mesh.png, laser_mesh.ply,
/// laser_calibration.json and laser_cloud.ply into `dir`; returns the table (.text) and the
/// summary["laser"] entry (.summary). Throws std::runtime_error if a calibration fails.
StageReport run_laser_stage(const LaserStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
