// `chronoscan demo`, stage 6: the laser-camera calibration (thesis sec. 4.2) -- a simulated
// session of 18 poses of the truncated-pyramid target, the target located in every laser
// capture and image, the extrinsics solved on 14 poses and scored on the other 4 (sec.
// 4.2.6, fig. 4.17), scored against the truth, compared with the chessboard plane method on
// the same session, and a laser capture coloured from its image (fig. 4.18). With OpenCV's
// chessboard samples in the data cache (data/fetch.sh), also the intrinsics on those real
// images against OpenCV's own result.
#pragma once

#include <cstdint>
#include <string>

#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/experiments/stage.hpp"

namespace chronoscan::experiments {

struct CalibStageOptions {
  calib::SessionSpec spec;  ///< the simulated rig, noise and poses (18 poses, as sec. 4.2.6)
  int test_poses = 4;       ///< the last poses, held out
  /// OpenCV's chessboard samples (left*.jpg, 9x6 inner corners) and left_intrinsics.yml, from
  /// data/fetch.sh; the intrinsics part is skipped when the directory has no left*.jpg.
  std::string chessboard_dir = "data/cache/real/calib";
  double chessboard_square_m = 0.025;  ///< as left_intrinsics.yml records it

  std::string validate() const;  ///< empty, or names the field
};

/// Writes calib_errors.svg (fig. 4.17), calib_classified.ply (pose 0's laser points coloured
/// by plane, fig. 4.14), calib_coloured.ply (pose 0's capture coloured from its image, fig.
/// 4.18), calib_pose00.png (that image as taken), calib_extrinsics.json and, with the real
/// chessboards, calib_real_intrinsics.yaml into `dir`; returns the table (.text) and the
/// summary["calib"] entry (.summary). Throws std::invalid_argument for invalid options,
/// std::runtime_error if the session cannot be calibrated.
StageReport run_calib_stage(const CalibStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* log = nullptr);

}  // namespace chronoscan::experiments
