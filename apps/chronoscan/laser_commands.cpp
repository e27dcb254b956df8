// `chronoscan laser ...`: the nodding laser (thesis ch. 3).
#include "laser_commands.hpp"

#include <fmt/core.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/evaluation.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/timing_calibration.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "cli_util.hpp"
#include "laser_tools.hpp"
#include "point_render.hpp"
#include "svg_plot.hpp"

namespace chronoscan::cli {

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

void note(const std::string& s) { std::fprintf(stderr, "chronoscan: %s\n", s.c_str()); }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

cl::LaserCalibration load_calibration(const std::string& path) {
  try {
    return cl::read_calibration(path);
  } catch (const cl::CalibrationError& e) {
    throw Error(e.what());
  } catch (const std::runtime_error& e) {
    throw Error(e.what());
  }
}

// ---- simulate ------------------------------------------------------------------------

struct SimulateArgs {
  std::string scene = "room";
  double seconds = 10;
  double timing_offset_ms = 27;
  std::uint64_t seed = 1;
  std::string out;
  std::string mode = "0.25";
  double range_sigma_mm = 15;
  double laser_jitter_ms = 3;
  double encoder_jitter_ms = 2;
  double encoder_lead_ms = 50;
  double drop_probability = 0.002;
  double gamma_min_deg = NAN, gamma_max_deg = NAN;
  bool nominal_mechanics = false;
  std::string trajectory;
  double speed = 0;
  double mount_height = 0.6;
  bool json_out = false;
};

void run_simulate(const SimulateArgs& a) {
  SimulationSpec spec;
  spec.scene = a.scene;
  spec.seconds = a.seconds;
  spec.timing_offset_s = a.timing_offset_ms * 1e-3;
  spec.seed = a.seed;
  spec.mode = a.mode;
  spec.range_sigma_m = a.range_sigma_mm * 1e-3;
  spec.laser_jitter_s = a.laser_jitter_ms * 1e-3;
  spec.encoder_jitter_s = a.encoder_jitter_ms * 1e-3;
  spec.encoder_lead_s = a.encoder_lead_ms * 1e-3;
  spec.drop_probability = a.drop_probability;
  spec.gamma_min_deg = a.gamma_min_deg;
  spec.gamma_max_deg = a.gamma_max_deg;
  spec.nominal_mechanics = a.nominal_mechanics;
  spec.trajectory = a.trajectory;
  spec.speed_mps = a.speed;
  spec.mount_height_m = a.mount_height;
  const auto t0 = std::chrono::steady_clock::now();
  const cl::SimulationOptions opt = simulation_options(spec);
  const cl::SimulatedCapture cap = cl::simulate_capture(opt);
  const double sim_s = seconds_since(t0);
  write_capture(a.out, cap, opt, spec);
  const json t = truth_json(cap, opt, spec);
  if (a.json_out) {
    json j = t;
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
      a.seconds, opt.scene.name, sim_s, cap.log.scans.size(), cap.truth.dropped_scans,
      cap.log.encoder.size(), cap.points.points.size(), cap.truth.mixed_returns);
  fmt::print(
      "truth: timing offset {:+.3f} ms, pairing offset {} scans, gamma {:.4f} .. {:.4f} deg\n",
      cap.truth.timing_offset_s * 1e3, cap.truth.pairing_offset_scans, cap.truth.gamma_min_deg,
      cap.truth.gamma_max_deg);
  fmt::print("wrote {}/{{raw.cslog, truth.json, truth_points.ply, truth_poses.csv, scene.txt}}\n",
             a.out);
}

// ---- info ----------------------------------------------------------------------------

struct InfoArgs {
  std::string input;
  bool json_out = false;
};

void run_info(const InfoArgs& a) {
  cl::RawLogReadStats st;
  const std::string path = log_path(a.input);
  const cl::RawLog log = load_log(path, &st);
  json j;
  j["file"] = path;
  j["format_version"] = cl::kRawLogVersion;
  j["mirror_hz"] = log.header.mirror_hz;
  j["mode"] = log.header.mode == cl::AngularMode::kOneDegree ? "1deg" : "0.25deg-interleaved";
  j["max_range_m"] = log.header.max_range_m;
  j["mount_xyz_m"] = {log.header.mount_xyz_m[0], log.header.mount_xyz_m[1],
                      log.header.mount_xyz_m[2]};
  j["mount_rpy_deg"] = {log.header.mount_rpy_deg[0], log.header.mount_rpy_deg[1],
                        log.header.mount_rpy_deg[2]};
  j["description"] = log.header.description;
  j["scans"] = log.scans.size();
  j["encoder_samples"] = log.encoder.size();
  j["dropped_scans"] = st.dropped_scans;
  j["truncated_tail_bytes"] = st.truncated_tail_bytes;
  std::size_t returns = 0, no_return = 0;
  for (const auto& s : log.scans)
    for (auto v : s.ranges) (v == cl::kNoReturn ? no_return : returns)++;
  j["returns"] = returns;
  j["no_returns"] = no_return;
  if (log.scans.size() >= 2) {
    j["first_scan_id"] = log.scans.front().scan_id;
    j["last_scan_id"] = log.scans.back().scan_id;
    const cl::StreamAxis ax = cl::scan_axis(log);
    j["laser"] = {{"period_s", ax.period_s},
                  {"jitter_mean_s", ax.jitter_mean_s},
                  {"jitter_max_s", ax.jitter_max_s}};
  }
  if (log.encoder.size() >= 2) {
    const cl::StreamAxis ax = cl::encoder_axis(log);
    j["encoder"] = {{"period_s", ax.period_s},
                    {"jitter_mean_s", ax.jitter_mean_s},
                    {"jitter_max_s", ax.jitter_max_s}};
    double lo = log.encoder.front().voltage, hi = lo;
    for (const auto& e : log.encoder) {
      lo = std::min(lo, e.voltage);
      hi = std::max(hi, e.voltage);
    }
    j["encoder"]["voltage_min"] = lo;
    j["encoder"]["voltage_max"] = hi;
    const cl::TurningPoints tp = cl::find_turning_points(log);
    j["encoder"]["nod_period_s"] = tp.period_samples * ax.period_s;
    j["encoder"]["complete_nods"] = tp.maxima.empty() ? 0 : tp.maxima.size() - 1;
  }
  std::int64_t t_lo = 0, t_hi = 0;
  bool any = false;
  for (const auto& s : log.scans) {
    t_lo = any ? std::min(t_lo, s.host_time_ns) : s.host_time_ns;
    t_hi = any ? std::max(t_hi, s.host_time_ns) : s.host_time_ns;
    any = true;
  }
  for (const auto& e : log.encoder) {
    t_lo = any ? std::min(t_lo, e.host_time_ns) : e.host_time_ns;
    t_hi = any ? std::max(t_hi, e.host_time_ns) : e.host_time_ns;
    any = true;
  }
  j["duration_s"] = any ? 1e-9 * static_cast<double>(t_hi - t_lo) : 0.0;
  if (a.json_out) {
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("{}: raw log version {}, {} s\n", path, cl::kRawLogVersion,
             j["duration_s"].get<double>());
  fmt::print("  scanner: {} Hz, {}, max range {} m\n", log.header.mirror_hz,
             j["mode"].get<std::string>(), log.header.max_range_m);
  fmt::print("  scans: {} ({} lost by scan ID), {} returns, {} without return\n", log.scans.size(),
             st.dropped_scans, returns, no_return);
  fmt::print("  encoder samples: {}\n", log.encoder.size());
  if (j.contains("laser"))
    fmt::print("  laser stream: period {:.6f} ms, jitter mean {:.3f} ms, max {:.3f} ms\n",
               j["laser"]["period_s"].get<double>() * 1e3,
               j["laser"]["jitter_mean_s"].get<double>() * 1e3,
               j["laser"]["jitter_max_s"].get<double>() * 1e3);
  if (j.contains("encoder"))
    fmt::print(
        "  encoder stream: period {:.6f} ms, jitter mean {:.3f} ms, max {:.3f} ms; voltage "
        "{:.4f} .. {:.4f} V; nod period {:.3f} s, {} complete nods\n",
        j["encoder"]["period_s"].get<double>() * 1e3,
        j["encoder"]["jitter_mean_s"].get<double>() * 1e3,
        j["encoder"]["jitter_max_s"].get<double>() * 1e3, j["encoder"]["voltage_min"].get<double>(),
        j["encoder"]["voltage_max"].get<double>(), j["encoder"]["nod_period_s"].get<double>(),
        j["encoder"]["complete_nods"].get<std::size_t>());
  if (st.truncated_tail_bytes)
    fmt::print("  truncated final record: {} bytes ignored (the logger stopped mid-write)\n",
               st.truncated_tail_bytes);
}

// ---- calibrate-timing ----------------------------------------------------------------

struct TimingArgs {
  std::string input;
  std::string json_path;
  std::string calibration_in;
  double max_offset_ms = 60;
  double encoder_latency_ms = 0;
  std::string report;
  std::string svg;
  std::string curve_csv;
  bool quiet = false;
};

void run_calibrate_timing(const TimingArgs& a) {
  const std::string path = log_path(a.input);
  const cl::RawLog log = load_log(path, nullptr);
  cl::LaserCalibration cal;
  if (!a.calibration_in.empty()) cal = load_calibration(a.calibration_in);
  cl::TimingCalibrationOptions o;
  o.max_offset_s = a.max_offset_ms * 1e-3;
  if (cal.mechanics) o.mechanics = *cal.mechanics;
  const auto t0 = std::chrono::steady_clock::now();
  const cl::TimingCalibrationResult r = cl::calibrate_timing(log, o);
  const double secs = seconds_since(t0);
  if (!r.ok) throw Error(path + ": temporal calibration failed: " + r.message);
  cal.timing = cl::timing_calibration(r, a.encoder_latency_ms * 1e-3);
  write_calibration_or_throw(a.json_path, cal);
  json rep = timing_report_json(r);
  rep["seconds"] = secs;
  rep["log"] = path;
  if (!a.report.empty()) common::write_file_atomically(a.report, rep.dump(2) + "\n");
  if (!a.svg.empty()) common::write_file_atomically(a.svg, area_curve_svg(r));
  if (!a.curve_csv.empty()) {
    std::string csv = "kind,pairing_offset_scans,offset_s,signed_area_m2,points\n";
    for (const auto& s : r.curve)
      csv += fmt::format("discrete,{},{:.9f},{:.9g},{}\n", s.pairing_offset_scans, s.offset_s,
                         s.signed_area_m2, s.points);
    for (const auto& s : r.fine_curve)
      csv += fmt::format("continuous,{},{:.9f},{:.9g},{}\n", s.pairing_offset_scans, s.offset_s,
                         s.signed_area_m2, s.points);
    common::write_file_atomically(a.curve_csv, csv);
  }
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

// ---- calibrate-mechanics -------------------------------------------------------------

struct MechanicsArgs {
  std::string input;
  std::string json_path;
  std::string calibration_in;
  std::string wall_region, floor_region, regions_file;
  std::uint64_t seed = 1;
  std::string method = "plane";
  double band_deg = 40;
  std::string report;
  std::string svg;
  bool quiet = false;
};

cl::StripeRegion parse_region(const std::string& text, const char* what) {
  const auto v = parse_number_list(text, what);
  if (v.size() != 4 || !(v[0] < v[1]) || !(v[2] < v[3]))
    throw Error(
        fmt::format("{} needs Y_MIN,Y_MAX,Z_MIN,Z_MAX (metres, min < max), got '{}'", what, text));
  return {v[0], v[1], v[2], v[3]};
}

void run_calibrate_mechanics(const MechanicsArgs& a) {
  const std::string path = log_path(a.input);
  const cl::RawLog log = load_log(path, nullptr);
  cl::LaserCalibration cal;
  if (!a.calibration_in.empty()) cal = load_calibration(a.calibration_in);
  cl::MechanicalCalibrationOptions o;
  if (cal.mechanics) o.start = *cal.mechanics;
  o.seed = a.seed;
  if (a.method == "plane")
    o.method = cl::MechanicsMethod::kPlane;
  else if (a.method == "stripe")
    o.method = cl::MechanicsMethod::kStripe;
  else
    throw Error("--method must be plane or stripe, got '" + a.method + "'");
  o.band_half_width_deg = a.band_deg;
  if (!a.regions_file.empty()) {
    json j;
    try {
      j = json::parse(common::read_file(a.regions_file));
    } catch (const std::exception& e) {
      throw Error(a.regions_file + ": " + e.what());
    }
    for (const char* key : {"wall", "floor"}) {
      if (!j.contains(key)) continue;
      const auto& v = j[key];
      if (!v.is_array() || v.size() != 4 ||
          !std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); }))
        throw Error(
            fmt::format("{}: {}: expected [y_min, y_max, z_min, z_max]", a.regions_file, key));
      const cl::StripeRegion r{v[0].get<double>(), v[1].get<double>(), v[2].get<double>(),
                               v[3].get<double>()};
      if (!(r.y_min < r.y_max && r.z_min < r.z_max))
        throw Error(fmt::format("{}: {}: needs min < max", a.regions_file, key));
      (std::string(key) == "wall" ? o.wall : o.floor) = r;
    }
  }
  if (!a.wall_region.empty()) o.wall = parse_region(a.wall_region, "--wall-region");
  if (!a.floor_region.empty()) o.floor = parse_region(a.floor_region, "--floor-region");
  const auto t0 = std::chrono::steady_clock::now();
  if (cal.timing && (cal.timing->first_scan_id != log.scans.front().scan_id ||
                     (cal.timing->capture_fingerprint != 0 &&
                      cal.timing->capture_fingerprint != cl::capture_fingerprint(log)))) {
    note("the calibration's timing part belongs to another capture: recalibrating timing");
    cal.timing.reset();
  }
  if (!cal.timing) {
    cl::TimingCalibrationOptions to;
    to.mechanics = o.start;
    const cl::TimingCalibrationResult tr = cl::calibrate_timing(log, to);
    if (!tr.ok) throw Error(path + ": temporal calibration failed: " + tr.message);
    cal.timing = cl::timing_calibration(tr);
    const cl::TimingCalibration& t = *cal.timing;
    if (!a.quiet)
      note(fmt::format(
          "no timing calibration given: found pairing offset {} scans (offset {:+.3f} ms)",
          t.pairing_offset_scans, t.offset_s * 1e3));
  }
  const cl::MechanicalCalibrationResult r =
      cl::calibrate_mechanics(log, cal.timing->pairing_offset_scans, o);
  const double secs = seconds_since(t0);
  if (!r.ok) throw Error(path + ": mechanical calibration failed: " + r.message);
  cal.mechanics = r.mechanics;
  write_calibration_or_throw(a.json_path, cal);
  json rep = mechanics_report_json(r);
  rep["seconds"] = secs;
  if (!a.report.empty()) common::write_file_atomically(a.report, rep.dump(2) + "\n");
  if (!a.svg.empty()) common::write_file_atomically(a.svg, mechanics_svg(log, cal, r));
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

// ---- cloud ---------------------------------------------------------------------------

struct CloudArgs {
  std::string input;
  std::string calibration;
  std::string output;
  std::string trajectory;
  double time_shift_ms = 0;
  double encoder_latency_ms = NAN;
  bool linear = false;
  bool no_ids = false;
  std::string png;
  std::string json_path;
  int threads = 0;
};

void run_cloud(const CloudArgs& a) {
  const std::string path = log_path(a.input);
  const cl::RawLog log = load_log(path, nullptr);
  cl::LaserCalibration cal = load_calibration(a.calibration);
  if (std::isfinite(a.encoder_latency_ms) && cal.timing)
    cal.timing->encoder_latency_s = a.encoder_latency_ms * 1e-3;
  std::optional<cl::Trajectory> traj;
  if (!a.trajectory.empty()) {
    try {
      traj = cl::read_trajectory_csv(a.trajectory);
    } catch (const std::exception& e) {
      throw Error(e.what());
    }
  }
  cl::PointOptions o;
  o.time_shift_s = a.time_shift_ms * 1e-3;
  o.cubic = !a.linear;
  o.per_point_ids = !a.no_ids;
  o.threads = a.threads;
  cl::PointSummary sum;
  const auto t0 = std::chrono::steady_clock::now();
  cloud::PointCloud c;
  try {
    c = cl::generate_points(log, cal, o, traj ? &*traj : nullptr, &sum);
  } catch (const std::invalid_argument& e) {
    throw Error(a.calibration + ": " + e.what());
  }
  const double secs = seconds_since(t0);
  if (c.empty()) throw Error(path + ": no points (no scan could be paired with encoder samples)");
  try {
    cloud::write_point_cloud(a.output, c);
  } catch (const std::exception& e) {
    throw Error(e.what());
  }
  if (!a.png.empty()) common::write_file_atomically(a.png, render_points_png(c.points));
  json j = {{"log", path},
            {"output", a.output},
            {"frame", traj ? "world" : "vehicle"},
            {"points", sum.points},
            {"scans_used", sum.scans_used},
            {"scans_unpaired", sum.scans_unpaired},
            {"returns_dropped", sum.returns_dropped},
            {"seconds", secs},
            {"points_per_second", secs > 0 ? static_cast<double>(sum.points) / secs : 0.0}};
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  fmt::print(
      "{} points from {} scans ({} unpaired, {} returns dropped) in {:.3f} s ({:.1f} M/s), "
      "{} frame -> {}\n",
      sum.points, sum.scans_used, sum.scans_unpaired, sum.returns_dropped, secs,
      secs > 0 ? 1e-6 * static_cast<double>(sum.points) / secs : 0.0, traj ? "world" : "vehicle",
      a.output);
}

// ---- evaluate ------------------------------------------------------------------------

struct EvaluateArgs {
  int trials = 100;
  std::uint64_t seed = 1;
  double seconds = 10;
  std::string scene = "street";
  double calibration_seconds = 30;
  std::string calibration_scene = "room";
  double max_offset_ms = 40;
  double jitter_min_ms = 2, jitter_max_ms = 5;
  std::string json_path;
  std::string table_csv;
};

void run_evaluate(const EvaluateArgs& a) {
  if (a.trials < 1) throw Error("--trials must be >= 1");
  EvaluationSpec spec;
  spec.trials = a.trials;
  spec.seed = a.seed;
  spec.seconds = a.seconds;
  spec.scene = a.scene;
  spec.calibration_seconds = a.calibration_seconds;
  spec.calibration_scene = a.calibration_scene;
  spec.max_offset_s = a.max_offset_ms * 1e-3;
  spec.jitter_min_s = a.jitter_min_ms * 1e-3;
  spec.jitter_max_s = a.jitter_max_ms * 1e-3;
  Progress progress("laser evaluate", static_cast<std::size_t>(a.trials));
  const json j = evaluate_calibration(spec, [&](std::size_t done) { progress.update(done); });
  progress.finish();
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  print_evaluation(j);
}

}  // namespace

void add_laser_commands(CLI::App& app) {
  auto* laser = app.add_subcommand(
      "laser", "The nodding 3D laser: raw logs, simulation, calibration, points (thesis ch. 3)");
  laser->require_subcommand(1);
  {
    auto a = std::make_shared<SimulateArgs>();
    auto* c = laser->add_subcommand(
        "simulate", "Simulate a capture: raw log + ground truth (LMS200 on a nodding cradle)");
    c->add_option("--scene", a->scene, "room, street or a scene file (docs/laser-formats.md)");
    c->add_option("--seconds", a->seconds, "length of the capture [s]");
    c->add_option("--timing-offset-ms", a->timing_offset_ms,
                  "laser latency minus encoder latency [ms] (what calibrate-timing recovers)");
    c->add_option("--seed", a->seed, "random seed (noise, jitter, losses, mechanics)");
    c->add_option("--out", a->out, "output directory (replaced atomically)")->required();
    c->add_option("--mode", a->mode, "angular mode: 1 (1 deg) or 0.25 (four interleaved scans)");
    c->add_option("--range-sigma-mm", a->range_sigma_mm, "range noise [mm]");
    c->add_option("--laser-jitter-ms", a->laser_jitter_ms, "mean laser-stream host jitter [ms]");
    c->add_option("--encoder-jitter-ms", a->encoder_jitter_ms, "mean encoder-stream jitter [ms]");
    c->add_option("--encoder-lead-ms", a->encoder_lead_ms,
                  "the encoder stream starts this much before the laser stream [ms]");
    c->add_option("--drop-probability", a->drop_probability, "chance that a scan is lost");
    c->add_option("--gamma-min-deg", a->gamma_min_deg, "true lower nod limit [deg]");
    c->add_option("--gamma-max-deg", a->gamma_max_deg, "true upper nod limit [deg]");
    c->add_flag("--nominal-mechanics", a->nominal_mechanics,
                "true limits = the nominal -26/+44 deg (default: nominal +- up to 1 deg, seeded)");
    c->add_option("--trajectory", a->trajectory, "vehicle trajectory CSV (T_world_vehicle)");
    c->add_option("--speed", a->speed, "drive straight ahead at this speed [m/s]");
    c->add_option("--mount-height", a->mount_height, "nod axis above the vehicle origin [m]");
    c->add_flag("--json", a->json_out, "print the truth and counts as JSON");
    c->footer(
        "Examples:\n"
        "  chronoscan laser simulate --scene room --seconds 10 --timing-offset-ms 27 --seed 1 "
        "--out cap\n"
        "  chronoscan laser simulate --scene street --speed 2 --seconds 8 --out street\n"
        "Writes DIR/raw.cslog (the raw log), DIR/truth.json, DIR/truth_points.ply (noise-free),\n"
        "DIR/truth_poses.csv and DIR/scene.txt.");
    c->callback([a] { run_simulate(*a); });
  }
  {
    auto a = std::make_shared<InfoArgs>();
    auto* c = laser->add_subcommand("info", "Summarise a raw log: streams, losses, nods, jitter");
    c->add_option("input", a->input, "capture directory (DIR/raw.cslog) or log file")->required();
    c->add_flag("--json", a->json_out, "one JSON object");
    c->footer("Example:\n  chronoscan laser info cap --json");
    c->callback([a] { run_info(*a); });
  }
  {
    auto a = std::make_shared<TimingArgs>();
    auto* c = laser->add_subcommand(
        "calibrate-timing", "Temporal calibration: pair scans with encoder samples (sec. 3.3.2)");
    c->add_option("input", a->input, "capture directory or log file (stationary, whole nods)")
        ->required();
    c->add_option("--json", a->json_path, "calibration file to write (docs/laser-formats.md)")
        ->required();
    c->add_option("--calibration", a->calibration_in,
                  "existing calibration to update (its mechanics are kept and used)");
    c->add_option("--max-offset-ms", a->max_offset_ms, "bound on |laser - encoder latency| [ms]");
    c->add_option("--encoder-latency-ms", a->encoder_latency_ms,
                  "the encoder path's latency, if known [ms] (recorded; it places moving clouds "
                  "in time, and cannot be seen in the data)");
    c->add_option("--report", a->report, "also write the area curve and diagnostics (JSON)");
    c->add_option("--svg", a->svg, "also plot the area-vs-offset curve (thesis fig. 3.6)");
    c->add_option("--curve", a->curve_csv, "also write the area curve as CSV");
    c->add_flag("--quiet", a->quiet, "print nothing");
    c->footer("Example:\n  chronoscan laser calibrate-timing cap --json cal.json --svg area.svg");
    c->callback([a] { run_calibrate_timing(*a); });
  }
  {
    auto a = std::make_shared<MechanicsArgs>();
    auto* c = laser->add_subcommand(
        "calibrate-mechanics",
        "Mechanical calibration: the nod limits from a wall and a floor (sec. 3.3.1)");
    c->add_option("input", a->input, "capture directory or log file (stationary, facing a wall)")
        ->required();
    c->add_option("--json", a->json_path, "calibration file to write")->required();
    c->add_option(
        "--calibration", a->calibration_in,
        "existing calibration (its timing part is used; else timing is calibrated first)");
    c->add_option(
        "--wall-region", a->wall_region,
        "wall points: Y_MIN,Y_MAX,Z_MIN,Z_MAX of the mid-beam stripe [m] (default RANSAC)");
    c->add_option("--floor-region", a->floor_region, "floor points, likewise (default RANSAC)");
    c->add_option("--regions", a->regions_file,
                  "JSON file {\"wall\": [y0,y1,z0,z1], \"floor\": [...]} (the GUI step's output)");
    c->add_option("--seed", a->seed, "RANSAC seed");
    c->add_option("--method", a->method,
                  "stripe: the thesis's mid-beam wall line and floor line; plane (default): then "
                  "refined with the wall and floor planes of every beam within --band-deg");
    c->add_option("--band-deg", a->band_deg, "plane method: beams within this of straight ahead");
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
  {
    auto a = std::make_shared<CloudArgs>();
    auto* c =
        laser->add_subcommand("cloud", "3D points from a raw log and a calibration (sec. 3.3.3)");
    c->add_option("input", a->input, "capture directory or log file")->required();
    c->add_option("--calibration", a->calibration, "calibration file (timing + mechanics)")
        ->required();
    c->add_option("-o,--out", a->output, "output cloud (.ply with t, vx vy vz, scan_id, beam)")
        ->required();
    c->add_option("--trajectory", a->trajectory, "T_world_vehicle CSV: points in the world frame");
    c->add_option("--time-shift-ms", a->time_shift_ms,
                  "shift the elevation lookup by this much [ms] (to see a timing error)");
    c->add_option("--encoder-latency-ms", a->encoder_latency_ms,
                  "override the calibration's encoder latency [ms] (trajectory lookups)");
    c->add_flag("--linear", a->linear, "linear elevation interpolation across the sweep");
    c->add_flag("--no-ids", a->no_ids, "leave out the scan_id and beam properties");
    c->add_option("--png", a->png, "also render a picture of the cloud");
    c->add_option("--json", a->json_path, "also write a summary as JSON");
    c->add_option("--threads", a->threads, "worker threads (0 = all cores)");
    c->footer(
        "Example:\n  chronoscan laser cloud cap --calibration cal.json -o cap.ply --png cap.png\n"
        "The PLY carries per-point time t and sensor origin vx vy vz: what 'chronoscan cloud "
        "normals --orient mst+viewpoints' consumes.");
    c->callback([a] { run_cloud(*a); });
  }
  {
    auto a = std::make_shared<EvaluateArgs>();
    auto* c = laser->add_subcommand(
        "evaluate", "Calibration accuracy over many seeded simulated captures, vs the truth");
    c->add_option("--trials", a->trials, "simulated captures");
    c->add_option("--seed", a->seed, "first seed (trial i uses seed + i)");
    c->add_option("--seconds", a->seconds, "length of each survey capture [s]");
    c->add_option("--scene", a->scene, "survey scene: street, room or a scene file");
    c->add_option("--calibration-seconds", a->calibration_seconds,
                  "length of each calibration-room capture [s]");
    c->add_option("--calibration-scene", a->calibration_scene,
                  "scene of the mechanical calibration (a wall ahead on a flat floor)");
    c->add_option("--max-offset-ms", a->max_offset_ms, "true offsets drawn from +- this [ms]");
    c->add_option("--jitter-min-ms", a->jitter_min_ms, "mean host jitter drawn from [min, max]");
    c->add_option("--jitter-max-ms", a->jitter_max_ms, "mean host jitter drawn from [min, max]");
    c->add_option("--json", a->json_path, "write every trial and the summary as JSON");
    c->footer("Example:\n  chronoscan laser evaluate --trials 100 --json laser_eval.json");
    c->callback([a] { run_evaluate(*a); });
  }
}

}  // namespace chronoscan::cli
