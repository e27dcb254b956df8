// `chronoscan demo`, stage 5: the nodding laser (thesis ch. 3) -- a simulated capture with a
// 27 ms timing offset, its temporal and mechanical calibration, the cloud before and after,
// and the calibrated cloud reconstructed as a surface (thesis ch. 2).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "chronoscan/common/atomic_file.hpp"

namespace chronoscan::cli {

struct LaserStageOptions {
  double timing_offset_ms = 27;  ///< the capture's true laser-minus-encoder latency
  double seconds = 10;           ///< capture length
  std::uint64_t seed = 7;
  bool reconstruct = true;  ///< feed the calibrated cloud to the surface reconstruction
};

/// Writes laser_area_curve.svg, laser_cloud_before.png, laser_cloud_after.png,
/// laser_slice_before.png, laser_slice_after.png, laser_mesh.png, laser_calibration.json and
/// laser_cloud.ply into `dir`; the table goes to stdout and into summary["laser"].
void run_laser_stage(const LaserStageOptions& o, common::StagedDirectory& dir,
                     nlohmann::json& summary);

}  // namespace chronoscan::cli
