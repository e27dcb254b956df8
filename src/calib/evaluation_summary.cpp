// The summaries of `calib evaluate` (evaluation.hpp), from the typed session results.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "evaluation_internal.hpp"

namespace chronoscan::calib::detail {

namespace {

// One method's runs (one per simulated session) and its far starts.
struct MethodSamples {
  std::vector<double> rotation, translation, session_rms;
  double se = 0, sum_x = 0, sum_y = 0;
  std::size_t test_n = 0, sessions = 0, converged = 0, covered = 0;
  std::array<std::size_t, 6> within{};
  std::size_t starts = 0, successes = 0;

  void add(const MethodRun& m) {
    ++sessions;
    if (!m.converged) return;
    ++converged;
    rotation.push_back(m.rotation_error_deg);
    translation.push_back(m.translation_error_m);
    covered += m.mahalanobis2 <= kChi2Dof6P95;
    for (int a = 0; a < 6; ++a) within[a] += m.within_1sigma[a];
    if (!m.test_errors_px.empty()) session_rms.push_back(m.test_rms_px);
    for (const Vec2& err : m.test_errors_px) {
      if (!err.allFinite()) continue;
      se += err.squaredNorm();
      sum_x += err.x();
      sum_y += err.y();
      ++test_n;
    }
  }

  MethodSummary finish() const {
    MethodSummary s;
    s.rotation_error_deg_p50 = quantile(rotation, 0.5);
    s.rotation_error_deg_p95 = quantile(rotation, 0.95);
    s.translation_error_m_p50 = quantile(translation, 0.5);
    s.translation_error_m_p95 = quantile(translation, 0.95);
    if (test_n > 0) {
      const double n = static_cast<double>(test_n);
      s.test_rms_px = std::sqrt(se / n);
      s.test_mean_px = Vec2(sum_x / n, sum_y / n);
    }
    s.test_rms_px_p95 = quantile(session_rms, 0.95);
    if (converged > 0) {
      const double c = static_cast<double>(converged);
      s.covariance_coverage = static_cast<double>(covered) / c;
      for (int a = 0; a < 6; ++a) s.coverage_1sigma[a] = static_cast<double>(within[a]) / c;
    } else {
      s.coverage_1sigma.fill(NAN);
    }
    if (sessions > 0)
      s.converged_fraction = static_cast<double>(converged) / static_cast<double>(sessions);
    if (starts > 0)
      s.convergence_success = static_cast<double>(successes) / static_cast<double>(starts);
    return s;
  }
};

DetectionSummary detection(const std::vector<SessionResult>& sessions, int poses) {
  DetectionSummary d;
  double se_l = 0, se_i = 0;
  Vec3 sum_l = Vec3::Zero();
  Vec2 sum_i = Vec2::Zero();
  std::size_t nl = 0, ni = 0, target = 0, board = 0, all = 0;
  for (const SessionResult& s : sessions) {
    if (!s.error.empty()) continue;
    all += static_cast<std::size_t>(poses);
    target += static_cast<std::size_t>(s.target_poses_found);
    board += static_cast<std::size_t>(s.board_poses_found);
    for (const Vec3& e : s.laser_corner_errors_m) {
      se_l += e.squaredNorm();
      sum_l += e;
      ++nl;
    }
    for (const Vec2& e : s.image_corner_errors_px) {
      se_i += e.squaredNorm();
      sum_i += e;
      ++ni;
    }
  }
  if (all > 0) {
    d.target_found_fraction = static_cast<double>(target) / static_cast<double>(all);
    d.board_found_fraction = static_cast<double>(board) / static_cast<double>(all);
  }
  if (nl > 0) {
    d.laser_corner_rms_mm = 1e3 * std::sqrt(se_l / static_cast<double>(nl));
    d.laser_corner_mean_mm = 1e3 * sum_l / static_cast<double>(nl);
  }
  if (ni > 0) {
    d.image_corner_rms_px = std::sqrt(se_i / static_cast<double>(ni));
    d.image_corner_mean_px = sum_i / static_cast<double>(ni);
  }
  return d;
}

}  // namespace

double mahalanobis2(const Eigen::Matrix<double, 6, 1>& delta, const Matrix6& covariance) {
  if (!covariance.allFinite()) return NAN;
  const Eigen::LLT<Matrix6> llt(covariance);
  if (llt.info() != Eigen::Success) return NAN;
  return delta.dot(llt.solve(delta));
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

void summarise(CalibEvaluation& ev) {
  const std::size_t counts = ev.options.pose_counts.size();
  std::array<MethodSamples, 2> headline;
  std::vector<std::array<MethodSamples, 2>> by_count(counts);
  ev.failed_sessions = 0;
  for (const SessionResult& s : ev.sessions) {
    if (!s.error.empty()) {
      ++ev.failed_sessions;
      continue;
    }
    headline[0].add(s.target);
    headline[1].add(s.plane);
    for (std::size_t c = 0; c < counts && c < s.by_pose_count.size(); ++c)
      for (int m = 0; m < 2; ++m) by_count[c][m].add(s.by_pose_count[c][m]);
    for (const auto& start : s.starts)
      for (int m = 0; m < 2; ++m) {
        ++headline[m].starts;
        headline[m].successes += start[m];
      }
  }
  for (int m = 0; m < 2; ++m) ev.methods[m] = headline[m].finish();
  ev.pose_count_table.clear();
  for (std::size_t c = 0; c < counts; ++c)
    ev.pose_count_table.push_back(
        {ev.options.pose_counts[c], {by_count[c][0].finish(), by_count[c][1].finish()}});
  ev.detection = detection(ev.sessions, ev.options.poses);
}

}  // namespace chronoscan::calib::detail
