// `chronoscan laser correct | evaluate-correction | lines` and `laser simulate --motion
// skid-steer` (thesis sec. 4.1): parse into laser::CorrectionOptions, CorrectionEvaluationOptions,
// LineOptions and PlatformSpec, call, print.
#include "laser_motion_commands.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/correction_evaluation.hpp"
#include "chronoscan/experiments/correction_plots.hpp"
#include "chronoscan/experiments/correction_report.hpp"
#include "chronoscan/laser/moving_capture.hpp"
#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/scan_log_2d.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cl = chronoscan::laser;
namespace ex = chronoscan::experiments;

namespace {

struct CorrectArgs {
  std::string input, calibration, odometry, output, before, json_path, svg, png_prefix, trajectory;
  cl::CorrectionOptions options;
};

using Files = std::vector<std::pair<std::string, std::string>>;  // path, bytes

void add_cloud_file(Files& files, const std::string& path, const cloud::PointCloud& c) {
  files.emplace_back(path, cloud::encode_point_cloud(c, cloud::detect_cloud_format(path, "")));
}

void run_correct(CorrectArgs a) {
  StderrLog log;
  const std::string path = cl::log_path(a.input);
  const cl::RawLog raw = cl::load_log(path, nullptr, &log);
  const cl::LaserCalibration cal = cl::read_calibration(a.calibration);
  const cl::Odometry odometry = cl::read_odometry_csv(a.odometry);
  if (a.options.points.threads == 0) a.options.points.threads = a.options.threads;
  const cl::CorrectionResult r = cl::correct_capture(raw, cal, odometry, a.options, &log);
  // Every output is made before the first is written: on an error, none is.
  Files files;
  add_cloud_file(files, a.output, r.after);
  if (!a.before.empty()) add_cloud_file(files, a.before, r.before);
  if (!a.json_path.empty())
    files.emplace_back(a.json_path, ex::correction_report_json(r, {path, a.calibration, a.odometry,
                                                                   a.output, &a.options}));
  if (!a.svg.empty()) files.emplace_back(a.svg, ex::correction_svg(r));
  if (!a.trajectory.empty())
    files.emplace_back(a.trajectory, cl::format_trajectory_csv(r.corrected));
  if (!a.png_prefix.empty()) {
    const ex::CorrectionViews v = ex::correction_views(r);
    files.emplace_back(a.png_prefix + "_plan_before.png", v.plan_before);
    files.emplace_back(a.png_prefix + "_plan_after.png", v.plan_after);
    files.emplace_back(a.png_prefix + "_oblique_before.png", v.oblique_before);
    files.emplace_back(a.png_prefix + "_oblique_after.png", v.oblique_after);
  }
  for (const auto& f : files)  // a missing directory fails before anything is written
    if (const auto dir = std::filesystem::path(f.first).parent_path();
        !dir.empty() && !std::filesystem::is_directory(dir))
      throw Error(f.first + ": directory " + dir.string() + " does not exist");
  for (const auto& [file, bytes] : files) common::write_file_atomically(file, bytes);
  fmt::print("{}: {}", path, ex::correction_summary(r));
  std::string names;
  for (const auto& f : files) names += (names.empty() ? "" : ", ") + f.first;
  fmt::print("wrote {}\n", names);
}

// A name flag bound to an enum field through the library's name table.
template <typename Enum, typename Parse, typename Name>
CLI::Option* add_enum(CLI::App* c, const std::string& flag, std::vector<Enum*> fields, Parse parse,
                      Name name, const std::string& help) {
  return c
      ->add_option_function<std::string>(
          flag,
          [fields, parse, flag](const std::string& text) {
            const auto v = parse(text);
            if (!v) throw CLI::ValidationError(flag, "unknown name '" + text + "'");
            for (Enum* f : fields) *f = *v;
          },
          help)
      ->default_str(name(*fields.front()));
}

void add_correct_command(CLI::App* laser) {
  auto a = std::make_shared<CorrectArgs>();
  cl::CorrectionOptions& o = a->options;
  auto* c = laser->add_subcommand(
      "correct", "Correct a moving capture for roll, pitch and yaw slip (thesis sec. 4.1)");
  // First: option callbacks run in the order of definition, so later flags override it.
  c->add_flag_callback(
      "--thesis", [&o] { o = cl::thesis_correction_options(); },
      "the thesis's configuration: degree-4 polynomials, yaw by pairs (eq. 4.8), lambda 1");
  c->add_option("input", a->input, "capture directory (DIR/raw.cslog) or log file")->required();
  c->add_option("--calibration", a->calibration, "calibration file (timing + mechanics)")
      ->required();
  c->add_option("--odometry", a->odometry, "odometry CSV t,x,y,yaw[,v,omega] (laser host clock)")
      ->required();
  c->add_option("-o,--out", a->output, "corrected cloud (.ply, .pcd, .xyz), world frame")
      ->required();
  c->add_option("--before", a->before, "also write the cloud by the odometry alone");
  c->add_option("--json", a->json_path, "also write the report (estimates, warnings, timings)");
  c->add_option("--svg", a->svg, "also plot roll, pitch and yaw rate over time (fig. 4.6)");
  c->add_option("--png-prefix", a->png_prefix,
                "also write PREFIX_{plan,oblique}_{before,after}.png (fig. 4.8)");
  c->add_option("--trajectory", a->trajectory, "also write the corrected T_world_vehicle CSV");
  add_enum(c, "--smoothing", std::vector{&o.tilt_smoothing.method, &o.yaw_smoothing.method},
           cl::parse_smoothing_method, cl::smoothing_method_name,
           "spline (P-spline, GCV) or polynomial (degree 4, the thesis) for roll, pitch and yaw");
  add_enum(c, "--yaw-mode", std::vector{&o.yaw.mode}, cl::parse_yaw_mode, cl::yaw_mode_name,
           "tracks (planes chained over sub-clouds) or pairs (the thesis, eq. 4.8)");
  c->add_option("--lambda", o.tilt.lambda,
                "weight of the regulariser w of eq. (4.6) (the thesis: 1)");
  c->add_option("--near-vertical-deg", o.tilt.near_vertical_deg,
                "planes within this of vertical take part [deg]");
  c->add_flag("!--no-tilt", o.correct_tilt, "leave roll and pitch at zero");
  c->add_flag("!--no-yaw", o.correct_yaw, "keep the odometry's heading");
  c->add_option("--threads", o.threads, "worker threads (0 = all cores)");
  c->footer(
      "Example:\n"
      "  chronoscan laser correct cap --calibration cap/truth_calibration.json --odometry "
      "cap/odometry.csv -o corrected.ply --json report.json --svg corrections.svg --png-prefix "
      "views\n"
      "Fails (exit 1, no file written) if the odometry does not cover the capture or the "
      "capture has fewer than two half nods; unobservable roll or pitch is a warning.");
  c->callback([a] { run_correct(*a); });
}

struct EvaluateArgs {
  ex::CorrectionEvaluationOptions options;
  std::string json_path;
};

void run_evaluate_correction(const EvaluateArgs& a) {
  ex::CorrectionEvaluation e;
  {
    StderrLog log;
    e = ex::evaluate_correction(a.options, &log);
  }
  if (!a.json_path.empty())
    common::write_file_atomically(a.json_path, ex::correction_evaluation_json(e));
  fmt::print("{}", ex::correction_evaluation_table(e));
}

void add_evaluate_correction_command(CLI::App* laser) {
  auto a = std::make_shared<EvaluateArgs>();
  ex::CorrectionEvaluationOptions& o = a->options;
  auto* c = laser->add_subcommand(
      "evaluate-correction",
      "Odometry, the vertical-plane correction and ICP on seeded simulated runs, vs the truth");
  c->add_option("--runs", o.runs, "simulated runs");
  c->add_option("--seconds", o.seconds, "length of each run [s]");
  c->add_option("--seconds-max", o.seconds_max,
                "if > --seconds: each run's length drawn from [seconds, seconds-max]");
  c->add_option("--speed", o.speed_mps, "the platform's cruising speed [m/s]");
  c->add_option("--seed", o.seed, "first seed (run i uses seed + i)");
  c->add_option("--scene", o.scene, "town, canyon, street, room or a scene file");
  c->add_option("--methods", o.methods, "comma list of the methods to run")->delimiter(',');
  c->add_option("--icp-peer", o.icp_peer,
                "chronoscan-icp-peers executable ('' = next to chronoscan; not built: ICP is "
                "reported as not run)");
  c->add_option("--max-surface-range", o.max_surface_range_m,
                "crispness over points up to this range [m]");
  c->add_option("--arena-radius", o.platform.arena_radius_m,
                "the platform turns back towards the origin beyond this [m] (canyon: 3)");
  c->add_option("--threads", o.threads, "runs in parallel (0 = all cores)");
  c->add_option("--json", a->json_path, "write the summary and every run as JSON");
  c->footer(
      "Examples:\n"
      "  chronoscan laser evaluate-correction --runs 100 --seconds 10 --seconds-max 30 --speed "
      "0.5 --seed 1 --json correction_eval.json\n"
      "  chronoscan laser evaluate-correction --runs 3 --seconds 8 --methods odometry,planes");
  c->callback([a] { run_evaluate_correction(*a); });
}

struct LinesArgs {
  std::string input, json_path;
  cl::LineOptions options;
};

void run_lines(const LinesArgs& a) {
  const cl::ScanLog2D log = cl::read_scan_log_csv(a.input);
  const cl::LineExtractionStats s = cl::evaluate_line_extraction(log, a.options);
  if (!a.json_path.empty())
    common::write_file_atomically(a.json_path, cl::line_stats_json(s) + "\n");
  fmt::print(
      "{}: {} scans, {} returns: {} lines, {:.2f} per scan (p50 {:.0f}, p95 {:.0f}); {:.1f} % "
      "of returns on lines\n",
      a.input, s.scans, s.points, s.lines, s.lines_per_scan_mean, s.lines_per_scan_p50,
      s.lines_per_scan_p95, 100 * s.inlier_fraction);
  fmt::print(
      "inlier residuals: RMS {:.1f} mm, p50 {:.1f} mm, p95 {:.1f} mm; median line {:.2f} m; "
      "{:.3f} s ({:.0f} us per scan)\n",
      1e3 * s.residual_rms_m, 1e3 * s.residual_p50_m, 1e3 * s.residual_p95_m, s.line_length_p50_m,
      s.seconds, s.microseconds_per_scan);
}

void add_lines_command(CLI::App* laser) {
  auto a = std::make_shared<LinesArgs>();
  cl::LineOptions& o = a->options;
  auto* c = laser->add_subcommand(
      "lines", "Lines in every scan of a 2D scan log by RANSAC (thesis sec. 4.1.1)");
  c->add_option("input", a->input, "2D scan CSV (docs/laser-formats.md, \"2D scan files\")")
      ->required();
  c->add_option("--distance", o.distance_m, "inlier band at range 0 [m]");
  c->add_option("--distance-per-m", o.distance_per_m, "the band's growth per metre of range");
  c->add_option("--min-points", o.min_points, "inliers a line needs");
  c->add_option("--min-length", o.min_length_m, "end-to-end length a line needs [m]");
  c->add_option("--max-gap", o.max_gap_m, "inliers farther apart split a line [m]");
  c->add_option("--iterations", o.iterations, "RANSAC hypotheses per line");
  c->add_option("--seed", o.seed, "RANSAC seed");
  c->add_option("--json", a->json_path, "also write the statistics as JSON");
  c->footer("Example:\n  chronoscan laser lines sick_scans.csv --json lines.json");
  c->callback([a] { run_lines(*a); });
}

}  // namespace

bool run_motion_simulate(const MotionFlags& f, cl::CaptureSpec spec, const std::string& out,
                         bool json_out) {
  if (f.motion == "none") return false;
  if (!spec.trajectory.empty())
    throw Error("--trajectory and --motion skid-steer exclude each other");
  if (f.scene->count() == 0) spec.scene = "town";
  cl::PlatformSpec p = f.platform;
  if (f.speed->count() > 0) p.speed_mps = spec.speed_mps;
  p.seconds = spec.seconds;
  p.seed = spec.seed;
  const auto t0 = std::chrono::steady_clock::now();
  const cl::MovingCapture m = cl::simulate_moving_capture(spec, p);
  const double sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  cl::write_moving_capture(out, m, spec);
  double path_m = 0, roll_deg = 0, pitch_deg = 0, slip = 0;
  const cl::Trajectory& truth = m.platform.truth;
  for (std::size_t i = 0; i < truth.times_s.size(); ++i) {
    const cl::Vec3 rpy = cl::rpy_deg_from_rotation(truth.T_world_vehicle[i].linear());
    roll_deg = std::max(roll_deg, std::abs(rpy.x()));
    pitch_deg = std::max(pitch_deg, std::abs(rpy.y()));
    if (i > 0)
      path_m +=
          (truth.T_world_vehicle[i].translation() - truth.T_world_vehicle[i - 1].translation())
              .norm();
  }
  for (double r : m.platform.yaw_slip_rate_rad_s) slip += r * r;
  slip = std::sqrt(slip / std::max<std::size_t>(1, m.platform.yaw_slip_rate_rad_s.size())) * 180 /
         M_PI;
  if (json_out) {
    nlohmann::json j = nlohmann::json::parse(cl::truth_json(m.capture, m.options, spec));
    j["out"] = out;
    j["motion"] = f.motion;
    j["scans"] = m.capture.log.scans.size();
    j["odometry_samples"] = m.platform.odometry.samples.size();
    j["platform"] = {{"speed_mps", p.speed_mps},
                     {"path_m", path_m},
                     {"max_abs_roll_deg", roll_deg},
                     {"max_abs_pitch_deg", pitch_deg},
                     {"yaw_slip_rate_rms_deg_s", slip}};
    j["seconds_simulation"] = sim_s;
    fmt::print("{}\n", j.dump(2));
    return true;
  }
  fmt::print(
      "simulated {:.1f} s of '{}' on a skid-steer platform at {} m/s in {:.2f} s: {} scans, {} "
      "returns, {} odometry samples\n",
      spec.seconds, m.options.scene.name, p.speed_mps, sim_s, m.capture.log.scans.size(),
      m.capture.points.points.size(), m.platform.odometry.samples.size());
  fmt::print(
      "truth: {:.1f} m driven, |roll| <= {:.2f} deg, |pitch| <= {:.2f} deg, yaw slip {:.2f} "
      "deg/s RMS\n",
      path_m, roll_deg, pitch_deg, slip);
  fmt::print(
      "wrote {}/{{raw.cslog, odometry.csv, truth_trajectory.csv, truth_calibration.json, "
      "truth.json, truth_points.ply, truth_poses.csv, scene.txt}}\n",
      out);
  return true;
}

void add_motion_flags(CLI::App* c, MotionFlags& f) {
  cl::PlatformSpec& p = f.platform;
  f.scene = c->get_option("--scene");
  f.speed = c->get_option("--speed");
  c->add_option("--motion", f.motion,
                "none (--trajectory or --speed's straight line) or skid-steer: a simulated "
                "robot with turns, reversing, yaw slip, roll and pitch, and its odometry")
      ->check(CLI::IsMember({"none", "skid-steer"}));
  c->add_option("--tilt-amplitude-deg", p.tilt_amplitude_deg,
                "skid-steer: roll and pitch oscillation amplitude [deg]");
  c->add_option("--tilt-offset-deg", p.tilt_offset_deg, "skid-steer: static tilt up to [deg]");
  c->add_option("--slip-rate-deg-s", p.slip_rate_sigma_deg_s,
                "skid-steer: standard deviation of the random yaw-slip rate [deg/s]");
  c->add_option("--slip-fraction", p.slip_fraction_mean,
                "skid-steer: mean fraction of the wheels' yaw rate lost to slip");
  c->add_option("--turn-rate-deg-s", p.turn_rate_deg_s, "skid-steer: yaw rate in turns [deg/s]");
  c->add_option("--reverse-probability", p.reverse_probability,
                "skid-steer: chance that a straight run is driven backwards");
  c->add_option("--odometry-hz", p.odometry_hz, "skid-steer: odometry sample rate [Hz]");
  c->add_option("--omega-noise-deg-s", p.omega_noise_deg_s,
                "skid-steer: noise on each odometry yaw-rate sample [deg/s]");
}

void add_laser_motion_commands(CLI::App* laser) {
  add_correct_command(laser);
  add_evaluate_correction_command(laser);
  add_lines_command(laser);
}

}  // namespace chronoscan::cli
