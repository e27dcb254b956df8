// Writing a simulated session (simulate.hpp): the directory of session.hpp, with the truth in
// truth.json beside it, all or nothing through a staged directory.
#include <filesystem>
#include <stdexcept>

#include "calib_file_json.hpp"
#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/depth/image_io.hpp"

namespace chronoscan::calib {

using detail::Json;

namespace {

std::string pose_dir(std::size_t i) {
  return std::string("pose") + (i < 10 ? "0" : "") + std::to_string(i);
}

std::string seeds_text(const RegionSeeds& s) {
  Json front = detail::vector_json(s.front), back = detail::vector_json(s.back);
  return "# rough seeds of the coloured regions, rectified-image pixels (u v)\nfront " +
         front[0].dump() + " " + front[1].dump() + "\nback " + back[0].dump() + " " +
         back[1].dump() + "\n";
}

Json spec_json(const SessionSpec& s) {
  return {{"poses", s.poses},
          {"seed", s.seed},
          {"range_sigma_m", s.range_sigma_m},
          {"laser_seconds", s.laser_seconds},
          {"laser_height_m", s.laser_height_m},
          {"image_noise_sigma", s.image_noise_sigma},
          {"blur_sigma_px", s.blur_sigma_px},
          {"supersample", s.supersample},
          {"vignetting", s.vignetting},
          {"camera_position_m", detail::vector_json(s.camera_position_m)},
          {"mount_rotation_deg", s.mount_rotation_deg},
          {"mount_offset_m", s.mount_offset_m},
          {"guess_rotation_deg", s.guess_rotation_deg},
          {"guess_translation_m", s.guess_translation_m},
          {"distance_m", {s.min_distance_m, s.max_distance_m}},
          {"max_yaw_deg", s.max_yaw_deg},
          {"max_pitch_deg", s.max_pitch_deg},
          {"max_roll_deg", s.max_roll_deg},
          {"max_face_angle_deg", s.max_face_angle_deg},
          {"crop_margin_m", s.crop_margin_m},
          {"seed_jitter_px", s.seed_jitter_px},
          {"chessboard", s.chessboard}};
}

}  // namespace

Session session_of(const SimulatedSession& sim) {
  Session s;
  s.camera = sim.spec.camera;
  s.target = sim.spec.target;
  s.board = sim.spec.board;
  s.initial_T_camera_laser = sim.initial_T_camera_laser;
  for (std::size_t i = 0; i < sim.poses.size(); ++i) {
    const std::string d = pose_dir(i) + "/";
    SessionPose p;
    p.laser = d + "target.ply";
    p.image = d + "target.png";
    p.crop = sim.poses[i].crop;
    p.seeds = d + "seeds.txt";
    if (sim.spec.chessboard) {
      p.board_laser = d + "board.ply";
      p.board_image = d + "board.png";
      p.board_crop = sim.poses[i].board_crop;
    }
    s.poses.push_back(p);
  }
  return s;
}

std::string format_session_truth(const SimulatedSession& sim) {
  Json poses = Json::array();
  for (std::size_t i = 0; i < sim.truth.poses.size(); ++i) {
    const PoseTruth& t = sim.truth.poses[i];
    Json corners_laser = Json::array(), corners_px = Json::array();
    for (int k = 0; k < kTargetCorners; ++k) {
      corners_laser.push_back(detail::vector_json(t.corners_laser[k]));
      corners_px.push_back(detail::vector_json(t.corners_px[k]));
    }
    Json j = {{"pose", i},
              {"T_laser_target", detail::transform_json(t.T_laser_target)},
              {"corners_laser", corners_laser},
              {"corners_px", corners_px},
              {"mixed_returns", t.mixed_returns}};
    if (sim.spec.chessboard) j["T_laser_board"] = detail::transform_json(t.T_laser_board);
    poses.push_back(j);
  }
  const Json doc = {{"format", "chronoscan-calib-session-truth"},
                    {"version", 1},
                    {"spec", spec_json(sim.spec)},
                    {"T_camera_laser", detail::transform_json(sim.truth.T_camera_laser)},
                    {"poses", poses}};
  return detail::dump_json(doc);
}

void write_session(const std::string& dir, const SimulatedSession& sim) {
  const Session session = session_of(sim);
  common::StagedDirectory out(dir);
  common::write_file_atomically(out.path("session.json"), format_session_json(session));
  common::write_file_atomically(
      out.path("camera.yaml"),
      camera::format_camera_yaml(sim.spec.camera, camera::YamlFormat::kOpenCv));
  common::write_file_atomically(out.path("target.json"), format_target_model(sim.spec.target));
  common::write_file_atomically(out.path("truth.json"), format_session_truth(sim));
  for (std::size_t i = 0; i < sim.poses.size(); ++i) {
    const SimulatedPose& p = sim.poses[i];
    const SessionPose& sp = session.poses[i];
    std::error_code ec;
    std::filesystem::create_directory(out.path(pose_dir(i)), ec);
    if (ec)
      throw std::runtime_error(out.path(pose_dir(i)) +
                               ": cannot create directory: " + ec.message());
    cloud::write_ply(out.path(sp.laser), p.target_cloud);
    depth::write_png(out.path(sp.image), p.target_image);
    common::write_file_atomically(out.path(*sp.seeds), seeds_text(p.seeds));
    if (sp.board_laser) {
      cloud::write_ply(out.path(*sp.board_laser), p.board_cloud);
      depth::write_png(out.path(*sp.board_image), p.board_image);
    }
  }
  out.commit();
}

}  // namespace chronoscan::calib
