// Capture directories, log loading and the calibrations' JSON reports (capture.hpp).
#include "chronoscan/laser/capture.hpp"

#include <fmt/core.h>
#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/text.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/stream_timing.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

using nlohmann::json;

namespace {

bool is_directory(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

Scene load_scene(const std::string& name) {
  const auto names = builtin_scene_names();
  if (std::find(names.begin(), names.end(), name) != names.end()) return builtin_scene(name);
  try {
    return read_scene(name);
  } catch (const std::exception& e) {
    throw std::runtime_error(
        fmt::format("--scene {}: not a built-in scene ({}) and not readable: {}", name,
                    fmt::join(names, ", "), e.what()));
  }
}

json curve_json(const std::vector<AreaSample>& c) {
  json a = json::array();
  for (const auto& s : c)
    a.push_back({{"pairing_offset_scans", s.pairing_offset_scans},
                 {"offset_s", s.offset_s},
                 {"signed_area_m2", s.signed_area_m2},
                 {"points", s.points}});
  return a;
}

json axis_json(const StreamAxis& ax) {
  return {{"period_s", ax.period_s},
          {"jitter_mean_s", ax.jitter_mean_s},
          {"jitter_max_s", ax.jitter_max_s}};
}

}  // namespace

std::string CaptureSpec::validate() const {
  if (mode != "1" && mode != "1.0" && mode != "0.25")
    return "mode must be 1 or 0.25, got '" + mode + "'";
  return "";
}

SimulationOptions simulation_options(const CaptureSpec& s) {
  if (const std::string m = s.validate(); !m.empty()) throw std::invalid_argument(m);
  SimulationOptions o;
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
  o.scanner.mode = s.mode == "0.25" ? AngularMode::kQuarterInterleaved : AngularMode::kOneDegree;
  o.scanner.range_sigma_m = s.range_sigma_m;
  o.scanner.drop_probability = s.drop_probability;
  o.timing.timing_offset_s = s.timing_offset_s;
  o.timing.laser_jitter_mean_s = s.laser_jitter_s;
  o.timing.encoder_jitter_mean_s = s.encoder_jitter_s;
  o.timing.encoder_lead_s = s.encoder_lead_s;
  o.T_vehicle_nodder = Isometry3(Eigen::Translation3d(0, 0, s.mount_height_m));
  if (!s.trajectory.empty())
    o.trajectory = read_trajectory_csv(s.trajectory);
  else if (s.speed_mps != 0)
    o.trajectory = straight_line_trajectory(s.speed_mps, -1.0, s.seconds + 1.0);
  if (const std::string m = o.validate(); !m.empty())
    throw std::invalid_argument("simulation: " + m);
  return o;
}

std::string truth_json(const SimulatedCapture& cap, const SimulationOptions& o,
                       const CaptureSpec& s) {
  const SimulationTruth& t = cap.truth;
  const json j = {{"format", "chronoscan-laser-truth"},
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
  return j.dump(2);
}

void write_capture(const std::string& out, const SimulatedCapture& cap, const SimulationOptions& o,
                   const CaptureSpec& s) {
  try {
    common::StagedDirectory dir(out);
    common::write_file_atomically(dir.path("raw.cslog"), encode_raw_log(cap.log));
    common::write_file_atomically(dir.path("truth.json"), truth_json(cap, o, s) + "\n");
    common::write_file_atomically(dir.path("truth_poses.csv"), format_trajectory_csv(cap.poses));
    common::write_file_atomically(dir.path("scene.txt"), format_scene(o.scene));
    cloud::PointCloud c;
    const TruePoints& t = cap.points;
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
  } catch (const std::exception& e) {
    throw std::runtime_error(out + ": " + e.what());
  }
}

std::string log_path(const std::string& input) {
  return is_directory(input) ? input + "/raw.cslog" : input;
}

RawLog load_log(const std::string& path, RawLogReadStats* stats, common::LogSink* sink) {
  RawLogReadStats st;
  RawLog log = read_raw_log(path, &st);
  if (st.truncated_tail_bytes)
    common::note(sink, fmt::format("{}: the final record is cut short ({} bytes ignored; the "
                                   "logger stopped mid-write)",
                                   path, st.truncated_tail_bytes));
  if (log.scans.empty()) throw std::runtime_error(path + ": the log holds no scans");
  if (log.encoder.size() < 2)
    throw std::runtime_error(path + ": the log holds fewer than 2 encoder samples");
  if (stats) *stats = st;
  return log;
}

LogInfo describe_log(const std::string& path, const RawLog& log, const RawLogReadStats& st) {
  json j;
  j["file"] = path;
  j["format_version"] = kRawLogVersion;
  j["mirror_hz"] = log.header.mirror_hz;
  j["mode"] = log.header.mode == AngularMode::kOneDegree ? "1deg" : "0.25deg-interleaved";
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
    for (auto v : s.ranges) (v == kNoReturn ? no_return : returns)++;
  j["returns"] = returns;
  j["no_returns"] = no_return;
  if (log.scans.size() >= 2) {
    j["first_scan_id"] = log.scans.front().scan_id;
    j["last_scan_id"] = log.scans.back().scan_id;
    j["laser"] = axis_json(scan_axis(log));
  }
  if (log.encoder.size() >= 2) {
    const StreamAxis ax = encoder_axis(log);
    j["encoder"] = axis_json(ax);
    double lo = log.encoder.front().voltage, hi = lo;
    for (const auto& e : log.encoder) {
      lo = std::min(lo, e.voltage);
      hi = std::max(hi, e.voltage);
    }
    j["encoder"]["voltage_min"] = lo;
    j["encoder"]["voltage_max"] = hi;
    const TurningPoints tp = find_turning_points(log);
    j["encoder"]["nod_period_s"] = tp.period_samples * ax.period_s;
    j["encoder"]["complete_nods"] = tp.maxima.empty() ? 0 : tp.maxima.size() - 1;
  }
  std::int64_t t_lo = 0, t_hi = 0;
  bool any = false;
  auto span = [&](std::int64_t t) {
    t_lo = any ? std::min(t_lo, t) : t;
    t_hi = any ? std::max(t_hi, t) : t;
    any = true;
  };
  for (const auto& s : log.scans) span(s.host_time_ns);
  for (const auto& e : log.encoder) span(e.host_time_ns);
  j["duration_s"] = any ? 1e-9 * static_cast<double>(t_hi - t_lo) : 0.0;

  LogInfo info;
  info.json = j.dump(2);
  std::string& t = info.text;
  t += fmt::format("{}: raw log version {}, {} s\n", path, kRawLogVersion,
                   j["duration_s"].get<double>());
  t += fmt::format("  scanner: {} Hz, {}, max range {} m\n", log.header.mirror_hz,
                   j["mode"].get<std::string>(), log.header.max_range_m);
  t += fmt::format("  scans: {} ({} lost by scan ID), {} returns, {} without return\n",
                   log.scans.size(), st.dropped_scans, returns, no_return);
  t += fmt::format("  encoder samples: {}\n", log.encoder.size());
  if (j.contains("laser"))
    t += fmt::format("  laser stream: period {:.6f} ms, jitter mean {:.3f} ms, max {:.3f} ms\n",
                     j["laser"]["period_s"].get<double>() * 1e3,
                     j["laser"]["jitter_mean_s"].get<double>() * 1e3,
                     j["laser"]["jitter_max_s"].get<double>() * 1e3);
  if (j.contains("encoder")) {
    const json& e = j["encoder"];
    t += fmt::format(
        "  encoder stream: period {:.6f} ms, jitter mean {:.3f} ms, max {:.3f} ms; voltage "
        "{:.4f} .. {:.4f} V; nod period {:.3f} s, {} complete nods\n",
        e["period_s"].get<double>() * 1e3, e["jitter_mean_s"].get<double>() * 1e3,
        e["jitter_max_s"].get<double>() * 1e3, e["voltage_min"].get<double>(),
        e["voltage_max"].get<double>(), e["nod_period_s"].get<double>(),
        e["complete_nods"].get<std::size_t>());
  }
  if (st.truncated_tail_bytes)
    t += fmt::format("  truncated final record: {} bytes ignored (the logger stopped mid-write)\n",
                     st.truncated_tail_bytes);
  return info;
}

std::string timing_report_json(const TimingCalibrationResult& r, double seconds,
                               const std::string& log) {
  auto axis = [](const StreamAxis& a) {
    return json{{"intercept_s", a.intercept_s},
                {"period_s", a.period_s},
                {"jitter_mean_s", a.jitter_mean_s}};
  };
  const json j = {{"ok", r.ok},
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
                  {"encoder_axis", axis(r.encoder)},
                  {"laser_axis", axis(r.laser)},
                  {"curve", curve_json(r.curve)},
                  {"fine_curve", curve_json(r.fine_curve)},
                  {"consistency_curve_s_m", r.consistency_curve},
                  {"seconds", seconds},
                  {"log", log}};
  return j.dump(2) + "\n";
}

std::string area_curve_csv(const TimingCalibrationResult& r) {
  std::string csv = "kind,pairing_offset_scans,offset_s,signed_area_m2,points\n";
  for (const auto& s : r.curve)
    csv += fmt::format("discrete,{},{:.9f},{:.9g},{}\n", s.pairing_offset_scans, s.offset_s,
                       s.signed_area_m2, s.points);
  for (const auto& s : r.fine_curve)
    csv += fmt::format("continuous,{},{:.9f},{:.9g},{}\n", s.pairing_offset_scans, s.offset_s,
                       s.signed_area_m2, s.points);
  return csv;
}

std::string mechanics_report_json(const MechanicalCalibrationResult& r, double seconds) {
  json cc = json::array();
  for (const auto& [d, c] : r.cost_curve) cc.push_back({d, c});
  const json j = {{"ok", r.ok},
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
                  {"cost_curve_delta_deg_sse_m2", cc},
                  {"seconds", seconds}};
  return j.dump(2) + "\n";
}

StripeRegion parse_stripe_region(const std::string& text, const std::string& what) {
  const auto v = common::parse_number_list(text, what);
  if (v.size() != 4 || !(v[0] < v[1]) || !(v[2] < v[3]))
    throw std::invalid_argument(
        fmt::format("{} needs Y_MIN,Y_MAX,Z_MIN,Z_MAX (metres, min < max), got '{}'", what, text));
  return {v[0], v[1], v[2], v[3]};
}

void read_stripe_regions(const std::string& path, MechanicalCalibrationOptions& o) {
  json j;
  try {
    j = json::parse(common::read_file(path));
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  for (const char* key : {"wall", "floor"}) {
    if (!j.contains(key)) continue;
    const auto& v = j[key];
    if (!v.is_array() || v.size() != 4 ||
        !std::all_of(v.begin(), v.end(), [](const json& x) { return x.is_number(); }))
      throw std::runtime_error(
          fmt::format("{}: {}: expected [y_min, y_max, z_min, z_max]", path, key));
    const StripeRegion r{v[0].get<double>(), v[1].get<double>(), v[2].get<double>(),
                         v[3].get<double>()};
    if (!(r.y_min < r.y_max && r.z_min < r.z_max))
      throw std::runtime_error(fmt::format("{}: {}: needs min < max", path, key));
    (std::string(key) == "wall" ? o.wall : o.floor) = r;
  }
}

}  // namespace chronoscan::laser
