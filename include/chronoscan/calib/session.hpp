// A calibration session: what a rig records to calibrate itself -- for each of N poses of
// the target in front of the rig, a laser capture (a point cloud in the laser frame) and a
// camera image, the user's rough crop box and (optionally) region seeds; and for the peer, the
// same with a chessboard. On disk (docs/calib.md, "Session directories"):
//
//   DIR/session.json   {"camera": "camera.yaml", "target": "target.json",
//                       "board": {"cols": 9, "rows": 6, "square_m": 0.08},
//                       "initial_T_camera_laser": {"xyz_m": [..], "rpy_deg": [..]},
//                       "poses": [{"laser": "pose00/target.ply", "image": "pose00/target.png",
//                                  "crop": [xmin, ymin, zmin, xmax, ymax, zmax],
//                                  "seeds": "pose00/seeds.txt",            (optional)
//                                  "board_laser": "pose00/board.ply",      (optional)
//                                  "board_image": "pose00/board.png",      (optional)
//                                  "board_crop": [...]}, ...]}
//   DIR/camera.yaml, DIR/target.json, DIR/poseNN/...
//   DIR/truth.json     only for simulated sessions, never read by the calibration itself.
//
// Paths in session.json are relative to DIR. Poses are numbered from 0 in file order.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "chronoscan/calib/chessboard.hpp"
#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/plane_method.hpp"
#include "chronoscan/calib/target_image.hpp"
#include "chronoscan/calib/target_laser.hpp"
#include "chronoscan/calib/target_model.hpp"
#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/common/log.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::calib {

/// A pose as x, y, z (m) and roll, pitch, yaw (deg, R = Rz(yaw) Ry(pitch) Rx(roll)).
struct PoseXyzRpy {
  Vec3 xyz_m{0, 0, 0};
  Vec3 rpy_deg{0, 0, 0};
};
Isometry3 to_isometry(const PoseXyzRpy& pose);
PoseXyzRpy to_xyz_rpy(const Isometry3& T);

struct SessionPose {
  std::string laser;  ///< target point cloud (PLY/PCD/XYZ), laser frame
  std::string image;  ///< target image (PNG/JPEG), distorted as taken
  CropBox crop;
  std::optional<std::string> seeds;  ///< region seeds file (rectified-image pixels)
  std::optional<std::string> board_laser, board_image;  ///< the chessboard (plane method)
  std::optional<CropBox> board_crop;
};

struct Session {
  std::string dir;  ///< where it was read from (paths below are relative to it)
  camera::CameraModel camera;
  TargetModel target;
  ChessboardSpec board;
  Isometry3 initial_T_camera_laser = Isometry3::Identity();  ///< the rough guess
  std::vector<SessionPose> poses;
};

/// Reads DIR/session.json and the camera and target files it names. Throws CalibFileError
/// naming the file and field (missing key, wrong type, a pose without laser or image, ...).
Session read_session(const std::string& dir);
/// session.json text for a session (paths as stored).
std::string format_session_json(const Session& session);

/// One pose's two locators, as `calib extrinsics` runs them.
struct PoseObservation {
  int pose = 0;
  TargetLaserResult laser;
  TargetImageResult image;
  bool ok() const { return laser.ok && image.ok; }
};
struct SessionLocatorOptions {
  TargetLaserOptions laser;  ///< its crop is replaced by each pose's
  TargetImageOptions image;
  std::string validate() const;
};
/// Runs locate_target_in_laser and (after camera::rectify) locate_target_in_image on every
/// pose, in parallel. A pose whose file cannot be read throws (naming it); a pose whose
/// target is not found is reported in its results (ok() false).
std::vector<PoseObservation> observe_session(const Session& session,
                                             const SessionLocatorOptions& options,
                                             common::LogSink* log = nullptr);
/// The 8 correspondences of every pose that was located in both sensors.
std::vector<Correspondence> correspondences(const std::vector<PoseObservation>& observations);

/// observe_session's step for one pose, on data in memory: rectifies `distorted` once
/// (camera::rectify) and runs both locators (the laser's crop replaced by `crop`). The
/// result's `pose` is 0; the caller numbers it.
PoseObservation observe_pose(const cloud::PointCloud& cloud_laser, const depth::Image& distorted,
                             const CropBox& crop, const std::optional<RegionSeeds>& seeds,
                             const camera::CameraModel& camera, const TargetModel& target,
                             const SessionLocatorOptions& options);

/// One pose's chessboard for the plane method (the peer): the board found in the distorted
/// image (locate_board_in_image) and its plane in the crop (locate_board_in_laser).
struct BoardObservation {
  int pose = 0;
  BoardInImage image;
  BoardInLaser laser;
  bool ok() const { return image.ok && laser.ok; }
  std::string message() const { return !image.ok ? image.message : laser.message; }
  PlaneObservation plane() const { return {image.normal_camera, image.offset_m, laser.points}; }
};
BoardObservation observe_board(const cloud::PointCloud& cloud_laser, const depth::Image& distorted,
                               const CropBox& crop, const camera::CameraModel& camera,
                               const ChessboardSpec& board, const RansacPlaneOptions& ransac);
/// observe_board on every pose that has board_laser, board_image and board_crop, in
/// parallel; files that cannot be read throw (naming them).
std::vector<BoardObservation> observe_session_boards(const Session& session,
                                                     const RansacPlaneOptions& ransac,
                                                     common::LogSink* log = nullptr);
/// The plane observations of the boards found in both sensors.
std::vector<PlaneObservation> plane_observations(const std::vector<BoardObservation>& boards);

}  // namespace chronoscan::calib
