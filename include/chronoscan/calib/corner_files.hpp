// One pose's located target corners, as `chronoscan calib target-laser` and `calib
// target-image` write them and `calib extrinsics --laser ... --image ...` reads them
// (docs/calib.md, "Corner files").
//
// Laser side (sec. 4.2.3):
//   {"format": "chronoscan-target-laser-corners", "version": 1, "source": "pose00/target.ply",
//    "corners_laser": [[x, y, z] x 8],            model corner order (target_model.hpp)
//    "T_laser_target": {"matrix": [[..] x 4], "xyz_m": [..], "rpy_deg": [..]},
//    "covariance": [[6 numbers] x 6],             the pose's, [rotation vector (rad), t (m)]
//    "plane_points": {"front": 412, "back": 2301, "top": .., "bottom": .., "left": ..,
//                     "right": ..},
//    "rms_m": 0.011, "iterations": 7, "cropped_points": 5120, "ransac_planes": 5,
//    "gated_out": 640}
// Image side (sec. 4.2.4):
//   {"format": "chronoscan-target-image-corners", "version": 1, "source": "pose00/target.png",
//    "corners_px": [[u, v] x 8],                  rectified image, model corner order
//    "line_rms_px": [8 numbers], "front_region_px": 5230, "back_region_px": 40210}
//
// The readers need format, version and the corners; the other fields are optional (a
// hand-made file of corners is enough for `calib extrinsics`).
#pragma once

#include <string>
#include <string_view>

#include "chronoscan/calib/target_image.hpp"
#include "chronoscan/calib/target_laser.hpp"

namespace chronoscan::calib {

/// JSON text + newline of a located target (result.ok); `source` names the input it came
/// from. Throws std::invalid_argument for a result that is not ok or has non-finite corners.
std::string format_laser_corners(const TargetLaserResult& result, const std::string& source);
std::string format_image_corners(const TargetImageResult& result, const std::string& source);

/// The file as a result with ok = true (points and labels empty). Throws CalibFileError
/// "<name>: <field>: <what>" for bad JSON or a missing, mistyped or non-finite field.
TargetLaserResult parse_laser_corners(std::string_view text, const std::string& name);
TargetImageResult parse_image_corners(std::string_view text, const std::string& name);
TargetLaserResult read_laser_corners(const std::string& path);
TargetImageResult read_image_corners(const std::string& path);

}  // namespace chronoscan::calib
