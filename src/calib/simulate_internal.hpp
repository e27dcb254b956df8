// Private parts of the session simulator (simulate.cpp draws the rig and the poses,
// simulate_scene.cpp builds the scenes and runs the laser simulator and the renderer,
// simulate_write.cpp writes the directory).
#pragma once

#include <cstdint>
#include <random>

#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/camera/render.hpp"
#include "chronoscan/laser/scene.hpp"

namespace chronoscan::calib::detail {

/// A seed for stream `stream` of item `index` of a session (splitmix64 of the three).
std::uint64_t derived_seed(std::uint64_t seed, std::uint64_t index, std::uint64_t stream);

/// The floor, the wall behind and nothing else, for the laser and for the camera.
laser::Scene laser_background(const SessionSpec& spec);
camera::RenderScene render_background(const SessionSpec& spec);
/// The wall's distance ahead of the laser (y), m.
double wall_distance_m(const SessionSpec& spec);

/// The target's faces (coloured as the model says, mildly shaded) into `scene`.
void add_target_to_render_scene(camera::RenderScene& scene, const TargetModel& model,
                                const Isometry3& T_world_target);
/// The chessboard (checker squares and white margin) into each scene.
void add_board_to_render_scene(camera::RenderScene& scene, const ChessboardSpec& board,
                               const Isometry3& T_world_board);
void add_board_to_laser_scene(laser::Scene& scene, const ChessboardSpec& board,
                              const Isometry3& T_world_board);

/// One laser capture of `scene` (laser_seconds long, from `seed`), its points in the laser
/// frame made with the simulator's true calibration; `mixed` gets its mixed-return count.
cloud::PointCloud laser_capture(const laser::Scene& scene, const SessionSpec& spec,
                                std::uint64_t seed, std::size_t* mixed = nullptr);
/// The distorted RGB image of `scene` from the camera at T_camera_laser (world = laser frame).
depth::Image camera_image(const camera::RenderScene& scene, const SessionSpec& spec,
                          const Isometry3& T_camera_laser, std::uint64_t seed);

}  // namespace chronoscan::calib::detail
