// `calib evaluate` on two tiny sessions: both methods run and are scored, every JSON field
// the issue lists is there, the summaries agree with the sessions they summarise, and bad
// options are refused naming the field.
#include <gtest/gtest.h>

#include <iostream>
#include <nlohmann/json.hpp>

#include "chronoscan/calib/evaluation.hpp"

namespace chronoscan::calib {
namespace {

CalibEvaluationOptions tiny() {
  CalibEvaluationOptions o;
  o.sessions = 2;
  o.poses = 6;
  o.test_poses = 2;
  o.seed = 3;
  o.pose_counts = {4, 6};
  o.convergence_starts = 4;
  o.spec.supersample = 1;  // fast (the full run is `calib evaluate`)
  o.spec.laser_seconds = 10;
  return o;
}

const CalibEvaluation& tiny_evaluation() {
  static const CalibEvaluation e = evaluate_calibration_methods(tiny());
  return e;
}

TEST(CalibEvaluationOptions, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_EQ(CalibEvaluationOptions{}.validate(), "");
  struct Case {
    const char* field;
    void (*mutate)(CalibEvaluationOptions&);
  };
  const Case cases[] = {
      {"sessions", [](CalibEvaluationOptions& o) { o.sessions = 0; }},
      {"poses", [](CalibEvaluationOptions& o) { o.poses = 2; }},
      {"test_poses", [](CalibEvaluationOptions& o) { o.test_poses = 16; }},
      {"pose_counts",
       [](CalibEvaluationOptions& o) {
         o.pose_counts = {6, 19};
       }},
      {"convergence_starts", [](CalibEvaluationOptions& o) { o.convergence_starts = -1; }},
      {"start_rotation_deg", [](CalibEvaluationOptions& o) { o.start_rotation_deg = -1; }},
      {"spec", [](CalibEvaluationOptions& o) { o.spec.range_sigma_m = -1; }},
      {"locator", [](CalibEvaluationOptions& o) { o.locator.laser.gate_deg = -1; }},
  };
  for (const Case& c : cases) {
    CalibEvaluationOptions o;
    c.mutate(o);
    const std::string m = o.validate();
    EXPECT_NE(m.find(c.field), std::string::npos) << c.field << ": " << m;
    EXPECT_THROW(evaluate_calibration_methods(o), std::invalid_argument) << c.field;
  }
}

// One evaluation per test process (each test runs in its own): both checks in one test.
void check_sessions_and_methods() {
  const CalibEvaluation& e = tiny_evaluation();
  SCOPED_TRACE("seed 3, 2 sessions of 6 poses");
  ASSERT_EQ(e.sessions.size(), 2u);
  EXPECT_EQ(e.failed_sessions, 0u);
  std::size_t starts = 0;
  for (const SessionResult& s : e.sessions) {
    EXPECT_TRUE(s.error.empty()) << s.error;
    for (const std::string& f : s.pose_failures)
      std::cout << "session " << s.seed << ": " << f << "\n";
    EXPECT_EQ(s.board_poses_found, 6);
    EXPECT_TRUE(s.plane.converged) << s.plane.message;
    EXPECT_EQ(s.by_pose_count.size(), 2u);
    EXPECT_EQ(s.laser_corner_errors_m.size(), 8u * static_cast<std::size_t>(s.target_poses_found));
    EXPECT_EQ(s.pose_failures.empty(), s.target_poses_found == 6);
    if (!s.target.converged) {
      EXPECT_FALSE(s.target.message.empty());
    }
    // Both methods are scored on the target's test corners (the last 2 poses' found ones).
    EXPECT_EQ(s.target.test_errors_px.size(), s.plane.test_errors_px.size());
    // Trained on all 6 poses, the test set was trained on: not reported.
    EXPECT_TRUE(std::isnan(s.by_pose_count[1][1].test_rms_px));
    starts += s.starts.size();
    std::cout << "session " << s.seed << ": target found in " << s.target_poses_found
              << " poses: " << s.target.rotation_error_deg << " deg "
              << 1e3 * s.target.translation_error_m << " mm, test RMS " << s.target.test_rms_px
              << " px; plane " << s.plane.rotation_error_deg << " deg "
              << 1e3 * s.plane.translation_error_m << " mm, test RMS " << s.plane.test_rms_px
              << " px\n";
    if (s.target.converged) {
      EXPECT_LT(s.target.rotation_error_deg, 1.0);
      EXPECT_LT(s.target.translation_error_m, 0.05);
    }
    EXPECT_LT(s.plane.rotation_error_deg, 1.0);
  }
  EXPECT_EQ(starts, 4u);
  EXPECT_DOUBLE_EQ(e.methods[1].converged_fraction, 1.0);
  const double p50 =
      0.5 * (e.sessions[0].plane.rotation_error_deg + e.sessions[1].plane.rotation_error_deg);
  EXPECT_NEAR(e.methods[1].rotation_error_deg_p50, p50, 1e-12);
  std::cout << calib_evaluation_report(e);
}

void check_json_fields() {
  const nlohmann::json j = nlohmann::json::parse(calib_evaluation_json(tiny_evaluation()));
  for (const char* method : {"target", "plane"}) {
    ASSERT_TRUE(j.contains(method)) << method;
    for (const char* f :
         {"rotation_error_deg_p50", "rotation_error_deg_p95", "translation_error_m_p50",
          "translation_error_m_p95", "test_rms_px", "covariance_coverage", "converged_fraction"}) {
      ASSERT_TRUE(j[method].contains(f)) << method << "." << f;
      // NaN (null) only where a method never converged or has no test corners.
      EXPECT_TRUE(j[method][f].is_number() || j[method][f].is_null()) << method << "." << f;
    }
    ASSERT_TRUE(j[method]["test_mean_px"].is_array());
    EXPECT_EQ(j[method]["test_mean_px"].size(), 2u);
  }
  ASSERT_EQ(j["pose_counts"].size(), 2u);
  EXPECT_EQ(j["pose_counts"][0]["poses"], 4);
  EXPECT_TRUE(j["pose_counts"][0]["plane"]["rotation_error_deg_p95"].is_number());
  EXPECT_TRUE(j["plane"]["rotation_error_deg_p95"].is_number());
  EXPECT_TRUE(j["plane"]["converged_fraction"].is_number());
  EXPECT_TRUE(j["detection"]["image_corner_rms_px"].is_number());
  EXPECT_EQ(j["sessions"].size(), 2u);
  EXPECT_EQ(j["options"]["sessions"], 2);
}

TEST(CalibEvaluation, TwoTinySessionsRunBothMethodsAndTheJsonHasEveryField) {
  check_sessions_and_methods();
  check_json_fields();
}

}  // namespace
}  // namespace chronoscan::calib
