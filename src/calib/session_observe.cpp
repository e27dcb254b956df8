// Running the locators over a session (session.hpp): per pose the target in the laser crop
// (sec. 4.2.3) and in the rectified image (sec. 4.2.4), and the chessboard for the plane
// method; in parallel over the poses.
#include <mutex>
#include <stdexcept>

#include "chronoscan/calib/session.hpp"
#include "chronoscan/camera/rectify.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/parallel.hpp"
#include "chronoscan/depth/image_io.hpp"

namespace chronoscan::calib {

namespace {

std::string in_dir(const std::string& dir, const std::string& file) {
  if (dir.empty() || file.front() == '/') return file;
  return dir.back() == '/' ? dir + file : dir + "/" + file;
}

/// Calls body(i) for every index in parallel, with "what" progress on `log`.
template <class Body>
void for_each_pose(std::size_t n, const char* what, common::LogSink* log, Body&& body) {
  std::mutex m;
  std::size_t done = 0;
  common::parallel_for(
      n,
      [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          body(i);
          std::lock_guard<std::mutex> lock(m);
          common::progress(log, what, ++done, n);
        }
      },
      0, 1);
}

}  // namespace

std::string SessionLocatorOptions::validate() const {
  TargetLaserOptions l = laser;
  l.crop = CropBox{};  // replaced by each pose's
  if (const std::string m = l.validate(); !m.empty()) return "SessionLocatorOptions.laser: " + m;
  if (const std::string m = image.validate(); !m.empty())
    return "SessionLocatorOptions.image: " + m;
  return "";
}

PoseObservation observe_pose(const cloud::PointCloud& cloud_laser, const depth::Image& distorted,
                             const CropBox& crop, const std::optional<RegionSeeds>& seeds,
                             const camera::CameraModel& camera, const TargetModel& target,
                             const SessionLocatorOptions& options) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  PoseObservation o;
  TargetLaserOptions lo = options.laser;
  lo.crop = crop;
  o.laser = locate_target_in_laser(cloud_laser, target, lo);
  const depth::Image rectified = camera::rectify(distorted, camera);
  o.image = locate_target_in_image(rectified, target, seeds, options.image);
  return o;
}

std::vector<PoseObservation> observe_session(const Session& session,
                                             const SessionLocatorOptions& options,
                                             common::LogSink* log) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  std::vector<PoseObservation> out(session.poses.size());
  for_each_pose(out.size(), "calib observe", log, [&](std::size_t i) {
    const SessionPose& p = session.poses[i];
    const cloud::PointCloud cloud = cloud::read_point_cloud(in_dir(session.dir, p.laser));
    const depth::Image image = depth::read_image(in_dir(session.dir, p.image));
    std::optional<RegionSeeds> seeds;
    if (p.seeds) seeds = read_region_seeds(in_dir(session.dir, *p.seeds));
    out[i] = observe_pose(cloud, image, p.crop, seeds, session.camera, session.target, options);
    out[i].pose = static_cast<int>(i);
  });
  for (const PoseObservation& o : out)
    if (!o.ok())
      common::note(log,
                   "pose " + std::to_string(o.pose) + ": " +
                       (o.laser.ok ? "image: " + o.image.message : "laser: " + o.laser.message));
  return out;
}

std::vector<Correspondence> correspondences(const std::vector<PoseObservation>& observations) {
  std::vector<Correspondence> out;
  for (const PoseObservation& o : observations) {
    if (!o.ok()) continue;
    const auto factors = corner_error_factors(o.laser);
    for (int k = 0; k < kTargetCorners; ++k)
      out.push_back({o.laser.corners_laser[k], o.image.corners_px[k], o.pose, k, factors[k]});
  }
  return out;
}

BoardObservation observe_board(const cloud::PointCloud& cloud_laser, const depth::Image& distorted,
                               const CropBox& crop, const camera::CameraModel& camera,
                               const ChessboardSpec& board, const RansacPlaneOptions& ransac) {
  BoardObservation o;
  o.image = locate_board_in_image(distorted, camera, board);
  o.laser = locate_board_in_laser(cloud_laser, crop, ransac);
  return o;
}

std::vector<BoardObservation> observe_session_boards(const Session& session,
                                                     const RansacPlaneOptions& ransac,
                                                     common::LogSink* log) {
  std::vector<std::size_t> with_board;
  for (std::size_t i = 0; i < session.poses.size(); ++i)
    if (session.poses[i].board_laser) with_board.push_back(i);
  std::vector<BoardObservation> out(with_board.size());
  for_each_pose(out.size(), "calib boards", log, [&](std::size_t j) {
    const SessionPose& p = session.poses[with_board[j]];
    const cloud::PointCloud cloud = cloud::read_point_cloud(in_dir(session.dir, *p.board_laser));
    const depth::Image image = depth::read_image(in_dir(session.dir, *p.board_image));
    out[j] = observe_board(cloud, image, *p.board_crop, session.camera, session.board, ransac);
    out[j].pose = static_cast<int>(with_board[j]);
  });
  return out;
}

std::vector<PlaneObservation> plane_observations(const std::vector<BoardObservation>& boards) {
  std::vector<PlaneObservation> out;
  for (const BoardObservation& b : boards)
    if (b.ok()) out.push_back(b.plane());
  return out;
}

}  // namespace chronoscan::calib
