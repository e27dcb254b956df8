// The capture directory helpers and the typed calibration evaluation (issue 14).
#include <gtest/gtest.h>

#include <stdexcept>

#include "chronoscan/laser/calibration_evaluation.hpp"
#include "chronoscan/laser/capture.hpp"

namespace chronoscan::laser {

TEST(CaptureSpec, InvalidModeAndOptionsThrowNamingTheField) {
  CaptureSpec s;
  s.mode = "0.5";
  EXPECT_NE(s.validate().find("mode"), std::string::npos);
  EXPECT_THROW(simulation_options(s), std::invalid_argument);
  s.mode = "1";
  s.seconds = 1;
  EXPECT_EQ(s.validate(), "");
  const SimulationOptions o = simulation_options(s);
  EXPECT_EQ(o.scanner.mode, AngularMode::kOneDegree);
  EXPECT_EQ(o.timing.timing_offset_s, 0.027);
  CalibrationEvaluationOptions e;
  e.trials = 0;
  EXPECT_NE(e.validate().find("trials"), std::string::npos);
  EXPECT_THROW(evaluate_calibration(e), std::invalid_argument);
  TimingCalibrationOptions t;
  t.max_offset_s = 0;
  EXPECT_THROW(calibrate_timing(RawLog{}, t), std::invalid_argument);
}

TEST(CalibrationEvaluation, OneShortTrialIsTypedAndReported) {
  CalibrationEvaluationOptions e;  // seed 1
  e.trials = 1;
  e.seconds = 6;
  e.calibration_seconds = 10;
  common::CollectingLog log;
  const CalibrationEvaluation ev = evaluate_calibration(e, &log);
  ASSERT_EQ(ev.trials.size(), 1u);
  const CalibrationTrial& t = ev.trials[0];
  EXPECT_TRUE(t.calibration_capture.ok) << t.calibration_capture.error;
  EXPECT_TRUE(t.survey_capture.ok) << t.survey_capture.error;
  EXPECT_TRUE(t.survey_capture.pairing_correct);
  EXPECT_TRUE(t.mechanics_ok) << t.error;
  EXPECT_EQ(t.timing_error_table.size(), e.timing_errors_s.size());
  EXPECT_EQ(ev.summary.failures, 0u);
  EXPECT_EQ(ev.summary.timing_calibrations, 2u);
  EXPECT_EQ(ev.summary.pairing_correct_fraction, 1.0);
  EXPECT_NE(evaluation_json(ev).find("\"pairing_correct_fraction\": 1.0"), std::string::npos);
  EXPECT_NE(evaluation_report(ev).find("1 trials"), std::string::npos);
}

}  // namespace chronoscan::laser
