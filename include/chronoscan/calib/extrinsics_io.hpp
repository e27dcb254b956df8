// The extrinsics result file of `chronoscan calib extrinsics` (docs/calib.md, "The extrinsics
// file"): T_camera_laser (X_C = R X_L + T, eq. 4.10) as a 4x4 row-major matrix and as
// xyz_m + rpy_deg, the 6x6 covariance of ExtrinsicsResult (rotation vector in rad, then
// translation in m), the training RMS, the corner noise the covariance assumes, the pose and
// correspondence counts and, when the thesis's train/test protocol was run (sec. 4.2.6), the
// test set's errors.
//
//   {"format": "chronoscan-extrinsics", "version": 1,
//    "T_camera_laser": {"matrix": [[r00, r01, r02, tx], ..., [0, 0, 0, 1]],
//                       "xyz_m": [x, y, z], "rpy_deg": [roll, pitch, yaw]},
//    "covariance": [[6 numbers] x 6], "sigma_rotation_deg": [3], "sigma_translation_m": [3],
//    "converged": true, "rms_px": 0.31, "sigma_px": 0.3, "poses": 14,
//    "correspondences": 112,
//    "test": {"poses": 4, "correspondences": 32, "rms_px": 0.33, "mean_px": [-0.1, 0.0]}}
//
// The reader needs only "format", "version" and "T_camera_laser" (either form; when both are
// given they must agree), so a hand-written rough guess is a valid file; the sigmas are
// derived and not read back.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "chronoscan/calib/extrinsics.hpp"

namespace chronoscan::calib {

/// The errors of one set of correspondences under the estimate.
struct ExtrinsicsSetErrors {
  int poses = 0;
  std::size_t correspondences = 0;
  double rms_px = 0;
  Vec2 mean_px{0, 0};
};

struct ExtrinsicsFile {
  Isometry3 T_camera_laser = Isometry3::Identity();
  Matrix6 covariance = Matrix6::Zero();  ///< ExtrinsicsResult::covariance's parametrisation
  bool converged = true;
  double rms_px = 0;    ///< training residual RMS
  double sigma_px = 0;  ///< corner noise the covariance assumes
  int poses = 0;        ///< training poses
  std::size_t correspondences = 0;
  std::optional<ExtrinsicsSetErrors> test;
};

/// The file's content for a solve over `train` (poses counted by their pose index).
ExtrinsicsFile make_extrinsics_file(const ExtrinsicsResult& result,
                                    const std::vector<Correspondence>& train);

/// 1-sigma of the rotation (about the camera's x, y, z; deg) and translation (m) from the
/// covariance's diagonal.
struct ExtrinsicsSigmas {
  Vec3 rotation_deg{0, 0, 0};
  Vec3 translation_m{0, 0, 0};
};
ExtrinsicsSigmas extrinsics_sigmas(const Matrix6& covariance);

/// JSON text + newline. Throws std::invalid_argument for a non-rigid or non-finite transform.
std::string format_extrinsics(const ExtrinsicsFile& file);
/// Throws CalibFileError "<name>: <field>: <what>" for bad JSON, a missing or mistyped
/// field, a matrix that is not a rigid transform, or a covariance that is not symmetric.
ExtrinsicsFile parse_extrinsics(std::string_view text, const std::string& name);
ExtrinsicsFile read_extrinsics(const std::string& path);
/// format_extrinsics written atomically.
void write_extrinsics(const std::string& path, const ExtrinsicsFile& file);

}  // namespace chronoscan::calib
