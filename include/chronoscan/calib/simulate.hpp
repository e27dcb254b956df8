// Simulated calibration sessions (`chronoscan calib simulate`, docs/calib.md): a rig of the
// nodding laser (ch. 3, laser::simulate_capture) and a camera (camera::render) looking at the
// truncated-pyramid target of sec. 4.2 from N poses, 2-4 m ahead, and at a chessboard from as
// many poses (for the plane method, the peer), in a scene with a floor and a textured wall
// behind. Each pose gives what a user would record -- the laser capture's points in the laser
// frame, the distorted image, a rough crop box and rough region seeds -- and, kept apart, the
// truth: T_camera_laser, every target's pose and its corners in both sensors.
//
// Frames: the laser frame is the simulator's vehicle frame (laser/nodder.hpp: x right, y
// forward, z up) with the nod axis at its origin (T_vehicle_nodder = I); the floor is
// `laser_height_m` below it. The camera frame is OpenCV's (x right, y down, z forward).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/calib/chessboard.hpp"
#include "chronoscan/calib/session.hpp"
#include "chronoscan/calib/target_image.hpp"
#include "chronoscan/calib/target_laser.hpp"
#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib {

/// A simulated session as `calib simulate` is asked for it. Every random choice is drawn
/// from `seed`, so a spec names its session exactly.
struct SessionSpec {
  int poses = 18;  ///< target poses (and as many chessboard poses)
  std::uint64_t seed = 1;
  // The laser (LMS200 on the nodder of ch. 3).
  double range_sigma_m = 0.015;  ///< range noise, m
  double laser_seconds = 20;     ///< stationary capture per pose, s (about 16 nods; 2.4 s
                                 ///< leaves the sides too few points, 10 s lets a few
                                 ///< poses' corners off by 1-3 cm: docs/calib.md)
  double laser_height_m = 1.0;   ///< nod axis above the floor, m
  // The camera.
  camera::CameraModel camera{640, 480, 525, 525, 319.5, 239.5, {-0.25, 0.1, 0.001, -0.0005, 0}};
  double image_noise_sigma = 2;  ///< sensor noise, grey levels
  double blur_sigma_px = 1;      ///< optical blur, pixels
  int supersample = 4;           ///< samples per pixel along each axis
  double vignetting = 0.15;      ///< fractional darkening at the corners
  // The rig: the camera's nominal place in the laser frame and its per-session deviation.
  Vec3 camera_position_m{0.05, 0.08, 0.15};  ///< camera centre in the laser frame, m
  double mount_rotation_deg = 3;      ///< true mount = nominal turned by up to this per axis, deg
  double mount_offset_m = 0.02;       ///< and moved by up to this per axis, m
  double guess_rotation_deg = 5;      ///< rough guess = truth turned by up to this, deg
  double guess_translation_m = 0.05;  ///< and moved by up to this per axis, m
  // The poses.
  TargetModel target;
  ChessboardSpec board;
  double min_distance_m = 2, max_distance_m = 4;  ///< target centre from the camera, m
  double max_yaw_deg = 30, max_pitch_deg = 30;    ///< turn away from facing the rig, deg
  double max_roll_deg = 10;                       ///< about the target's own z, deg
  double max_face_angle_deg = 60;  ///< every face of the target (and the chessboard) within
                                   ///< this of each sensor's line of sight: the protocol
  double image_margin_px = 8;      ///< the whole target stays this far inside the image
  double crop_margin_m = 0.2;      ///< the user's crop box: this much around the target, m
  double crop_jitter_m = 0.05;     ///< each face of the box moved by up to this, m
  double seed_jitter_px = 3;       ///< region seeds: the true centres moved by up to this, px
  bool chessboard = true;          ///< also simulate the chessboard poses (the plane method)

  /// Empty when usable; else a message naming the field ("SessionSpec.poses must be >= 1").
  std::string validate() const;
};

/// What a user records at one pose.
struct SimulatedPose {
  cloud::PointCloud target_cloud;  ///< the capture's points, laser frame
  depth::Image target_image;       ///< RGB, distorted as taken
  CropBox crop;
  RegionSeeds seeds;              ///< rectified-image pixels
  cloud::PointCloud board_cloud;  ///< the chessboard capture (empty without chessboard)
  depth::Image board_image;
  CropBox board_crop;
};

/// What the user does not know.
struct PoseTruth {
  Isometry3 T_laser_target = Isometry3::Identity();
  std::array<Vec3, kTargetCorners> corners_laser{};  ///< model corners, laser frame
  std::array<Vec2, kTargetCorners> corners_px{};     ///< rectified-image pixels
  Isometry3 T_laser_board = Isometry3::Identity();
  std::size_t mixed_returns = 0;  ///< of the target capture
};
struct SessionTruth {
  Isometry3 T_camera_laser = Isometry3::Identity();
  std::vector<PoseTruth> poses;
};

struct SimulatedSession {
  SessionSpec spec;
  Isometry3 initial_T_camera_laser = Isometry3::Identity();  ///< the rough guess
  std::vector<SimulatedPose> poses;
  SessionTruth truth;
};

/// Simulates every pose (in parallel); progress ("calib simulate", poses) goes to `log`.
/// Throws std::invalid_argument for an invalid spec, std::runtime_error when no pose that
/// keeps the target in view of both sensors can be drawn.
SimulatedSession simulate_session(const SessionSpec& spec, common::LogSink* log = nullptr);

/// The session's rough guess and poses as they would be written (paths "poseNN/...").
Session session_of(const SimulatedSession& simulated);
/// truth.json text (JSON, newline-terminated): T_camera_laser and every pose's truth.
std::string format_session_truth(const SimulatedSession& simulated);
/// Writes DIR/session.json, camera.yaml, target.json, truth.json and poseNN/ (target.ply,
/// target.png, seeds.txt, and board.ply, board.png with the chessboard), all or nothing
/// (a staged directory). Throws std::runtime_error naming the path on failure.
void write_session(const std::string& dir, const SimulatedSession& simulated);

}  // namespace chronoscan::calib
