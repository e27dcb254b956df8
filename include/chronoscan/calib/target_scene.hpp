// The calibration target (thesis fig. 4.10) as laser-simulator geometry, so that
// laser::simulate_capture scans it: the front rectangle, the four inclined trapezoids and the
// back board as laser::Polygon faces. The board is a flat plate kBoardThicknessM thick: its
// front face, its back face and its four rim faces; the mixed returns at its outer rim (fig.
// 4.9) come from the simulator's beam model (ch. 3).
#pragma once

#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/laser/scene.hpp"

namespace chronoscan::calib {

inline constexpr double kBoardThicknessM = 0.018;  ///< the simulated back board, metres

/// Appends the target's 11 faces to `scene.polygons`, placed by T_world_target (maps target
/// coordinates, target_model.hpp, to the scene's world frame). Throws std::invalid_argument
/// if model.validate() is not empty.
void add_target_to_laser_scene(laser::Scene& scene, const TargetModel& model,
                               const Isometry3& T_world_target);

}  // namespace chronoscan::calib
