// The moving-platform evaluation's reports (issue 16): JSON (every summary and every run)
// and the summary table the CLI prints.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "chronoscan/experiments/correction_evaluation.hpp"

namespace chronoscan::experiments {
namespace {

using Json = nlohmann::ordered_json;

Json quantiles_json(const Quantiles& q) {
  return {{"p50", q.p50}, {"p95", q.p95}, {"mean", q.mean}};
}

Json icp_json(const IcpOptions& o) {
  return {{"max_correspondence_m", o.max_correspondence_m},
          {"voxel_m", o.voxel_m},
          {"normal_radius_m", o.normal_radius_m},
          {"normal_max_nn", o.normal_max_nn},
          {"max_iterations", o.max_iterations},
          {"threads", o.threads}};
}

Json options_json(const CorrectionEvaluationOptions& o) {
  Json j;
  j["runs"] = o.runs;
  j["seconds"] = o.seconds;
  j["seconds_max"] = o.seconds_max;
  j["speed_mps"] = o.speed_mps;
  j["seed"] = o.seed;
  j["scene"] = o.scene;
  j["methods"] = o.methods;
  j["capture"] = {{"mode", o.capture.mode}, {"range_sigma_m", o.capture.range_sigma_m}};
  j["platform"] = {{"odometry_hz", o.platform.odometry_hz},
                   {"slip_fraction_mean", o.platform.slip_fraction_mean},
                   {"tilt_amplitude_deg", o.platform.tilt_amplitude_deg}};
  j["icp_point_to_plane"] = icp_json(o.icp_point_to_plane);
  j["icp_gicp"] = icp_json(o.icp_gicp);
  j["icp_peer"] = o.icp_peer;
  j["max_surface_range_m"] = o.max_surface_range_m;
  j["threads"] = o.threads;
  return j;
}

Json summary_json(const MethodSummary& m) {
  Json j;
  j["runs_ok"] = m.runs_ok;
  j["runs_failed"] = m.runs_failed;
  j["roll_rms_deg"] = quantiles_json(m.roll_rms_deg);
  j["pitch_rms_deg"] = quantiles_json(m.pitch_rms_deg);
  j["yaw_final_abs_deg"] = quantiles_json(m.yaw_final_abs_deg);
  j["surface_rms_m"] = quantiles_json(m.surface_rms_m);
  j["point_rms_m"] = quantiles_json(m.point_rms_m);
  j["seconds"] = quantiles_json(m.seconds);
  j["roll_reduction"] = m.roll_reduction;
  j["pitch_reduction"] = m.pitch_reduction;
  j["yaw_reduction"] = m.yaw_reduction;
  j["runs_with_warnings"] = m.runs_with_warnings;
  return j;
}

Json score_json(const MethodScore& m) {
  Json j;
  j["ok"] = m.ok;
  if (!m.message.empty()) j["message"] = m.message;
  j["roll_rms_deg"] = m.roll_rms_deg;
  j["pitch_rms_deg"] = m.pitch_rms_deg;
  j["yaw_final_abs_deg"] = m.yaw_final_abs_deg;
  j["surface_rms_m"] = m.surface_rms_m;
  j["point_rms_m"] = m.point_rms_m;
  j["seconds"] = m.seconds;
  j["warnings"] = m.warnings;
  return j;
}

Json run_json(const RunScore& r) {
  Json j;
  j["seed"] = r.seed;
  j["seconds"] = r.seconds;
  j["speed_mps"] = r.speed_mps;
  j["points"] = r.points;
  j["subclouds"] = r.subclouds;
  j["truth_surface_rms_m"] = r.truth_surface_rms_m;
  j["truth_point_rms_m"] = r.truth_point_rms_m;
  Json methods = Json::object();
  for (const MethodScore& m : r.methods) methods[m.method] = score_json(m);
  j["methods"] = std::move(methods);
  return j;
}

std::string percent(double reduction) {
  return std::isfinite(reduction) ? fmt::format("{:.0f}%", 100 * reduction) : "-";
}

// The first failure message of a method, for the table's notes.
std::string first_failure(const CorrectionEvaluation& e, const std::string& method) {
  for (const RunScore& r : e.runs)
    for (const MethodScore& m : r.methods)
      if (m.method == method && !m.ok) return m.message;
  return {};
}

}  // namespace

std::string correction_evaluation_json(const CorrectionEvaluation& e) {
  Json j;
  j["options"] = options_json(e.options);
  j["icp_available"] = e.icp_available;
  j["icp_peer"] = e.icp_peer;
  j["seconds"] = e.seconds;
  Json methods = Json::object();
  for (const MethodSummary& m : e.methods) methods[m.method] = summary_json(m);
  j["methods"] = std::move(methods);
  j["truth_surface_rms_m"] = quantiles_json(e.truth_surface_rms_m);
  j["truth_point_rms_m"] = quantiles_json(e.truth_point_rms_m);
  Json runs = Json::array();
  for (const RunScore& r : e.runs) runs.push_back(run_json(r));
  j["runs"] = std::move(runs);
  return j.dump(2) + "\n";
}

std::string correction_evaluation_table(const CorrectionEvaluation& e) {
  const CorrectionEvaluationOptions& o = e.options;
  std::string out = fmt::format(
      "evaluate-correction: {} runs of {} s at {} m/s in \"{}\", seeds {}..{}, {:.1f} s\n", o.runs,
      o.seconds_max > o.seconds ? fmt::format("{:g}-{:g}", o.seconds, o.seconds_max)
                                : fmt::format("{:g}", o.seconds),
      o.speed_mps, o.scene, o.seed, o.seed + o.runs - 1, e.seconds);
  out += fmt::format("{:<20} {:>7}  {:>13}  {:>13}  {:>13}  {:>15}  {:>7}  {:>14}  {:>7}  {}\n",
                     "method", "ok", "roll RMS deg", "pitch RMS deg", "final yaw deg",
                     "surface RMS mm", "point", "reduction", "s/run", "warned");
  out +=
      fmt::format("{:<20} {:>7}  {:>13}  {:>13}  {:>13}  {:>15}  {:>7}  {:>14}\n", "", "",
                  "p50    p95", "p50    p95", "p50    p95", "p50     p95", "p50", "roll/pitch/yaw");
  for (const MethodSummary& m : e.methods) {
    const std::string reductions = percent(m.roll_reduction) + "/" + percent(m.pitch_reduction) +
                                   "/" + percent(m.yaw_reduction);
    out += fmt::format(
        "{:<20} {:>7}  {:>6.2f} {:>6.2f}  {:>6.2f} {:>6.2f}  {:>6.2f} {:>6.2f}  {:>7.1f} {:>7.1f}  "
        "{:>7.1f}  {:>14}  {:>7.3f}  {}\n",
        m.method, fmt::format("{}/{}", m.runs_ok, m.runs_ok + m.runs_failed), m.roll_rms_deg.p50,
        m.roll_rms_deg.p95, m.pitch_rms_deg.p50, m.pitch_rms_deg.p95, m.yaw_final_abs_deg.p50,
        m.yaw_final_abs_deg.p95, 1000 * m.surface_rms_m.p50, 1000 * m.surface_rms_m.p95,
        1000 * m.point_rms_m.p50, reductions, m.seconds.mean, m.runs_with_warnings);
  }
  out += fmt::format("{:<20} {:>7}  {:>13}  {:>13}  {:>13}  {:>7.1f} {:>7.1f}  {:>7.1f}\n",
                     "truth (the floor)", "", "", "", "", 1000 * e.truth_surface_rms_m.p50,
                     1000 * e.truth_surface_rms_m.p95, 1000 * e.truth_point_rms_m.p50);
  for (const MethodSummary& m : e.methods)
    if (m.runs_failed > 0)
      out += fmt::format("{} failed in {} runs, e.g.: {}\n", m.method, m.runs_failed,
                         first_failure(e, m.method));
  return out;
}

}  // namespace chronoscan::experiments
