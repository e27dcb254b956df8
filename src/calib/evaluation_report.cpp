// The JSON document and the printed table of `calib evaluate` (evaluation.hpp).
#include <fmt/core.h>

#include <nlohmann/json.hpp>

#include "calib_file_json.hpp"
#include "evaluation_internal.hpp"

namespace chronoscan::calib {

using Json = nlohmann::ordered_json;

namespace {

const char* const kMethodNames[2] = {"target", "plane"};

Json vec(const Vec2& v) { return Json::array({v.x(), v.y()}); }
Json vec(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json method_json(const MethodSummary& s) {
  return {{"rotation_error_deg_p50", s.rotation_error_deg_p50},
          {"rotation_error_deg_p95", s.rotation_error_deg_p95},
          {"translation_error_m_p50", s.translation_error_m_p50},
          {"translation_error_m_p95", s.translation_error_m_p95},
          {"test_rms_px", s.test_rms_px},
          {"test_mean_px", vec(s.test_mean_px)},
          {"covariance_coverage", s.covariance_coverage},
          {"converged_fraction", s.converged_fraction},
          {"test_rms_px_p95", s.test_rms_px_p95},
          {"covariance_coverage_1sigma", s.coverage_1sigma},
          {"convergence_success_fraction", s.convergence_success}};
}

Json run_json(const MethodRun& m) {
  Json j = {{"converged", m.converged}};
  if (!m.converged) {
    j["message"] = m.message;
    return j;
  }
  j["rotation_error_deg"] = m.rotation_error_deg;
  j["translation_error_m"] = m.translation_error_m;
  j["mahalanobis2"] = m.mahalanobis2;
  j["test_rms_px"] = m.test_rms_px;
  j["test_mean_px"] = vec(m.test_mean_px);
  j["T_camera_laser"] = detail::transform_json(m.T_camera_laser);
  return j;
}

Json session_json(const SessionResult& s) {
  Json j = {{"seed", s.seed}};
  if (!s.error.empty()) {
    j["error"] = s.error;
    return j;
  }
  j["target_poses_found"] = s.target_poses_found;
  j["board_poses_found"] = s.board_poses_found;
  j["pose_failures"] = s.pose_failures;
  j["target"] = run_json(s.target);
  j["plane"] = run_json(s.plane);
  Json starts = Json::array();
  for (const auto& st : s.starts) starts.push_back({{"target", st[0]}, {"plane", st[1]}});
  j["far_starts"] = starts;
  j["seconds"] = {
      {"simulate", s.simulate_seconds}, {"observe", s.observe_seconds}, {"solve", s.solve_seconds}};
  return j;
}

Json options_json(const CalibEvaluationOptions& e) {
  const SessionSpec& s = e.spec;
  return {{"sessions", e.sessions},
          {"poses", e.poses},
          {"test_poses", e.test_poses},
          {"seed", e.seed},
          {"pose_counts", e.pose_counts},
          {"convergence_starts", e.convergence_starts},
          {"start_rotation_deg", e.start_rotation_deg},
          {"start_translation_m", e.start_translation_m},
          {"success_rotation_deg", e.success_rotation_deg},
          {"success_translation_m", e.success_translation_m},
          {"range_sigma_m", s.range_sigma_m},
          {"image_noise_sigma", s.image_noise_sigma},
          {"blur_sigma_px", s.blur_sigma_px},
          {"laser_seconds", s.laser_seconds},
          {"distance_m", {s.min_distance_m, s.max_distance_m}},
          {"guess_rotation_deg", s.guess_rotation_deg},
          {"guess_translation_m", s.guess_translation_m}};
}

std::string row(const char* name, const MethodSummary& s) {
  return fmt::format(
      "  {:<7} {:>9.4f} {:>9.4f} {:>9.2f} {:>9.2f} {:>8.3f} {:>7.3f} {:>7.3f} {:>8.1f} % {:>6.1f} %"
      " {:>7.1f} %\n",
      name, s.rotation_error_deg_p50, s.rotation_error_deg_p95, 1e3 * s.translation_error_m_p50,
      1e3 * s.translation_error_m_p95, s.test_rms_px, s.test_mean_px.x(), s.test_mean_px.y(),
      100 * s.covariance_coverage, 100 * s.converged_fraction, 100 * s.convergence_success);
}

}  // namespace

std::string calib_evaluation_json(const CalibEvaluation& ev) {
  Json table = Json::array();
  for (const PoseCountRow& r : ev.pose_count_table) {
    Json j = {{"poses", r.poses}};
    for (int m = 0; m < 2; ++m) j[kMethodNames[m]] = method_json(r.methods[m]);
    table.push_back(j);
  }
  const DetectionSummary& d = ev.detection;
  Json sessions = Json::array();
  for (const SessionResult& s : ev.sessions) sessions.push_back(session_json(s));
  Json doc = {{"options", options_json(ev.options)}};
  for (int m = 0; m < 2; ++m) doc[kMethodNames[m]] = method_json(ev.methods[m]);
  doc["pose_counts"] = table;
  doc["detection"] = {{"target_found_fraction", d.target_found_fraction},
                      {"board_found_fraction", d.board_found_fraction},
                      {"laser_corner_rms_mm", d.laser_corner_rms_mm},
                      {"laser_corner_mean_mm", vec(d.laser_corner_mean_mm)},
                      {"image_corner_rms_px", d.image_corner_rms_px},
                      {"image_corner_mean_px", vec(d.image_corner_mean_px)}};
  doc["failed_sessions"] = ev.failed_sessions;
  doc["seconds"] = ev.seconds;
  doc["sessions"] = sessions;
  return doc.dump(2);
}

std::string calib_evaluation_report(const CalibEvaluation& ev) {
  const CalibEvaluationOptions& e = ev.options;
  const SessionSpec& s = e.spec;
  std::string o = fmt::format(
      "{} sessions of {} poses (train {}, test {}), seed {}; range sigma {:.0f} mm, image noise "
      "{:g} grey levels, blur {:g} px; {} failed to simulate; {:.0f} s\n",
      e.sessions, e.poses, e.poses - e.test_poses, e.test_poses, e.seed, 1e3 * s.range_sigma_m,
      s.image_noise_sigma, s.blur_sigma_px, ev.failed_sessions, ev.seconds);
  const std::string header =
      "  method   rot p50   rot p95  trans p50 p95 (mm)  test RMS  mean x  mean y  cov95 "
      "converged  far starts\n";
  o += "against the truth (rotation deg, translation mm), test set (px):\n" + header;
  for (int m = 0; m < 2; ++m) o += row(kMethodNames[m], ev.methods[m]);
  o += fmt::format("far starts: {} (up to {:g} deg and {:g} m per axis from the truth)\n",
                   e.convergence_starts, e.start_rotation_deg, e.start_translation_m);
  o += "by number of training poses (test set only where it was not trained on):\n";
  for (const PoseCountRow& r : ev.pose_count_table) {
    o += fmt::format(" {} poses\n", r.poses);
    for (int m = 0; m < 2; ++m) o += row(kMethodNames[m], r.methods[m]);
  }
  const DetectionSummary& d = ev.detection;
  o += fmt::format(
      "locators: target found in {:.1f} % of poses, chessboard in {:.1f} %; laser corners RMS "
      "{:.1f} mm (mean {:.1f}, {:.1f}, {:.1f}); image corners RMS {:.3f} px (mean {:.3f}, "
      "{:.3f})\n",
      100 * d.target_found_fraction, 100 * d.board_found_fraction, d.laser_corner_rms_mm,
      d.laser_corner_mean_mm.x(), d.laser_corner_mean_mm.y(), d.laser_corner_mean_mm.z(),
      d.image_corner_rms_px, d.image_corner_mean_px.x(), d.image_corner_mean_px.y());
  return o;
}

}  // namespace chronoscan::calib
