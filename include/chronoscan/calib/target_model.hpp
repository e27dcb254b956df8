// The calibration target of thesis sec. 4.2.1 (fig. 4.10, after Posner et al.): a truncated
// pyramid standing on a flat back board. Its front plane (a small rectangle) and the back
// board are coloured; the four inclined sides are neutral. Every edge of the pyramid is the
// intersection of two planes, so the laser never sees a depth step on it (no mixed returns
// but at the board's outer rim), and the 8 corners can be found without searching for edges.
//
// Target frame: origin at the centre of the back board's front face, x right, y up, z out of
// the board towards the viewer; the front plane is at z = depth_m. Corners, as seen from the
// front: 0-3 the front rectangle, 4-7 the base (where the sides meet the board), each in the
// order top-left, top-right, bottom-right, bottom-left.
//
// The model file is JSON (docs/calib.md):
//   {"target": {"front_width_m": 0.4, "front_height_m": 0.3, "base_width_m": 0.8,
//               "base_height_m": 0.6, "depth_m": 0.2, "board_width_m": 1.3,
//               "board_height_m": 1.0, "front_rgb": [220, 30, 30], "back_rgb": [30, 60, 220],
//               "side_rgb": [235, 235, 235]}}
// with every field optional (defaults below).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <stdexcept>
#include <string>
#include <string_view>

namespace chronoscan::calib {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Isometry3 = Eigen::Isometry3d;
using Rgb = std::array<int, 3>;  ///< 0-255

class CalibFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TargetModel {
  double front_width_m = 0.40, front_height_m = 0.30;  ///< the front rectangle
  double base_width_m = 0.80, base_height_m = 0.60;    ///< where the sides meet the board
  double depth_m = 0.20;                               ///< front plane above the board
  double board_width_m = 1.30, board_height_m = 1.00;  ///< the back board's outer size
  Rgb front_rgb{220, 30, 30};                          ///< front plane colour
  Rgb back_rgb{30, 60, 220};                           ///< back board colour
  Rgb side_rgb{235, 235, 235};                         ///< inclined sides' colour

  /// Empty when usable: sizes > 0, front < base < board in both directions; else a message
  /// naming the field ("TargetModel.front_width_m must be < base_width_m").
  std::string validate() const;
};

/// The target's six planes. kFront and kBack share a normal (+z), hence the 5 directions of
/// fig. 4.13.
enum class TargetPlane { kFront = 0, kBack, kTop, kBottom, kLeft, kRight };
inline constexpr int kTargetPlanes = 6;
inline constexpr int kTargetCorners = 8;
const char* target_plane_name(TargetPlane plane);  ///< "front", "back", "top", ...

/// A plane of the model: a point c on it and its outward unit normal n (target frame).
struct ModelPlane {
  Vec3 point;
  Vec3 normal;
};

std::array<Vec3, kTargetCorners> target_corners(const TargetModel& model);
std::array<ModelPlane, kTargetPlanes> target_planes(const TargetModel& model);
/// The corners of each face as a convex polygon (target frame): the front rectangle, the four
/// trapezoids, and the back board (its outer rectangle; the pyramid's base lies on it).
std::array<std::array<Vec3, 4>, kTargetPlanes> target_faces(const TargetModel& model);

/// Throws CalibFileError naming `name` and the field for bad JSON or values.
TargetModel parse_target_model(std::string_view json_text, const std::string& name);
TargetModel read_target_model(const std::string& path);
std::string format_target_model(const TargetModel& model);  ///< JSON text + newline

}  // namespace chronoscan::calib
