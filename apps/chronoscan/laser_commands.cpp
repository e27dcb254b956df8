// `chronoscan laser ...`: the nodding laser (thesis ch. 3). Parse into the laser library's
// own options (laser::CaptureSpec, TimingCalibrationOptions, ...), call, print.
#include "laser_commands.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/experiments/laser_plots.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/calibration_evaluation.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "chronoscan/plot/point_render.hpp"
#include "cli_util.hpp"
#include "laser_motion_commands.hpp"

namespace chronoscan::cli {

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// A flag in milliseconds bound to a field in seconds (the library's unit).
CLI::Option* add_ms(CLI::App* c, const std::string& name, double& seconds,
                    const std::string& help) {
  return c
      ->add_option_function<double>(
          name, [&seconds](double ms) { seconds = ms * 1e-3; }, help)
      ->default_str(std::isfinite(seconds) ? fmt::format("{}", seconds * 1e3) : "");
}

struct SimulateArgs {
  cl::CaptureSpec spec;
  std::string out;
  bool json_out = false;
  MotionFlags motion;  ///< --motion skid-steer (laser_motion_commands.cpp)
};

void run_simulate(const SimulateArgs& a) {
  if (const std::string m = a.spec.validate(); !m.empty()) throw Error("--" + m);
  if (run_motion_simulate(a.motion, a.spec, a.out, a.json_out)) return;
  const auto t0 = std::chrono::steady_clock::now();
  const cl::SimulationOptions opt = cl::simulation_options(a.spec);
  const cl::SimulatedCapture cap = cl::simulate_capture(opt);
  const double sim_s = seconds_since(t0);
  cl::write_capture(a.out, cap, opt, a.spec);
  if (a.json_out) {
    json j = json::parse(cl::truth_json(cap, opt, a.spec));
    j["out"] = a.out;
    j["scans"] = cap.log.scans.size();
    j["encoder_samples"] = cap.log.encoder.size();
    j["returns"] = cap.points.points.size();
    j["seconds_simulation"] = sim_s;
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print(
      "simulated {:.1f} s of '{}' in {:.2f} s: {} scans ({} lost), {} encoder samples, {} returns "
      "({} mixed)\n",
      a.spec.seconds, opt.scene.name, sim_s, cap.log.scans.size(), cap.truth.dropped_scans,
      cap.log.encoder.size(), cap.points.points.size(), cap.truth.mixed_returns);
  fmt::print(
      "truth: timing offset {:+.3f} ms, pairing offset {} scans, gamma {:.4f} .. {:.4f} deg\n",
      cap.truth.timing_offset_s * 1e3, cap.truth.pairing_offset_scans, cap.truth.gamma_min_deg,
      cap.truth.gamma_max_deg);
  fmt::print("wrote {}/{{raw.cslog, truth.json, truth_points.ply, truth_poses.csv, scene.txt}}\n",
             a.out);
}

void run_info(const std::string& input, bool json_out) {
  StderrLog log;
  cl::RawLogReadStats st;
  const std::string path = cl::log_path(input);
  const cl::LogInfo info = cl::describe_log(path, cl::load_log(path, &st, &log), st);
  fmt::print("{}", json_out ? info.json + "\n" : info.text);
}

struct TimingArgs {
  std::string input, json_path, calibration_in, report, svg, curve_csv;
  cl::TimingCalibrationOptions options;
  double encoder_latency_s = 0;
  bool quiet = false;
};

void run_calibrate_timing(TimingArgs a) {
  StderrLog log;
  const std::string path = cl::log_path(a.input);
  const cl::RawLog raw = cl::load_log(path, nullptr, &log);
  cl::LaserCalibration cal;
  if (!a.calibration_in.empty()) cal = cl::read_calibration(a.calibration_in);
  if (cal.mechanics) a.options.mechanics = *cal.mechanics;
  const auto t0 = std::chrono::steady_clock::now();
  const cl::TimingCalibrationResult r = cl::calibrate_timing(raw, a.options);
  const double secs = seconds_since(t0);
  if (!r.ok) throw Error(path + ": temporal calibration failed: " + r.message);
  cal.timing = cl::timing_calibration(r, a.encoder_latency_s);
  cl::write_calibration(a.json_path, cal);
  if (!a.report.empty())
    common::write_file_atomically(a.report, cl::timing_report_json(r, secs, path));
  if (!a.svg.empty()) common::write_file_atomically(a.svg, experiments::area_curve_svg(r));
  if (!a.curve_csv.empty()) common::write_file_atomically(a.curve_csv, cl::area_curve_csv(r));
  if (a.quiet) return;
  fmt::print("{}: {} complete nods (encoder samples {}..{}), {:.3f} s\n", path, r.nod_periods,
             r.window_first_sample, r.window_last_sample, secs);
  fmt::print("  pairing  offset[ms]   signed area [m^2]  points\n");
  for (const auto& s : r.curve)
    fmt::print("  {:>7}  {:>+10.3f}  {:>+18.6f}  {:>6}{}\n", s.pairing_offset_scans,
               s.offset_s * 1e3, s.signed_area_m2, s.points,
               s.pairing_offset_scans == r.pairing_offset_scans ? "  <- minimum" : "");
  fmt::print(
      "pairing offset {} scans (|area| {:.4g} m^2, runner-up {:.4g} m^2)\n"
      "offset {:+.4f} ms (strokes coincide to {:.1f} mm RMS); {:+.4f} ms from the time axes alone; "
      "{:+.4f} ms at the area's root (biased, see docs/laser.md)\n",
      r.pairing_offset_scans, r.best_area_m2, r.second_area_m2, r.offset_s * 1e3,
      r.consistency_rms_m * 1e3, r.offset_timestamps_s * 1e3, r.offset_area_root_s * 1e3);
  if (!r.message.empty()) note(r.message);
  fmt::print("wrote {}\n", a.json_path);
}

struct MechanicsArgs {
  std::string input, json_path, calibration_in, wall_region, floor_region, regions_file;
  std::string method = "plane";
  cl::MechanicalCalibrationOptions options;
  std::string report, svg;
  bool quiet = false;
};

// The calibration's timing part if it belongs to this capture, else a fresh one.
void ensure_timing(cl::LaserCalibration& cal, const cl::RawLog& raw, const std::string& path,
                   const cl::NodderMechanics& start, bool quiet) {
  if (cal.timing && (cal.timing->first_scan_id != raw.scans.front().scan_id ||
                     (cal.timing->capture_fingerprint != 0 &&
                      cal.timing->capture_fingerprint != cl::capture_fingerprint(raw)))) {
    note("the calibration's timing part belongs to another capture: recalibrating timing");
    cal.timing.reset();
  }
  if (cal.timing) return;
  cl::TimingCalibrationOptions to;
  to.mechanics = start;
  const cl::TimingCalibrationResult tr = cl::calibrate_timing(raw, to);
  if (!tr.ok) throw Error(path + ": temporal calibration failed: " + tr.message);
  cal.timing = cl::timing_calibration(tr);
  if (!quiet)
    note(fmt::format(
        "no timing calibration given: found pairing offset {} scans (offset {:+.3f} ms)",
        cal.timing->pairing_offset_scans, cal.timing->offset_s * 1e3));
}

void run_calibrate_mechanics(MechanicsArgs a) {
  StderrLog log;
  const std::string path = cl::log_path(a.input);
  const cl::RawLog raw = cl::load_log(path, nullptr, &log);
  cl::LaserCalibration cal;
  if (!a.calibration_in.empty()) cal = cl::read_calibration(a.calibration_in);
  cl::MechanicalCalibrationOptions& o = a.options;
  if (cal.mechanics) o.start = *cal.mechanics;
  if (a.method == "plane")
    o.method = cl::MechanicsMethod::kPlane;
  else if (a.method == "stripe")
    o.method = cl::MechanicsMethod::kStripe;
  else
    throw Error("--method must be plane or stripe, got '" + a.method + "'");
  if (!a.regions_file.empty()) cl::read_stripe_regions(a.regions_file, o);
  if (!a.wall_region.empty()) o.wall = cl::parse_stripe_region(a.wall_region, "--wall-region");
  if (!a.floor_region.empty()) o.floor = cl::parse_stripe_region(a.floor_region, "--floor-region");
  const auto t0 = std::chrono::steady_clock::now();
  ensure_timing(cal, raw, path, o.start, a.quiet);
  const cl::MechanicalCalibrationResult r =
      cl::calibrate_mechanics(raw, cal.timing->pairing_offset_scans, o);
  const double secs = seconds_since(t0);
  if (!r.ok) throw Error(path + ": mechanical calibration failed: " + r.message);
  cal.mechanics = r.mechanics;
  cl::write_calibration(a.json_path, cal);
  if (!a.report.empty())
    common::write_file_atomically(a.report, cl::mechanics_report_json(r, secs));
  if (!a.svg.empty()) common::write_file_atomically(a.svg, experiments::mechanics_svg(raw, cal, r));
  if (a.quiet) return;
  fmt::print("{}: wall {} points ({}), floor {} points ({}); {} search levels, {:.3f} s\n", path,
             r.wall_points, o.wall ? "region" : "RANSAC", r.floor_points,
             o.floor ? "region" : "RANSAC", r.levels, secs);
  fmt::print(
      "gamma_min {:.4f} deg, gamma_max {:.4f} deg (Delta {:.4f} deg{}); wall RMS {:.2f} mm; "
      "floor tilt before {:+.3f} deg ({} method)\n",
      r.mechanics.gamma_min_deg, r.mechanics.gamma_max_deg,
      r.mechanics.gamma_max_deg - r.mechanics.gamma_min_deg,
      r.delta_sigma_deg > 0 ? fmt::format(" +- {:.4f}", r.delta_sigma_deg) : "", r.wall_rms_m * 1e3,
      r.floor_tilt_start_deg, a.method);
  fmt::print("wrote {}\n", a.json_path);
}

struct CloudArgs {
  std::string input, calibration, output, trajectory, png, json_path;
  cl::PointOptions options;
  double encoder_latency_s = NAN;
  bool linear = false, no_ids = false;
};

void run_cloud(CloudArgs a) {
  StderrLog log;
  const std::string path = cl::log_path(a.input);
  const cl::RawLog raw = cl::load_log(path, nullptr, &log);
  cl::LaserCalibration cal = cl::read_calibration(a.calibration);
  if (std::isfinite(a.encoder_latency_s) && cal.timing)
    cal.timing->encoder_latency_s = a.encoder_latency_s;
  std::optional<cl::Trajectory> traj;
  if (!a.trajectory.empty()) traj = cl::read_trajectory_csv(a.trajectory);
  a.options.cubic = !a.linear;
  a.options.per_point_ids = !a.no_ids;
  cl::PointSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  cloud::PointCloud c;
  try {
    c = cl::generate_points(raw, cal, a.options, traj ? &*traj : nullptr, &sum);
  } catch (const std::invalid_argument& e) {
    throw Error(a.calibration + ": " + e.what());  // the calibration does not fit the log
  }
  const double secs = seconds_since(t0);
  if (c.empty()) throw Error(path + ": no points (no scan could be paired with encoder samples)");
  cloud::write_point_cloud(a.output, c);
  if (!a.png.empty()) common::write_file_atomically(a.png, plot::render_points_png(c.points));
  const double rate = secs > 0 ? static_cast<double>(sum.points) / secs : 0.0;
  const json j = {{"log", path},
                  {"output", a.output},
                  {"frame", traj ? "world" : "vehicle"},
                  {"points", sum.points},
                  {"scans_used", sum.scans_used},
                  {"scans_unpaired", sum.scans_unpaired},
                  {"returns_dropped", sum.returns_dropped},
                  {"seconds", secs},
                  {"points_per_second", rate}};
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  fmt::print(
      "{} points from {} scans ({} unpaired, {} returns dropped) in {:.3f} s ({:.1f} M/s), "
      "{} frame -> {}\n",
      sum.points, sum.scans_used, sum.scans_unpaired, sum.returns_dropped, secs,
      secs > 0 ? 1e-6 * static_cast<double>(sum.points) / secs : 0.0, traj ? "world" : "vehicle",
      a.output);
}

void run_evaluate(const cl::CalibrationEvaluationOptions& o, const std::string& json_path) {
  cl::CalibrationEvaluation e;
  {
    StderrLog log;
    e = cl::evaluate_calibration(o, &log);
  }
  if (!json_path.empty()) common::write_file_atomically(json_path, cl::evaluation_json(e) + "\n");
  fmt::print("{}", cl::evaluation_report(e));
}

void add_simulate_command(CLI::App* laser) {
  auto a = std::make_shared<SimulateArgs>();
  cl::CaptureSpec& s = a->spec;
  auto* c = laser->add_subcommand(
      "simulate", "Simulate a capture: raw log + ground truth (LMS200 on a nodding cradle)");
  c->add_option("--scene", s.scene, "room, street or a scene file (docs/laser-formats.md)");
  c->add_option("--seconds", s.seconds, "length of the capture [s]");
  add_ms(c, "--timing-offset-ms", s.timing_offset_s,
         "laser latency minus encoder latency [ms] (what calibrate-timing recovers)");
  c->add_option("--seed", s.seed, "random seed (noise, jitter, losses, mechanics)");
  c->add_option("--out", a->out, "output directory (replaced atomically)")->required();
  c->add_option("--mode", s.mode, "angular mode: 1 (1 deg) or 0.25 (four interleaved scans)");
  c->add_option_function<double>(
       "--range-sigma-mm", [&s](double mm) { s.range_sigma_m = mm * 1e-3; }, "range noise [mm]")
      ->default_str(fmt::format("{}", s.range_sigma_m * 1e3));
  add_ms(c, "--laser-jitter-ms", s.laser_jitter_s, "mean laser-stream host jitter [ms]");
  add_ms(c, "--encoder-jitter-ms", s.encoder_jitter_s, "mean encoder-stream jitter [ms]");
  add_ms(c, "--encoder-lead-ms", s.encoder_lead_s,
         "the encoder stream starts this much before the laser stream [ms]");
  c->add_option("--drop-probability", s.drop_probability, "chance that a scan is lost");
  c->add_option("--gamma-min-deg", s.gamma_min_deg, "true lower nod limit [deg]");
  c->add_option("--gamma-max-deg", s.gamma_max_deg, "true upper nod limit [deg]");
  c->add_flag("--nominal-mechanics", s.nominal_mechanics,
              "true limits = the nominal -26/+44 deg (default: nominal +- up to 1 deg, seeded)");
  c->add_option("--trajectory", s.trajectory, "vehicle trajectory CSV (T_world_vehicle)");
  c->add_option("--speed", s.speed_mps,
                "drive straight ahead at this speed [m/s] (skid-steer: the cruising speed)");
  c->add_option("--mount-height", s.mount_height_m, "nod axis above the vehicle origin [m]");
  add_motion_flags(c, a->motion);
  c->add_flag("--json", a->json_out, "print the truth and counts as JSON");
  c->footer(
      "Examples:\n"
      "  chronoscan laser simulate --scene room --seconds 10 --timing-offset-ms 27 --seed 1 "
      "--out cap\n"
      "  chronoscan laser simulate --scene street --speed 2 --seconds 8 --out street\n"
      "  chronoscan laser simulate --motion skid-steer --seconds 20 --speed 0.5 --out run\n"
      "Writes DIR/raw.cslog (the raw log), DIR/truth.json, DIR/truth_points.ply (noise-free),\n"
      "DIR/truth_poses.csv and DIR/scene.txt; with --motion skid-steer (scene town unless\n"
      "--scene) also DIR/odometry.csv (what the robot logs), DIR/truth_trajectory.csv and\n"
      "DIR/truth_calibration.json (docs/laser.md, \"Moving platform\").");
  c->callback([a] { run_simulate(*a); });
}

void add_info_command(CLI::App* laser) {
  auto a = std::make_shared<std::pair<std::string, bool>>("", false);
  auto* c = laser->add_subcommand("info", "Summarise a raw log: streams, losses, nods, jitter");
  c->add_option("input", a->first, "capture directory (DIR/raw.cslog) or log file")->required();
  c->add_flag("--json", a->second, "one JSON object");
  c->footer("Example:\n  chronoscan laser info cap --json");
  c->callback([a] { run_info(a->first, a->second); });
}

void add_calibrate_timing_command(CLI::App* laser) {
  auto a = std::make_shared<TimingArgs>();
  auto* c = laser->add_subcommand(
      "calibrate-timing", "Temporal calibration: pair scans with encoder samples (sec. 3.3.2)");
  c->add_option("input", a->input, "capture directory or log file (stationary, whole nods)")
      ->required();
  c->add_option("--json", a->json_path, "calibration file to write (docs/laser-formats.md)")
      ->required();
  c->add_option("--calibration", a->calibration_in,
                "existing calibration to update (its mechanics are kept and used)");
  add_ms(c, "--max-offset-ms", a->options.max_offset_s, "bound on |laser - encoder latency| [ms]");
  add_ms(c, "--encoder-latency-ms", a->encoder_latency_s,
         "the encoder path's latency, if known [ms] (recorded; it places moving clouds "
         "in time, and cannot be seen in the data)");
  c->add_option("--report", a->report, "also write the area curve and diagnostics (JSON)");
  c->add_option("--svg", a->svg, "also plot the area-vs-offset curve (thesis fig. 3.6)");
  c->add_option("--curve", a->curve_csv, "also write the area curve as CSV");
  c->add_flag("--quiet", a->quiet, "print nothing");
  c->footer("Example:\n  chronoscan laser calibrate-timing cap --json cal.json --svg area.svg");
  c->callback([a] { run_calibrate_timing(*a); });
}

void add_calibrate_mechanics_command(CLI::App* laser) {
  auto a = std::make_shared<MechanicsArgs>();
  auto* c = laser->add_subcommand(
      "calibrate-mechanics",
      "Mechanical calibration: the nod limits from a wall and a floor (sec. 3.3.1)");
  c->add_option("input", a->input, "capture directory or log file (stationary, facing a wall)")
      ->required();
  c->add_option("--json", a->json_path, "calibration file to write")->required();
  c->add_option("--calibration", a->calibration_in,
                "existing calibration (its timing part is used; else timing is calibrated first)");
  c->add_option("--wall-region", a->wall_region,
                "wall points: Y_MIN,Y_MAX,Z_MIN,Z_MAX of the mid-beam stripe [m] (default RANSAC)");
  c->add_option("--floor-region", a->floor_region, "floor points, likewise (default RANSAC)");
  c->add_option("--regions", a->regions_file,
                "JSON file {\"wall\": [y0,y1,z0,z1], \"floor\": [...]} (the GUI step's output)");
  c->add_option("--seed", a->options.seed, "RANSAC seed");
  c->add_option("--method", a->method,
                "stripe: the thesis's mid-beam wall line and floor line; plane (default): then "
                "refined with the wall and floor planes of every beam within --band-deg");
  c->add_option("--band-deg", a->options.band_half_width_deg,
                "plane method: beams within this of straight ahead");
  c->add_option("--report", a->report, "also write diagnostics and the cost curve (JSON)");
  c->add_option("--svg", a->svg, "also plot the stripe before/after and the cost curve");
  c->add_flag("--quiet", a->quiet, "print nothing");
  c->footer(
      "Examples:\n"
      "  chronoscan laser calibrate-mechanics cap --calibration cal.json --json cal.json\n"
      "  chronoscan laser calibrate-mechanics cap --json cal.json --wall-region 5,9,-1,2.5 "
      "--floor-region 0.5,6,-1,-0.3");
  c->callback([a] { run_calibrate_mechanics(*a); });
}

void add_cloud_command(CLI::App* laser) {
  auto a = std::make_shared<CloudArgs>();
  auto* c =
      laser->add_subcommand("cloud", "3D points from a raw log and a calibration (sec. 3.3.3)");
  c->add_option("input", a->input, "capture directory or log file")->required();
  c->add_option("--calibration", a->calibration, "calibration file (timing + mechanics)")
      ->required();
  c->add_option("-o,--out", a->output, "output cloud (.ply with t, vx vy vz, scan_id, beam)")
      ->required();
  c->add_option("--trajectory", a->trajectory, "T_world_vehicle CSV: points in the world frame");
  add_ms(c, "--time-shift-ms", a->options.time_shift_s,
         "shift the elevation lookup by this much [ms] (to see a timing error)");
  add_ms(c, "--encoder-latency-ms", a->encoder_latency_s,
         "override the calibration's encoder latency [ms] (trajectory lookups)");
  c->add_flag("--linear", a->linear, "linear elevation interpolation across the sweep");
  c->add_flag("--no-ids", a->no_ids, "leave out the scan_id and beam properties");
  c->add_option("--png", a->png, "also render a picture of the cloud");
  c->add_option("--json", a->json_path, "also write a summary as JSON");
  c->add_option("--threads", a->options.threads, "worker threads (0 = all cores)");
  c->footer(
      "Example:\n  chronoscan laser cloud cap --calibration cal.json -o cap.ply --png cap.png\n"
      "The PLY carries per-point time t and sensor origin vx vy vz: what 'chronoscan cloud "
      "normals --orient mst+viewpoints' consumes.");
  c->callback([a] { run_cloud(*a); });
}

void add_evaluate_command(CLI::App* laser) {
  auto o = std::make_shared<cl::CalibrationEvaluationOptions>();
  auto json_path = std::make_shared<std::string>();
  auto* c = laser->add_subcommand(
      "evaluate", "Calibration accuracy over many seeded simulated captures, vs the truth");
  c->add_option("--trials", o->trials, "simulated captures");
  c->add_option("--seed", o->seed, "first seed (trial i uses seed + i)");
  c->add_option("--seconds", o->seconds, "length of each survey capture [s]");
  c->add_option("--scene", o->scene, "survey scene: street, room or a scene file");
  c->add_option("--calibration-seconds", o->calibration_seconds,
                "length of each calibration-room capture [s]");
  c->add_option("--calibration-scene", o->calibration_scene,
                "scene of the mechanical calibration (a wall ahead on a flat floor)");
  add_ms(c, "--max-offset-ms", o->max_offset_s, "true offsets drawn from +- this [ms]");
  add_ms(c, "--jitter-min-ms", o->jitter_min_s, "mean host jitter drawn from [min, max]");
  add_ms(c, "--jitter-max-ms", o->jitter_max_s, "mean host jitter drawn from [min, max]");
  c->add_option("--json", *json_path, "write every trial and the summary as JSON");
  c->footer("Example:\n  chronoscan laser evaluate --trials 100 --json laser_eval.json");
  c->callback([o, json_path] { run_evaluate(*o, *json_path); });
}

}  // namespace

void add_laser_commands(CLI::App& app) {
  auto* laser = app.add_subcommand(
      "laser", "The nodding 3D laser: raw logs, simulation, calibration, points (thesis ch. 3)");
  laser->require_subcommand(1);
  laser->option_defaults()->always_capture_default();
  add_simulate_command(laser);
  add_info_command(laser);
  add_calibrate_timing_command(laser);
  add_calibrate_mechanics_command(laser);
  add_cloud_command(laser);
  add_evaluate_command(laser);
  add_laser_motion_commands(laser);
}

}  // namespace chronoscan::cli
