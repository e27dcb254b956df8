// The session simulator (simulate.hpp): the rig (the true T_camera_laser and the rough
// guess), the poses of the target and of the chessboard (drawn until the whole object is in
// view of both sensors), and per pose one laser capture and one image of each.
#include "chronoscan/calib/simulate.hpp"

#include <cmath>
#include <mutex>
#include <stdexcept>

#include "chronoscan/calib/target_scene.hpp"
#include "chronoscan/common/parallel.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "simulate_internal.hpp"

namespace chronoscan::calib {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;
constexpr int kMaxDraws = 20000;  ///< per pose, before giving up

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
Vec3 uniform_box(std::mt19937_64& rng, double half) {
  return {uniform(rng, -half, half), uniform(rng, -half, half), uniform(rng, -half, half)};
}
Vec3 random_axis(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Vec3 a(n(rng), n(rng), n(rng));
  return a.norm() > 1e-9 ? a.normalized() : Vec3::UnitZ();
}
Eigen::Matrix3d rotation_vector(const Vec3& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

/// An object placed in view: its outline points and faces (centre, outward normal), in a
/// canonical frame whose z points towards the rig and y up.
struct ViewedObject {
  std::vector<Vec3> points;
  std::vector<std::pair<Vec3, Vec3>> faces;
  double min_face_cos = 0;  ///< each face turned at most acos(this) from each sensor
};

// Draws object poses for a rig until one keeps the object wholly in view.
struct PoseSampler {
  const SessionSpec& s;
  Isometry3 T_camera_laser, T_laser_camera;
  laser::NodderMotion nod;  ///< the nominal nod range

  PoseSampler(const SessionSpec& spec, const Isometry3& T_cl)
      : s(spec), T_camera_laser(T_cl), T_laser_camera(T_cl.inverse()) {}

  bool laser_sees(const Vec3& p) const {
    const double elevation = std::atan2(p.z(), p.y()) / kDeg;
    const double theta = std::atan2(std::hypot(p.y(), p.z()), p.x()) / kDeg;
    return p.y() > 0 && elevation > nod.gamma_min_deg + 2 && elevation < nod.gamma_max_deg - 2 &&
           theta > 5 && theta < 175;
  }
  bool camera_sees(const Vec3& p_laser) const {
    const Vec3 pc = T_camera_laser * p_laser;
    const auto r = camera::project_rectified(s.camera, pc);
    const auto d = camera::project(s.camera, pc);
    const double m = s.image_margin_px, w = s.camera.width, h = s.camera.height;
    auto inside = [&](const Vec2& q) {
      return q.x() >= m && q.y() >= m && q.x() <= w - 1 - m && q.y() <= h - 1 - m;
    };
    return pc.z() > 0.3 && r && d && inside(*r) && inside(*d);
  }
  bool in_view(const ViewedObject& o, const Isometry3& T) const {
    const double floor_z = -s.laser_height_m + 0.1, wall_y = detail::wall_distance_m(s) - 0.3;
    for (const Vec3& q : o.points) {
      const Vec3 p = T * q;
      if (p.z() < floor_z || p.y() > wall_y || !laser_sees(p) || !camera_sees(p)) return false;
    }
    const Vec3 sensors[2] = {Vec3::Zero(), T_laser_camera.translation()};
    for (const auto& [c, n] : o.faces) {
      const Vec3 cw = T * c, nw = T.linear() * n;
      for (const Vec3& sensor : sensors)
        if (nw.dot((sensor - cw).normalized()) < o.min_face_cos) return false;
    }
    return true;
  }
  /// A canonical pose: centre on the ray of a random pixel at a random distance, facing the
  /// rig, turned by the spec's yaw, pitch and roll.
  Isometry3 draw(std::mt19937_64& rng) const {
    const Vec2 pixel(uniform(rng, 0, s.camera.width - 1), uniform(rng, 0, s.camera.height - 1));
    const double d = uniform(rng, s.min_distance_m, s.max_distance_m);
    const Vec3 centre = T_laser_camera * (camera::pixel_ray(s.camera, pixel) * d);
    const Vec3 rig = 0.5 * T_laser_camera.translation();
    const Vec3 z = (rig - centre).normalized();
    const Vec3 x = Vec3::UnitZ().cross(z).normalized();
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;
    const Eigen::Matrix3d turn =
        (Eigen::AngleAxisd(uniform(rng, -s.max_yaw_deg, s.max_yaw_deg) * kDeg, Vec3::UnitY()) *
         Eigen::AngleAxisd(uniform(rng, -s.max_pitch_deg, s.max_pitch_deg) * kDeg, Vec3::UnitX()) *
         Eigen::AngleAxisd(uniform(rng, -s.max_roll_deg, s.max_roll_deg) * kDeg, Vec3::UnitZ()))
            .toRotationMatrix();
    Isometry3 T = Isometry3::Identity();
    T.linear() = R * turn;
    T.translation() = centre;
    return T;
  }
  Isometry3 place(const ViewedObject& o, std::mt19937_64& rng, const char* what) const {
    for (int i = 0; i < kMaxDraws; ++i) {
      const Isometry3 T = draw(rng);
      if (in_view(o, T)) return T;
    }
    throw std::runtime_error(std::string("calib simulate: no pose of the ") + what +
                             " keeps it in view of both sensors (camera, distances, angles)");
  }
};

ViewedObject target_object(const TargetModel& m, double max_face_angle_deg) {
  ViewedObject o;
  const auto faces = target_faces(m);
  for (const Vec3& p : faces[static_cast<int>(TargetPlane::kBack)]) o.points.push_back(p);
  for (const Vec3& p : target_corners(m)) o.points.push_back(p);
  for (const ModelPlane& p : target_planes(m)) o.faces.emplace_back(p.point, p.normal);
  o.min_face_cos = std::cos(max_face_angle_deg * kDeg);
  return o;
}

/// The board frame (x along rows, y down, z into the board) from the canonical frame, the
/// board's centre at the canonical origin.
Isometry3 canonical_T_board(const ChessboardSpec& b) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Vec3 centre(0.5 * (b.cols - 1) * b.square_m, 0.5 * (b.rows - 1) * b.square_m, 0);
  T.translation() = -(T.linear() * centre);
  return T;
}

ViewedObject board_object(const ChessboardSpec& b) {
  ViewedObject o;
  const Isometry3 T = canonical_T_board(b);
  for (const Vec3& p : board_outline(b)) o.points.push_back(T * p);
  o.faces.emplace_back(Vec3::Zero(), Vec3::UnitZ());
  o.min_face_cos = std::cos(60 * kDeg);
  return o;
}

CropBox crop_around(const std::vector<Vec3>& points, const SessionSpec& s, std::mt19937_64& rng) {
  CropBox c{Vec3::Constant(1e9), Vec3::Constant(-1e9)};
  for (const Vec3& p : points) {
    c.min = c.min.cwiseMin(p);
    c.max = c.max.cwiseMax(p);
  }
  c.min -= Vec3::Constant(s.crop_margin_m) + uniform_box(rng, s.crop_jitter_m);
  c.max += Vec3::Constant(s.crop_margin_m) + uniform_box(rng, s.crop_jitter_m);
  return c;
}

// One pose's truth and the user's inputs that need no sensor (crop, seeds).
void plan_pose(const SessionSpec& s, const PoseSampler& sampler, std::mt19937_64& rng,
               SimulatedPose& pose, PoseTruth& truth) {
  const ViewedObject target = target_object(s.target, s.max_face_angle_deg);
  truth.T_laser_target = sampler.place(target, rng, "target");
  const auto corners = target_corners(s.target);
  std::vector<Vec3> outline;
  for (int k = 0; k < kTargetCorners; ++k) {
    truth.corners_laser[k] = truth.T_laser_target * corners[k];
    truth.corners_px[k] =
        *camera::project_rectified(s.camera, sampler.T_camera_laser * truth.corners_laser[k]);
  }
  for (const Vec3& p : target.points) {
    outline.push_back(truth.T_laser_target * p);
    outline.push_back(truth.T_laser_target * (p - kBoardThicknessM * Vec3::UnitZ()));
  }
  pose.crop = crop_around(outline, s, rng);
  auto seed_at = [&](const Vec3& p_target) {
    const Vec3 pc = sampler.T_camera_laser * (truth.T_laser_target * p_target);
    const Vec2 jitter(uniform(rng, -s.seed_jitter_px, s.seed_jitter_px),
                      uniform(rng, -s.seed_jitter_px, s.seed_jitter_px));
    return Vec2(*camera::project_rectified(s.camera, pc) + jitter);
  };
  pose.seeds.front = seed_at(Vec3(0, 0, s.target.depth_m));
  pose.seeds.back = seed_at(Vec3(-0.25 * (s.target.base_width_m + s.target.board_width_m), 0, 0));
  if (!s.chessboard) return;
  const ViewedObject board = board_object(s.board);
  truth.T_laser_board = sampler.place(board, rng, "chessboard") * canonical_T_board(s.board);
  outline.clear();
  for (const Vec3& p : board_outline(s.board)) outline.push_back(truth.T_laser_board * p);
  pose.board_crop = crop_around(outline, s, rng);
}

// One pose's captures and images (the expensive part, run in parallel).
void record_pose(const SessionSpec& s, const Isometry3& T_camera_laser, std::size_t i,
                 SimulatedPose& pose, PoseTruth& truth) {
  laser::Scene scan = detail::laser_background(s);
  add_target_to_laser_scene(scan, s.target, truth.T_laser_target);
  pose.target_cloud =
      detail::laser_capture(scan, s, detail::derived_seed(s.seed, i, 1), &truth.mixed_returns);
  camera::RenderScene view = detail::render_background(s);
  detail::add_target_to_render_scene(view, s.target, truth.T_laser_target);
  pose.target_image =
      detail::camera_image(view, s, T_camera_laser, detail::derived_seed(s.seed, i, 2));
  if (!s.chessboard) return;
  laser::Scene board_scan = detail::laser_background(s);
  detail::add_board_to_laser_scene(board_scan, s.board, truth.T_laser_board);
  pose.board_cloud = detail::laser_capture(board_scan, s, detail::derived_seed(s.seed, i, 3));
  camera::RenderScene board_view = detail::render_background(s);
  detail::add_board_to_render_scene(board_view, s.board, truth.T_laser_board);
  pose.board_image =
      detail::camera_image(board_view, s, T_camera_laser, detail::derived_seed(s.seed, i, 4));
}

}  // namespace

std::string SessionSpec::validate() const {
  const std::string p = "SessionSpec.";
  if (poses < 1) return p + "poses must be >= 1";
  if (!(range_sigma_m >= 0)) return p + "range_sigma_m must be >= 0";
  if (!(laser_seconds >= 0.5 && laser_seconds <= 60))
    return p + "laser_seconds must be in [0.5, 60]";
  if (!(laser_height_m > 0.2)) return p + "laser_height_m must be > 0.2";
  if (const std::string m = camera.validate(); !m.empty()) return p + "camera: " + m;
  if (!(image_noise_sigma >= 0)) return p + "image_noise_sigma must be >= 0";
  if (!(blur_sigma_px >= 0)) return p + "blur_sigma_px must be >= 0";
  if (supersample < 1 || supersample > 16) return p + "supersample must be in [1, 16]";
  if (!(vignetting >= 0 && vignetting <= 0.9)) return p + "vignetting must be in [0, 0.9]";
  if (!camera_position_m.allFinite() || camera_position_m.norm() > 2)
    return p + "camera_position_m must be finite and within 2 m of the laser";
  if (!(mount_rotation_deg >= 0 && mount_rotation_deg <= 20))
    return p + "mount_rotation_deg must be in [0, 20]";
  if (!(mount_offset_m >= 0 && mount_offset_m <= 0.5))
    return p + "mount_offset_m must be in [0, 0.5]";
  if (!(guess_rotation_deg >= 0 && guess_rotation_deg <= 90))
    return p + "guess_rotation_deg must be in [0, 90]";
  if (!(guess_translation_m >= 0 && guess_translation_m <= 2))
    return p + "guess_translation_m must be in [0, 2]";
  if (const std::string m = target.validate(); !m.empty()) return p + "target: " + m;
  if (const std::string m = board.validate(); !m.empty()) return p + "board: " + m;
  if (!(min_distance_m >= 0.5 && min_distance_m <= max_distance_m && max_distance_m <= 20))
    return p + "min_distance_m must be >= 0.5 and <= max_distance_m <= 20";
  if (!(max_yaw_deg >= 0 && max_yaw_deg < 80)) return p + "max_yaw_deg must be in [0, 80)";
  if (!(max_pitch_deg >= 0 && max_pitch_deg < 80)) return p + "max_pitch_deg must be in [0, 80)";
  if (!(max_roll_deg >= 0 && max_roll_deg <= 180)) return p + "max_roll_deg must be in [0, 180]";
  if (!(max_face_angle_deg > 0 && max_face_angle_deg < 90))
    return p + "max_face_angle_deg must be in (0, 90)";
  if (!(image_margin_px >= 0)) return p + "image_margin_px must be >= 0";
  if (!(crop_margin_m >= 0 && crop_jitter_m >= 0 && crop_jitter_m <= crop_margin_m))
    return p + "crop_margin_m and crop_jitter_m must be >= 0, crop_jitter_m <= crop_margin_m";
  if (!(seed_jitter_px >= 0)) return p + "seed_jitter_px must be >= 0";
  return "";
}

SimulatedSession simulate_session(const SessionSpec& spec, common::LogSink* log) {
  if (const std::string m = spec.validate(); !m.empty()) throw std::invalid_argument(m);
  SimulatedSession out;
  out.spec = spec;
  std::mt19937_64 rng(detail::derived_seed(spec.seed, 0, 0));
  // The rig: nominal axes (camera x = laser x, camera y = -laser z, camera z = laser y),
  // turned and moved by the mount's error.
  Eigen::Matrix3d R0;
  R0 << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  const Eigen::Matrix3d R = rotation_vector(uniform_box(rng, spec.mount_rotation_deg * kDeg)) * R0;
  const Vec3 centre = spec.camera_position_m + uniform_box(rng, spec.mount_offset_m);
  Isometry3& T = out.truth.T_camera_laser;
  T.linear() = R;
  T.translation() = -(R * centre);
  Isometry3& G = out.initial_T_camera_laser;
  G.linear() =
      rotation_vector(random_axis(rng) * uniform(rng, 0, spec.guess_rotation_deg) * kDeg) * R;
  G.translation() = T.translation() + uniform_box(rng, spec.guess_translation_m);
  // The poses: drawn in order from one stream, then recorded in parallel.
  const PoseSampler sampler(spec, T);
  const std::size_t n = static_cast<std::size_t>(spec.poses);
  out.poses.resize(n);
  out.truth.poses.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    plan_pose(spec, sampler, rng, out.poses[i], out.truth.poses[i]);
  std::mutex progress_mutex;
  std::size_t done = 0;
  common::parallel_for(
      n,
      [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          record_pose(spec, T, i, out.poses[i], out.truth.poses[i]);
          std::lock_guard<std::mutex> lock(progress_mutex);
          common::progress(log, "calib simulate", ++done, n);
        }
      },
      0, 1);
  return out;
}

}  // namespace chronoscan::calib
