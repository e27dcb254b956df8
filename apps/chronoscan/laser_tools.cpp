#include "laser_tools.hpp"

#include <fmt/core.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/evaluation.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/stripe.hpp"
#include "chronoscan/laser/trajectory.hpp"
#include "cli_util.hpp"
#include "svg_plot.hpp"

namespace chronoscan::cli {

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool is_directory(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

cl::Scene load_scene(const std::string& name) {
  const auto names = cl::builtin_scene_names();
  if (std::find(names.begin(), names.end(), name) != names.end()) return cl::builtin_scene(name);
  try {
    return cl::read_scene(name);
  } catch (const std::exception& e) {
    throw Error(fmt::format("--scene {}: not a built-in scene (room, street) and not readable: {}",
                            name, e.what()));
  }
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

cl::SimulationOptions simulation_options(const SimulationSpec& s) {
  cl::SimulationOptions o;
  o.scene = load_scene(s.scene);
  o.seconds = s.seconds;
  o.seed = s.seed;
  // The seed also draws the parts of the truth the user did not fix: the mechanics (nominal
  // +- 1 degree) and the nod's phase. A separate stream, so the simulator's own draws are
  // unchanged by it.
  std::mt19937_64 rng(s.seed * 0x9E3779B97F4A7C15ULL + 0x5DEECE66DULL);
  std::uniform_real_distribution<double> pm1(-1.0, 1.0), u01(0.0, 1.0);
  const double dmin = pm1(rng), dmax = pm1(rng), phase = u01(rng), speed = pm1(rng);
  o.nodder.gamma_min_deg = std::isfinite(s.gamma_min_deg) ? s.gamma_min_deg
                           : s.nominal_mechanics          ? -26.0
                                                          : -26.0 + dmin;
  o.nodder.gamma_max_deg = std::isfinite(s.gamma_max_deg) ? s.gamma_max_deg
                           : s.nominal_mechanics          ? 44.0
                                                          : 44.0 + dmax;
  o.nodder.phase = std::isfinite(s.nod_phase) ? s.nod_phase : phase;
  o.nodder.period_s = std::isfinite(s.nod_period_s) ? s.nod_period_s : 1.2 * (1 + 0.02 * speed);
  if (s.mode == "1" || s.mode == "1.0")
    o.scanner.mode = cl::AngularMode::kOneDegree;
  else if (s.mode == "0.25")
    o.scanner.mode = cl::AngularMode::kQuarterInterleaved;
  else
    throw Error("--mode must be 1 or 0.25, got '" + s.mode + "'");
  o.scanner.range_sigma_m = s.range_sigma_m;
  o.scanner.drop_probability = s.drop_probability;
  o.timing.timing_offset_s = s.timing_offset_s;
  o.timing.laser_jitter_mean_s = s.laser_jitter_s;
  o.timing.encoder_jitter_mean_s = s.encoder_jitter_s;
  o.timing.encoder_lead_s = s.encoder_lead_s;
  o.T_vehicle_nodder = cl::Isometry3(Eigen::Translation3d(0, 0, s.mount_height_m));
  if (!s.trajectory.empty()) {
    try {
      o.trajectory = cl::read_trajectory_csv(s.trajectory);
    } catch (const std::exception& e) {
      throw Error(e.what());
    }
  } else if (s.speed_mps != 0) {
    o.trajectory = cl::straight_line_trajectory(s.speed_mps, -1.0, s.seconds + 1.0);
  }
  if (const std::string m = o.validate(); !m.empty()) throw Error("simulation: " + m);
  return o;
}

json truth_json(const cl::SimulatedCapture& cap, const cl::SimulationOptions& o,
                const SimulationSpec& s) {
  const cl::SimulationTruth& t = cap.truth;
  return {{"format", "chronoscan-laser-truth"},
          {"version", 1},
          {"timing_offset_s", t.timing_offset_s},
          {"pairing_offset_scans", t.pairing_offset_scans},
          {"first_scan_id", t.first_scan_id},
          {"gamma_min_deg", t.gamma_min_deg},
          {"gamma_max_deg", t.gamma_max_deg},
          {"encoder_v_min", t.encoder_v_min},
          {"encoder_v_max", t.encoder_v_max},
          {"encoder_latency_s", t.encoder_latency_s},
          {"mirror_hz", t.mirror_hz},
          {"range_sigma_m", t.range_sigma_m},
          {"dropped_scans", t.dropped_scans},
          {"mixed_returns", t.mixed_returns},
          {"seed", t.seed},
          {"scene", t.scene},
          {"seconds", o.seconds},
          {"mode", s.mode},
          {"moving", o.trajectory.has_value()},
          {"nodder",
           {{"period_s", o.nodder.period_s},
            {"asymmetry", o.nodder.asymmetry},
            {"phase", o.nodder.phase},
            {"voltage_noise_v", o.nodder.voltage_noise_v},
            {"adc_lsb_v", o.nodder.adc_lsb_v}}},
          {"jitter",
           {{"laser_mean_s", o.timing.laser_jitter_mean_s},
            {"encoder_mean_s", o.timing.encoder_jitter_mean_s},
            {"encoder_lead_s", o.timing.encoder_lead_s}}}};
}

void write_capture(const std::string& out, const cl::SimulatedCapture& cap,
                   const cl::SimulationOptions& o, const SimulationSpec& s) {
  try {
    common::StagedDirectory dir(out);
    common::write_file_atomically(dir.path("raw.cslog"), cl::encode_raw_log(cap.log));
    common::write_file_atomically(dir.path("truth.json"), truth_json(cap, o, s).dump(2) + "\n");
    common::write_file_atomically(dir.path("truth_poses.csv"),
                                  cl::format_trajectory_csv(cap.poses));
    common::write_file_atomically(dir.path("scene.txt"), cl::format_scene(o.scene));
    cloud::PointCloud c;
    const cl::TruePoints& t = cap.points;
    c.points = t.points;
    c.viewpoints = t.origins;
    c.times = t.times_s;
    std::vector<double> sid(t.scan_id.begin(), t.scan_id.end()), beam(t.beam.begin(), t.beam.end()),
        mixed(t.mixed.begin(), t.mixed.end());
    c.extra.push_back({"scan_id", "uint", std::move(sid)});
    c.extra.push_back({"beam", "ushort", std::move(beam)});
    c.extra.push_back({"mixed", "uchar", std::move(mixed)});
    c.extra.push_back({"true_range", "double", t.true_range_m});
    cloud::write_ply(dir.path("truth_points.ply"), c);
    dir.commit();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(out + ": " + e.what());
  }
}

std::string log_path(const std::string& input) {
  return is_directory(input) ? input + "/raw.cslog" : input;
}

cl::RawLog load_log(const std::string& path, cl::RawLogReadStats* stats) {
  cl::RawLogReadStats st;
  cl::RawLog log;
  try {
    log = cl::read_raw_log(path, &st);
  } catch (const cl::RawLogError& e) {
    throw Error(e.what());
  }
  if (st.truncated_tail_bytes)
    std::fprintf(stderr,
                 "chronoscan: %s: the final record is cut short (%zu bytes ignored; the logger "
                 "stopped mid-write)\n",
                 path.c_str(), st.truncated_tail_bytes);
  if (log.scans.empty()) throw Error(path + ": the log holds no scans");
  if (log.encoder.size() < 2) throw Error(path + ": the log holds fewer than 2 encoder samples");
  if (stats) *stats = st;
  return log;
}

void write_calibration_or_throw(const std::string& path, const cl::LaserCalibration& cal) {
  try {
    cl::write_calibration(path, cal);
  } catch (const std::exception& e) {
    throw Error(e.what());
  }
}

json timing_report_json(const cl::TimingCalibrationResult& r) {
  auto curve = [](const std::vector<cl::AreaSample>& c) {
    json a = json::array();
    for (const auto& s : c)
      a.push_back({{"pairing_offset_scans", s.pairing_offset_scans},
                   {"offset_s", s.offset_s},
                   {"signed_area_m2", s.signed_area_m2},
                   {"points", s.points}});
    return a;
  };
  return {{"ok", r.ok},
          {"message", r.message},
          {"pairing_offset_scans", r.pairing_offset_scans},
          {"first_scan_id", r.first_scan_id},
          {"offset_s", r.offset_s},
          {"offset_timestamps_s", r.offset_timestamps_s},
          {"offset_area_root_s", r.offset_area_root_s},
          {"consistency_rms_m", r.consistency_rms_m},
          {"golden_iterations", r.golden_iterations},
          {"best_area_m2", r.best_area_m2},
          {"second_area_m2", r.second_area_m2},
          {"nod_periods", r.nod_periods},
          {"window_encoder_samples", {r.window_first_sample, r.window_last_sample}},
          {"root_iterations", r.root_iterations},
          {"encoder_axis",
           {{"intercept_s", r.encoder.intercept_s},
            {"period_s", r.encoder.period_s},
            {"jitter_mean_s", r.encoder.jitter_mean_s}}},
          {"laser_axis",
           {{"intercept_s", r.laser.intercept_s},
            {"period_s", r.laser.period_s},
            {"jitter_mean_s", r.laser.jitter_mean_s}}},
          {"curve", curve(r.curve)},
          {"fine_curve", curve(r.fine_curve)},
          {"consistency_curve_s_m", r.consistency_curve}};
}

json mechanics_report_json(const cl::MechanicalCalibrationResult& r) {
  json cc = json::array();
  for (const auto& [d, c] : r.cost_curve) cc.push_back({d, c});
  return {{"ok", r.ok},
          {"message", r.message},
          {"gamma_min_deg", r.mechanics.gamma_min_deg},
          {"gamma_max_deg", r.mechanics.gamma_max_deg},
          {"encoder_v_min", r.mechanics.encoder_v_min},
          {"encoder_v_max", r.mechanics.encoder_v_max},
          {"wall_points", r.wall_points},
          {"floor_points", r.floor_points},
          {"wall_rms_m", r.wall_rms_m},
          {"delta_sigma_deg", r.delta_sigma_deg},
          {"floor_tilt_start_deg", r.floor_tilt_start_deg},
          {"levels", r.levels},
          {"cost_curve_delta_deg_sse_m2", cc}};
}

std::string area_curve_svg(const cl::TimingCalibrationResult& r) {
  plot::Figure f;
  f.title = "Temporal calibration: area enclosed by the mid-beam curve (thesis fig. 3.6, eq. 3.2)";
  f.x.label = "trial laser-minus-encoder offset [ms]";
  f.y.label = "|signed area| [m^2]";
  plot::Series d;
  d.label = "discrete pairings";
  d.style = plot::Series::Style::kPoints;
  d.point_radius = 4;
  for (const auto& s : r.curve) {
    d.x.push_back(s.offset_s * 1e3);
    d.y.push_back(std::abs(s.signed_area_m2));
  }
  plot::Series c;
  c.label = "continuous offset (interpolated encoder)";
  for (const auto& s : r.fine_curve) {
    c.x.push_back(s.offset_s * 1e3);
    c.y.push_back(std::abs(s.signed_area_m2));
  }
  f.series.push_back(d);
  if (!c.x.empty()) f.series.push_back(c);
  f.markers.push_back({r.offset_s * 1e3, fmt::format("{:+.3f} ms", r.offset_s * 1e3), "", true});
  return plot::render_svg(f);
}

std::string mechanics_svg(const cl::RawLog& log, const cl::LaserCalibration& cal,
                          const cl::MechanicalCalibrationResult& r) {
  // The stripe under nominal and calibrated mechanics, side by side in one panel each.
  std::vector<plot::Figure> panels;
  const cl::StripeOptions so{90, 0.3, 0.3, 31.9};
  const std::vector<cl::StripeSample> st = cl::extract_stripe(log, so);
  const int p = cal.timing ? cal.timing->pairing_offset_scans : 0;
  std::vector<double> volts(log.encoder.size());
  for (std::size_t i = 0; i < volts.size(); ++i) volts[i] = log.encoder[i].voltage;
  for (int which = 0; which < 2; ++which) {
    cl::NodderMechanics m = which == 0 ? cl::nominal_mechanics() : r.mechanics;
    if (which == 0) {
      m.encoder_v_min = r.mechanics.encoder_v_min;
      m.encoder_v_max = r.mechanics.encoder_v_max;
    }
    plot::Figure f;
    f.title = which == 0 ? "Mid-beam stripe, nominal nod limits (-26 / +44 deg)"
                         : fmt::format("Mid-beam stripe, calibrated ({:.3f} / {:.3f} deg)",
                                       r.mechanics.gamma_min_deg, r.mechanics.gamma_max_deg);
    f.x.label = "y (forward) [m]";
    f.y.label = "z (up, from the nod axis) [m]";
    plot::Series s;
    s.label = "";
    s.style = plot::Series::Style::kPoints;
    s.point_radius = 1;
    for (const auto& x : st) {
      const double k = p + x.scan_number + x.sweep_fraction;
      if (k < 1 || k > static_cast<double>(volts.size()) - 2) continue;
      const double g = m.elevation_deg(cl::interpolate_elevation(volts, k)) * M_PI / 180;
      const double h = x.range_m * std::sin(x.theta_rad);
      s.x.push_back(h * std::cos(g));
      s.y.push_back(h * std::sin(g));
    }
    f.series.push_back(s);
    f.height = 420;
    panels.push_back(f);
  }
  plot::Figure cf;
  cf.title = "Wall straightness against Delta = gamma_max - gamma_min (coarse level)";
  cf.x.label = "Delta [deg]";
  cf.y.label = "wall line residual [m^2]";
  cf.y.log = true;
  plot::Series cs;
  cs.label = "";
  for (const auto& [d, c] : r.cost_curve) {
    cs.x.push_back(d);
    cs.y.push_back(c);
  }
  cf.series.push_back(cs);
  cf.markers.push_back(
      {r.mechanics.gamma_max_deg - r.mechanics.gamma_min_deg, "optimum", "", true});
  cf.height = 320;
  panels.push_back(cf);
  return plot::render_svg(panels);
}

// ---- evaluation ----------------------------------------------------------------------

json evaluate_calibration(const EvaluationSpec& e,
                          const std::function<void(std::size_t)>& progress) {
  json trials = json::array();
  std::vector<double> err_root, err_ts, err_area, err_delta, err_gmin, sig_delta, ratio, unc_ratio,
      sim_s, mech_s, pts_rate, timing10_s, unc_ratio_axis, err_delta_stripe, err_gmin_stripe;
  std::size_t pairing_ok = 0, root_ok = 0, ts_ok = 0, delta_ok = 0, ratio_ok = 0, failures = 0,
              timing_runs = 0;
  std::vector<std::vector<double>> table_rms(e.timing_errors_s.size()),
      table_pred(e.timing_errors_s.size()), table_axis(e.timing_errors_s.size());
  for (int i = 0; i < e.trials; ++i) {
    const std::uint64_t seed = e.seed + static_cast<std::uint64_t>(i);
    std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ULL + 7);
    std::uniform_real_distribution<double> off(-e.max_offset_s, e.max_offset_s),
        jit(e.jitter_min_s, e.jitter_max_s), lead(-0.1, 0.1), pm1(-1, 1);
    // One set of hardware per trial (the true nod limits), two captures: the calibration
    // room (mechanics, a one-time step) and the survey, each with its own start-up offset.
    const double gmin = -26 + pm1(rng), gmax = 44 + pm1(rng);
    auto spec = [&](const std::string& scene, double seconds, std::uint64_t sd) {
      SimulationSpec s;
      s.scene = scene;
      s.seconds = seconds;
      s.seed = sd;
      s.timing_offset_s = off(rng);
      s.laser_jitter_s = jit(rng);
      s.encoder_jitter_s = jit(rng);
      s.encoder_lead_s = lead(rng);
      s.gamma_min_deg = gmin;
      s.gamma_max_deg = gmax;
      return s;
    };
    json t = {{"seed", seed}, {"true_gamma_min_deg", gmin}, {"true_gamma_max_deg", gmax}};
    // Temporal calibration of one capture, checked against its truth.
    auto timing = [&](const cl::SimulatedCapture& cap, const char* name,
                      cl::TimingCalibrationResult& tr) {
      auto t0 = std::chrono::steady_clock::now();
      tr = cl::calibrate_timing(cap.log);
      const double secs = seconds_since(t0);
      json j = {{"true_offset_s", cap.truth.timing_offset_s},
                {"true_pairing", cap.truth.pairing_offset_scans},
                {"seconds", secs}};
      ++timing_runs;
      if (!tr.ok) {
        j["error"] = tr.message;
        t[name] = j;
        return false;
      }
      const bool right = tr.pairing_offset_scans == cap.truth.pairing_offset_scans;
      pairing_ok += right;
      const double er = tr.offset_s - cap.truth.timing_offset_s;
      const double et = tr.offset_timestamps_s - cap.truth.timing_offset_s;
      const double ea = tr.offset_area_root_s - cap.truth.timing_offset_s;
      err_root.push_back(std::abs(er));
      err_ts.push_back(std::abs(et));
      err_area.push_back(std::abs(ea));
      root_ok += std::abs(er) <= 0.0005;
      ts_ok += std::abs(et) <= 0.0005;
      j["pairing"] = tr.pairing_offset_scans;
      j["pairing_correct"] = right;
      j["offset_error_s"] = er;
      j["offset_timestamps_error_s"] = et;
      j["offset_area_root_error_s"] = ea;
      j["area_margin"] = tr.second_area_m2 / std::max(1e-12, tr.best_area_m2);
      t[name] = j;
      return true;
    };

    auto t0 = std::chrono::steady_clock::now();
    const SimulationSpec room_spec = spec(e.calibration_scene, e.calibration_seconds, seed);
    const cl::SimulationOptions room_opt = simulation_options(room_spec);
    const cl::SimulatedCapture room = cl::simulate_capture(room_opt);
    const SimulationSpec survey_spec = spec(e.scene, e.seconds, seed + 1000000007ULL);
    const cl::SimulationOptions opt = simulation_options(survey_spec);
    const cl::SimulatedCapture cap = cl::simulate_capture(opt);
    sim_s.push_back(seconds_since(t0));

    cl::TimingCalibrationResult tr_room, tr;
    const bool room_ok = timing(room, "calibration_capture", tr_room);
    const bool survey_ok = timing(cap, "survey_capture", tr);
    if (survey_ok) timing10_s.push_back(t["survey_capture"]["seconds"].get<double>());
    if (!room_ok || !survey_ok) {
      ++failures;
      trials.push_back(t);
      continue;
    }
    t0 = std::chrono::steady_clock::now();
    const cl::MechanicalCalibrationResult mr =
        cl::calibrate_mechanics(room.log, tr_room.pairing_offset_scans);
    mech_s.push_back(seconds_since(t0));
    if (!mr.ok) {
      ++failures;
      t["error"] = "mechanics: " + mr.message;
      trials.push_back(t);
      continue;
    }
    const double dtrue = gmax - gmin;
    const double dfound = mr.mechanics.gamma_max_deg - mr.mechanics.gamma_min_deg;
    {
      // The thesis's own method on the same capture, for comparison.
      cl::MechanicalCalibrationOptions so;
      so.method = cl::MechanicsMethod::kStripe;
      const cl::MechanicalCalibrationResult sr =
          cl::calibrate_mechanics(room.log, tr_room.pairing_offset_scans, so);
      if (sr.ok) {
        const double ds = sr.mechanics.gamma_max_deg - sr.mechanics.gamma_min_deg - dtrue;
        err_delta_stripe.push_back(std::abs(ds));
        err_gmin_stripe.push_back(std::abs(sr.mechanics.gamma_min_deg - gmin));
        t["stripe_delta_error_deg"] = ds;
        t["stripe_gamma_min_error_deg"] = sr.mechanics.gamma_min_deg - gmin;
      }
    }
    err_delta.push_back(std::abs(dfound - dtrue));
    err_gmin.push_back(std::abs(mr.mechanics.gamma_min_deg - gmin));
    sig_delta.push_back(mr.delta_sigma_deg);
    delta_ok += std::abs(dfound - dtrue) <= 0.05;
    t["gamma_min_deg"] = mr.mechanics.gamma_min_deg;
    t["gamma_max_deg"] = mr.mechanics.gamma_max_deg;
    t["delta_error_deg"] = dfound - dtrue;
    t["delta_sigma_deg"] = mr.delta_sigma_deg;
    t["gamma_min_error_deg"] = mr.mechanics.gamma_min_deg - gmin;

    // The survey's points: its own pairing, the room's mechanics.
    cl::LaserCalibration cal;
    cal.timing = cl::timing_calibration(tr);
    cal.mechanics = mr.mechanics;
    const cl::Trajectory* traj = opt.trajectory ? &*opt.trajectory : nullptr;
    t0 = std::chrono::steady_clock::now();
    cl::PointSummary ps;
    const cloud::PointCloud after = cl::generate_points(cap.log, cal, {}, traj, &ps);
    const double gen = seconds_since(t0);
    pts_rate.push_back(gen > 0 ? static_cast<double>(ps.points) / gen : 0);
    const cl::PointErrorStats ea = cl::point_errors(after, cap);
    ratio.push_back(ea.range_noise_rms_m > 0 ? ea.rms_m / ea.range_noise_rms_m : NAN);
    ratio_ok += ratio.back() <= 1.5;
    t["calibrated_rms_m"] = ea.rms_m;
    t["range_noise_rms_m"] = ea.range_noise_rms_m;
    t["points_5_10m"] = ea.points;

    // Before temporal calibration: each scan paired with the encoder sample that arrived
    // nearest in time (the obvious course, sec. 3.3.2), taken as the most common pairing.
    const int naive = cl::nearest_timestamp_pairing(cap.log);
    cl::LaserCalibration before = cal;
    before.timing->pairing_offset_scans = naive;
    const double tau_err = (naive - cap.truth.pairing_offset_scans) / cap.truth.mirror_hz;
    const cloud::PointCloud bc = cl::generate_points(cap.log, before, {}, traj);
    const cl::PointErrorStats eb = cl::point_errors(bc, cap, {}, tau_err, &opt.nodder);
    t["uncalibrated_pairing"] = naive;
    t["uncalibrated_timing_error_s"] = tau_err;
    t["uncalibrated_rms_m"] = eb.rms_m;
    t["uncalibrated_predicted_rms_m"] = eb.predicted_rms_m;
    t["uncalibrated_predicted_axis_rms_m"] = eb.predicted_axis_rms_m;
    if (tau_err != 0 && eb.predicted_rms_m > 0) {
      unc_ratio.push_back(eb.rms_m / eb.predicted_rms_m);
      unc_ratio_axis.push_back(eb.rms_m / eb.predicted_axis_rms_m);
    }

    json table = json::array();
    for (std::size_t k = 0; k < e.timing_errors_s.size(); ++k) {
      cl::PointOptions po;
      po.time_shift_s = e.timing_errors_s[k];
      const cloud::PointCloud sc = cl::generate_points(cap.log, cal, po, traj);
      const cl::PointErrorStats es =
          cl::point_errors(sc, cap, {}, e.timing_errors_s[k], &opt.nodder);
      table_rms[k].push_back(es.rms_m);
      table_pred[k].push_back(es.predicted_rms_m);
      table_axis[k].push_back(es.predicted_axis_rms_m);
      table.push_back({{"timing_error_s", e.timing_errors_s[k]},
                       {"rms_m", es.rms_m},
                       {"predicted_rms_m", es.predicted_rms_m},
                       {"predicted_axis_rms_m", es.predicted_axis_rms_m}});
    }
    t["timing_error_table"] = table;
    trials.push_back(t);
    if (progress) progress(static_cast<std::size_t>(i + 1));
  }
  auto stats = [](const std::vector<double>& v) {
    return json{{"median", percentile(v, 0.5)},
                {"p95", percentile(v, 0.95)},
                {"max", v.empty() ? NAN : *std::max_element(v.begin(), v.end())}};
  };
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / static_cast<double>(v.size());
  };
  auto rms = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
  };
  const double n = e.trials;
  json table = json::array();
  for (std::size_t k = 0; k < e.timing_errors_s.size(); ++k)
    table.push_back({{"timing_error_s", e.timing_errors_s[k]},
                     {"rms_m", rms(table_rms[k])},
                     {"predicted_rms_m", rms(table_pred[k])},
                     {"predicted_axis_rms_m", rms(table_axis[k])}});
  json summary = {
      {"trials", e.trials},
      {"failures", failures},
      {"scene", e.scene},
      {"seconds", e.seconds},
      {"calibration_scene", e.calibration_scene},
      {"calibration_seconds", e.calibration_seconds},
      {"max_offset_s", e.max_offset_s},
      {"jitter_mean_range_s", {e.jitter_min_s, e.jitter_max_s}},
      {"pairing_correct_fraction", timing_runs ? double(pairing_ok) / double(timing_runs) : NAN},
      {"offset_within_0_5ms_fraction", timing_runs ? double(root_ok) / double(timing_runs) : NAN},
      {"offset_timestamps_within_0_5ms_fraction",
       timing_runs ? double(ts_ok) / double(timing_runs) : NAN},
      {"offset_abs_error_s", stats(err_root)},
      {"offset_timestamps_abs_error_s", stats(err_ts)},
      {"offset_area_root_abs_error_s", stats(err_area)},
      {"timing_calibrations", timing_runs},
      {"delta_within_0_05deg_fraction", delta_ok / n},
      {"delta_abs_error_deg", stats(err_delta)},
      {"delta_sigma_deg", stats(sig_delta)},
      {"stripe_delta_abs_error_deg", stats(err_delta_stripe)},
      {"stripe_gamma_min_abs_error_deg", stats(err_gmin_stripe)},
      {"gamma_min_abs_error_deg", stats(err_gmin)},
      {"rms_ratio_within_1_5_fraction", ratio_ok / n},
      {"rms_ratio_calibrated_to_range_noise", stats(ratio)},
      {"uncalibrated_measured_to_predicted", stats(unc_ratio)},
      {"uncalibrated_measured_to_predicted_axis", stats(unc_ratio_axis)},
      {"timing_error_table_5_10m", table},
      {"mean_seconds",
       {{"simulation", mean(sim_s)},
        {"timing_calibration_survey", mean(timing10_s)},
        {"mechanical_calibration", mean(mech_s)}}},
      {"points_per_second_median", percentile(pts_rate, 0.5)}};
  return {{"summary", summary}, {"trials", trials}};
}

void print_evaluation(const json& j) {
  const json& s = j["summary"];
  auto frac = [&](const char* k) { return 100.0 * s[k].get<double>(); };
  auto ms = [&](const char* k, const char* q) { return s[k][q].get<double>() * 1e3; };
  fmt::print(
      "{} trials, each a {:.0f} s '{}' capture (mechanics) and a {:.0f} s '{}' capture (points); "
      "offsets within +-{:.0f} ms, mean jitter {:.0f}-{:.0f} ms; {} failures\n",
      s["trials"].get<int>(), s["calibration_seconds"].get<double>(),
      s["calibration_scene"].get<std::string>(), s["seconds"].get<double>(),
      s["scene"].get<std::string>(), s["max_offset_s"].get<double>() * 1e3,
      s["jitter_mean_range_s"][0].get<double>() * 1e3,
      s["jitter_mean_range_s"][1].get<double>() * 1e3, s["failures"].get<std::size_t>());
  fmt::print("temporal calibration, {} captures:\n", s["timing_calibrations"].get<std::size_t>());
  fmt::print("  pairing correct                        {:6.1f} %\n",
             frac("pairing_correct_fraction"));
  fmt::print(
      "  continuous offset within 0.5 ms        {:6.1f} %  |error| median {:.3f} ms, p95 {:.3f}, "
      "max {:.3f}\n",
      frac("offset_within_0_5ms_fraction"), ms("offset_abs_error_s", "median"),
      ms("offset_abs_error_s", "p95"), ms("offset_abs_error_s", "max"));
  fmt::print(
      "  time axes alone within 0.5 ms          {:6.1f} %  |error| median {:.3f} ms, p95 {:.3f}, "
      "max {:.3f}\n",
      frac("offset_timestamps_within_0_5ms_fraction"),
      ms("offset_timestamps_abs_error_s", "median"), ms("offset_timestamps_abs_error_s", "p95"),
      ms("offset_timestamps_abs_error_s", "max"));
  fmt::print("  (area root, biased by corner cutting:  |error| median {:.3f} ms, p95 {:.3f})\n",
             ms("offset_area_root_abs_error_s", "median"),
             ms("offset_area_root_abs_error_s", "p95"));
  fmt::print("mechanical calibration:\n");
  fmt::print(
      "  Delta within 0.05 deg                  {:6.1f} %  |error| median {:.4f} deg, p95 "
      "{:.4f}, max {:.4f} (fit's own sigma median {:.4f})\n",
      frac("delta_within_0_05deg_fraction"), s["delta_abs_error_deg"]["median"].get<double>(),
      s["delta_abs_error_deg"]["p95"].get<double>(), s["delta_abs_error_deg"]["max"].get<double>(),
      s["delta_sigma_deg"]["median"].get<double>());
  fmt::print("  |gamma_min error|                                median {:.4f} deg, p95 {:.4f}\n",
             s["gamma_min_abs_error_deg"]["median"].get<double>(),
             s["gamma_min_abs_error_deg"]["p95"].get<double>());
  fmt::print(
      "  (the thesis's stripe method on the same captures: |Delta error| median {:.3f} deg, "
      "p95 {:.3f}; |gamma_min error| median {:.3f})\n",
      s["stripe_delta_abs_error_deg"]["median"].get<double>(),
      s["stripe_delta_abs_error_deg"]["p95"].get<double>(),
      s["stripe_gamma_min_abs_error_deg"]["median"].get<double>());
  fmt::print("points at 5-10 m after calibration:\n");
  fmt::print(
      "  RMS error / range-noise-only RMS <= 1.5 {:6.1f} %  median {:.3f}, p95 {:.3f}, max "
      "{:.3f}\n",
      frac("rms_ratio_within_1_5_fraction"),
      s["rms_ratio_calibrated_to_range_noise"]["median"].get<double>(),
      s["rms_ratio_calibrated_to_range_noise"]["p95"].get<double>(),
      s["rms_ratio_calibrated_to_range_noise"]["max"].get<double>());
  fmt::print(
      "  before (nearest-timestamp pairing): measured / predicted RMS median {:.3f} (thesis's r), "
      "{:.3f} (r sin(theta))\n",
      s["uncalibrated_measured_to_predicted"]["median"].get<double>(),
      s["uncalibrated_measured_to_predicted_axis"]["median"].get<double>());
  fmt::print(
      "  timing error | RMS error 5-10 m | thesis r sin(tau dgamma/dt) | r sin(theta) in place of "
      "r\n");
  for (const auto& r : s["timing_error_table_5_10m"])
    fmt::print("  {:>9.0f} ms | {:>13.1f} mm | {:>24.1f} mm | {:>20.1f} mm\n",
               r["timing_error_s"].get<double>() * 1e3, r["rms_m"].get<double>() * 1e3,
               r["predicted_rms_m"].get<double>() * 1e3,
               r["predicted_axis_rms_m"].get<double>() * 1e3);
  fmt::print(
      "time: simulation {:.3f} s per trial, temporal calibration {:.4f} s per {:.0f} s capture, "
      "mechanical {:.3f} s per {:.0f} s capture; points {:.1f} M/s\n",
      s["mean_seconds"]["simulation"].get<double>(),
      s["mean_seconds"]["timing_calibration_survey"].get<double>(), s["seconds"].get<double>(),
      s["mean_seconds"]["mechanical_calibration"].get<double>(),
      s["calibration_seconds"].get<double>(), s["points_per_second_median"].get<double>() * 1e-6);
}

}  // namespace chronoscan::cli
