// `chronoscan demo`, stage 4: dense range on Middlebury Motorcycle (thesis ch. 5).
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"

namespace chronoscan::experiments {

struct DepthStageOptions {
  std::string image = "data/cache/real/motorcycle_left.png";      ///< from data/fetch.sh
  std::string disparity = "data/cache/real/motorcycle_disp.npz";  ///< from data/fetch.sh
  std::string params = "data/depth/tuned_aloe.json";  ///< frozen parameters ('' = defaults),
                                                      ///< applied by depth::apply_params
  double density = 0.01;                              ///< measurements per pixel
  std::uint64_t seed = 7;
  std::string peers;  ///< the peer executable ("" = chronoscan-depth-peers next to this one)
};

/// Samples the truth at `density`, runs the thesis's eight methods and the OpenCV peers (when
/// built) and writes depth_errors.png (image | mrf2 error | best peer's error),
/// depth_ranges.png (truth | mrf2 | best peer) and depth_mrf2.pfm into `dir`. Returns the
/// table (.text) and the summary["depth"] entry (.summary); each method's start is noted on
/// `log`. Missing data, or mrf2 or every peer failing: ran = false, .text says why.
StageReport run_depth_stage(const DepthStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
