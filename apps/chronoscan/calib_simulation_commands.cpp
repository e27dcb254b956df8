// `chronoscan calib simulate` and `calib evaluate`: simulated calibration sessions and the
// comparison of the target method (thesis sec. 4.2) with the chessboard plane method. Parse
// into calib::SessionSpec / CalibEvaluationOptions, call, print.
#include <fmt/core.h>

#include <memory>
#include <string>

#include "calib_commands.hpp"
#include "chronoscan/calib/evaluation.hpp"
#include "chronoscan/calib/simulate.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cb = chronoscan::calib;

namespace {

/// The simulation's flags, shared by both commands, bound straight into the spec.
void add_spec_flags(CLI::App* c, cb::SessionSpec& s) {
  c->add_option("--range-sigma", s.range_sigma_m, "laser range noise [m] (LMS200: 0.015)");
  c->add_option("--image-noise", s.image_noise_sigma, "image sensor noise [grey levels]");
  c->add_option("--blur", s.blur_sigma_px, "optical blur, Gaussian sigma [px]");
  c->add_option("--supersample", s.supersample, "render samples per pixel along each axis");
  c->add_option("--laser-seconds", s.laser_seconds, "laser capture per pose [s]");
  c->add_option("--min-distance", s.min_distance_m, "nearest target centre [m]");
  c->add_option("--max-distance", s.max_distance_m, "farthest target centre [m]");
  c->add_option("--max-yaw", s.max_yaw_deg, "target turned up to this from facing the rig [deg]");
  c->add_option("--max-pitch", s.max_pitch_deg, "and tilted up to this [deg]");
  c->add_option("--max-roll", s.max_roll_deg, "and rolled up to this [deg]");
  c->add_option("--max-face-angle", s.max_face_angle_deg,
                "every target face within this of each sensor's line of sight [deg]");
  c->add_option("--guess-rotation", s.guess_rotation_deg,
                "the rough guess: truth turned by up to this [deg]");
  c->add_option("--guess-translation", s.guess_translation_m,
                "the rough guess: truth moved by up to this per axis [m]");
}

struct SimulateArgs {
  cb::SessionSpec spec;
  std::string dir, target_file, camera_file;
};

void run_simulate(SimulateArgs a) {
  if (!a.target_file.empty()) a.spec.target = cb::read_target_model(a.target_file);
  if (!a.camera_file.empty()) a.spec.camera = camera::read_camera_yaml(a.camera_file);
  if (const std::string m = a.spec.validate(); !m.empty()) throw Error(m);
  cb::SimulatedSession s;
  {
    StderrLog log;
    s = cb::simulate_session(a.spec, &log);
  }
  cb::write_session(a.dir, s);
  std::size_t points = 0, board_points = 0;
  for (const cb::SimulatedPose& p : s.poses) {
    points += p.target_cloud.size();
    board_points += p.board_cloud.size();
  }
  const cb::PoseXyzRpy truth = cb::to_xyz_rpy(s.truth.T_camera_laser);
  fmt::print(
      "{}: {} poses (target: {} laser points per capture on average{}), seed {}; truth in "
      "{}/truth.json\n  true T_camera_laser: xyz [{:.4f}, {:.4f}, {:.4f}] m, rpy [{:.3f}, {:.3f}, "
      "{:.3f}] deg\n",
      a.dir, s.poses.size(), points / s.poses.size(),
      a.spec.chessboard ? fmt::format("; chessboard: {}", board_points / s.poses.size()) : "",
      a.spec.seed, a.dir, truth.xyz_m.x(), truth.xyz_m.y(), truth.xyz_m.z(), truth.rpy_deg.x(),
      truth.rpy_deg.y(), truth.rpy_deg.z());
}

void add_simulate_command(CLI::App& calib) {
  auto a = std::make_shared<SimulateArgs>();
  cb::SessionSpec& s = a->spec;
  auto* c = calib.add_subcommand(
      "simulate",
      "Simulate a calibration session: laser captures and images of the target "
      "(and a chessboard) from N poses, the truth in a separate file");
  c->option_defaults()->always_capture_default();
  c->add_option("DIR", a->dir, "session directory to write (replaced atomically)")->required();
  c->add_option("--poses", s.poses, "target poses (and as many chessboard poses)");
  c->add_option("--seed", s.seed, "random seed (rig, poses, noise)");
  add_spec_flags(c, s);
  c->add_flag_callback(
      "--no-chessboard", [&s] { s.chessboard = false; },
      "do not simulate the chessboard poses (the plane method's input)");
  c->add_option("--target", a->target_file, "target model JSON (default: the built-in model)");
  c->add_option("--camera", a->camera_file, "camera intrinsics YAML (default: 640x480, f 525)");
  c->footer(
      "Writes DIR/session.json, camera.yaml, target.json, poseNN/{target,board}.{ply,png},\n"
      "poseNN/seeds.txt, and DIR/truth.json (never read by the calibration).\n"
      "Examples:\n"
      "  chronoscan calib simulate session --poses 18 --seed 1\n"
      "  chronoscan calib simulate quiet --poses 6 --range-sigma 0.005 --image-noise 0");
  c->callback([a] { run_simulate(*a); });
}

struct EvaluateArgs {
  cb::CalibEvaluationOptions options;
  std::string json_path;
};

void run_evaluate(const EvaluateArgs& a) {
  if (const std::string m = a.options.validate(); !m.empty()) throw Error(m);
  cb::CalibEvaluation e;
  {
    StderrLog log;
    e = cb::evaluate_calibration_methods(a.options, &log);
  }
  if (!a.json_path.empty())
    common::write_file_atomically(a.json_path, cb::calib_evaluation_json(e) + "\n");
  fmt::print("{}", cb::calib_evaluation_report(e));
}

void add_evaluate_command(CLI::App& calib) {
  auto a = std::make_shared<EvaluateArgs>();
  cb::CalibEvaluationOptions& o = a->options;
  auto* c =
      calib.add_subcommand("evaluate",
                           "Target method vs chessboard plane method on seeded simulated sessions, "
                           "scored against the truth");
  c->option_defaults()->always_capture_default();
  c->add_option("--sessions", o.sessions, "simulated sessions");
  c->add_option("--poses", o.poses, "poses per session");
  c->add_option("--test-poses", o.test_poses, "the last poses held out as the test set");
  c->add_option("--seed", o.seed, "first seed (session i uses seed + i)");
  c->add_option("--pose-counts", o.pose_counts, "the scaling table: train on the first P poses")
      ->delimiter(',');
  c->add_option("--starts", o.convergence_starts, "far starts for the convergence test");
  c->add_option("--start-rotation", o.start_rotation_deg, "far starts: truth turned up to [deg]");
  c->add_option("--start-translation", o.start_translation_m,
                "far starts: truth moved up to this per axis [m]");
  c->add_option("--threads", o.threads, "threads (0 = all cores)");
  add_spec_flags(c, o.spec);
  c->add_option("--json", a->json_path, "write the summary and every session as JSON");
  c->footer(
      "Examples:\n"
      "  chronoscan calib evaluate --sessions 100 --poses 18 --seed 1 --json calib_eval.json\n"
      "  chronoscan calib evaluate --sessions 10 --poses 10 --pose-counts 6,10 --starts 20");
  c->callback([a] { run_evaluate(*a); });
}

}  // namespace

void add_calib_simulation_commands(CLI::App& calib) {
  add_simulate_command(calib);
  add_evaluate_command(calib);
}

}  // namespace chronoscan::cli
