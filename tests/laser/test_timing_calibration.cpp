// Temporal calibration (thesis sec. 3.3.2, Algorithm 1) against the simulator's truth: the
// pairing, the continuous offset and the area curve over seeded captures of both built-in
// scenes, and the ways it refuses.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <random>
#include <string>

#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::laser {
namespace {

struct TimingCase {
  std::uint64_t seed = 0;
  std::string scene;
  double offset_s = 0, lead_s = 0, drop = 0, period_s = 1.2, seconds = 8;
  AngularMode mode = AngularMode::kQuarterInterleaved;
};

std::string describe(const TimingCase& c) {
  return "seed " + std::to_string(c.seed) + " scene " + c.scene + " offset " +
         std::to_string(c.offset_s) + " lead " + std::to_string(c.lead_s) + " drop " +
         std::to_string(c.drop) + " period " + std::to_string(c.period_s) + " mode " +
         std::to_string(static_cast<int>(c.mode));
}

/// Case k of the sweep: everything drawn from a generator seeded by k.
TimingCase draw_case(std::uint64_t seed) {
  std::mt19937_64 rng(seed * 7919 + 1);
  std::uniform_real_distribution<double> u(0, 1);
  TimingCase c;
  c.seed = seed;
  c.scene = seed % 2 ? "street" : "room";
  c.offset_s = -0.04 + 0.08 * u(rng);
  c.lead_s = -0.12 + 0.27 * u(rng);  // about half the captures start the encoder late
  c.drop = 0.03 * u(rng);
  c.period_s = 1.2 * (1 + 0.04 * (u(rng) - 0.5));
  c.seconds = 6 + 2 * u(rng);
  c.mode = (seed / 2) % 2 ? AngularMode::kOneDegree : AngularMode::kQuarterInterleaved;
  return c;
}

SimulationOptions options_for(const TimingCase& c) {
  SimulationOptions o;
  o.scene = builtin_scene(c.scene);
  o.seconds = c.seconds;
  o.seed = c.seed;
  o.nodder.period_s = c.period_s;
  o.nodder.phase = 0.37 * static_cast<double>(c.seed);
  o.scanner.mode = c.mode;
  o.scanner.drop_probability = c.drop;
  o.timing.timing_offset_s = c.offset_s;
  o.timing.encoder_lead_s = c.lead_s;
  o.first_scan_id = 100 + 37 * static_cast<std::uint32_t>(c.seed);
  return o;
}

TEST(CalibrateTiming, RecoversPairingAndOffsetOnSeededCaptures) {
  const auto started = std::chrono::steady_clock::now();
  int negative_leads = 0, streets = 0, one_degree = 0;
  std::size_t dropped = 0;
  double worst_offset = 0, worst_timestamps = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const TimingCase c = draw_case(seed);
    SCOPED_TRACE(describe(c));
    const SimulationOptions o = options_for(c);
    const SimulatedCapture cap = simulate_capture(o);
    negative_leads += c.lead_s < 0;
    streets += c.scene == "street";
    one_degree += c.mode == AngularMode::kOneDegree;
    dropped += cap.truth.dropped_scans;

    const TimingCalibrationResult r = calibrate_timing(cap.log);
    ASSERT_TRUE(r.ok) << r.message;
    EXPECT_TRUE(r.message.empty()) << r.message;
    EXPECT_EQ(r.pairing_offset_scans, cap.truth.pairing_offset_scans);
    EXPECT_EQ(r.first_scan_id, cap.truth.first_scan_id);
    EXPECT_NEAR(r.offset_s, c.offset_s, 5e-4);
    EXPECT_NEAR(r.offset_timestamps_s, c.offset_s, 2e-4);
    worst_offset = std::max(worst_offset, std::abs(r.offset_s - c.offset_s));
    worst_timestamps = std::max(worst_timestamps, std::abs(r.offset_timestamps_s - c.offset_s));
    // A clear minimum of |area| over the trial pairings (fig. 3.6).
    EXPECT_GT(r.second_area_m2, 3 * r.best_area_m2);
    EXPECT_GE(r.nod_periods, 2u);
    EXPECT_LT(r.window_first_sample, r.window_last_sample);
    EXPECT_LT(r.window_last_sample, cap.log.encoder.size());
    // The curve: consecutive pairings, one encoder period apart in offset, increasing
    // offset, all within the bound, and the truth's pairing among them at the minimum.
    ASSERT_GE(r.curve.size(), 3u);
    const double T = r.encoder.period_s;
    EXPECT_NEAR(T, 1 / o.scanner.mirror_hz, 1e-6);
    bool has_truth = false;
    double min_abs = INFINITY;
    for (std::size_t i = 0; i < r.curve.size(); ++i) {
      const AreaSample& a = r.curve[i];
      EXPECT_LE(std::abs(a.offset_s), TimingCalibrationOptions{}.max_offset_s + 1e-12);
      EXPECT_GT(a.points, 50u);
      min_abs = std::min(min_abs, std::abs(a.signed_area_m2));
      if (a.pairing_offset_scans == cap.truth.pairing_offset_scans) {
        has_truth = true;
        EXPECT_DOUBLE_EQ(std::abs(a.signed_area_m2), r.best_area_m2);
        EXPECT_DOUBLE_EQ(a.offset_s, r.offset_timestamps_s);
      }
      if (i == 0) continue;
      EXPECT_EQ(a.pairing_offset_scans, r.curve[i - 1].pairing_offset_scans - 1);
      EXPECT_NEAR(a.offset_s - r.curve[i - 1].offset_s, T, 1e-12);
    }
    EXPECT_TRUE(has_truth);
    EXPECT_DOUBLE_EQ(min_abs, r.best_area_m2);
    // The whole curve spans the bound: +-60 ms is 9 pairings at 75 Hz.
    EXPECT_GE(r.curve.size(), 8u);
    EXPECT_LE(r.curve.size(), 10u);
    // The continuous refinements stay within half a revolution of the discrete optimum.
    EXPECT_LE(std::abs(r.offset_s - r.offset_timestamps_s), 0.5 * T);
    EXPECT_LE(std::abs(r.offset_area_root_s - r.offset_timestamps_s), 0.5 * T);
    EXPECT_FALSE(r.fine_curve.empty());
    EXPECT_FALSE(r.consistency_curve.empty());
    EXPECT_GE(r.consistency_rms_m, 0);
  }
  // The sweep covers what the brief asks for.
  EXPECT_GE(negative_leads, 5);
  EXPECT_GE(streets, 10);
  EXPECT_GE(one_degree, 8);
  EXPECT_GT(dropped, 20u);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::cout << "[ info ] 20 captures: worst |offset_s - truth| " << worst_offset * 1e3
            << " ms, worst |offset_timestamps_s - truth| " << worst_timestamps * 1e3 << " ms, "
            << secs << " s\n";
}

// Without refinement the result is the discrete one, and an offset beyond the bound is not
// found (the right pairing is not among the trials).
TEST(CalibrateTiming, NoRefineAndOffsetBound) {
  TimingCase c = draw_case(2);
  c.offset_s = 0.025;
  c.seconds = 6;
  const SimulatedCapture cap = simulate_capture(options_for(c));
  TimingCalibrationOptions o;
  o.refine = false;
  const TimingCalibrationResult r = calibrate_timing(cap.log, o);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.pairing_offset_scans, cap.truth.pairing_offset_scans);
  EXPECT_EQ(r.offset_s, r.offset_timestamps_s);
  EXPECT_TRUE(r.fine_curve.empty());
  EXPECT_EQ(r.golden_iterations, 0);
  // A bound of 10 ms excludes the true 25 ms.
  o.max_offset_s = 0.01;
  const TimingCalibrationResult narrow = calibrate_timing(cap.log, o);
  if (narrow.ok) {
    EXPECT_NE(narrow.pairing_offset_scans, cap.truth.pairing_offset_scans);
    for (const AreaSample& a : narrow.curve) EXPECT_LE(std::abs(a.offset_s), 0.01 + 1e-12);
  } else {
    EXPECT_FALSE(narrow.message.empty());
  }
}

TEST(CalibrateTiming, TooShortCaptureFails) {
  for (double seconds : {0.05, 1.0, 2.0}) {
    SCOPED_TRACE("seconds " + std::to_string(seconds));
    TimingCase c = draw_case(4);
    c.seconds = seconds;
    c.period_s = 1.2;
    const SimulatedCapture cap = simulate_capture(options_for(c));
    const TimingCalibrationResult r = calibrate_timing(cap.log);
    EXPECT_FALSE(r.ok);
    EXPECT_FALSE(r.message.empty());
  }
  // Asking for more nods than a 6 s capture holds.
  TimingCase c = draw_case(4);
  c.seconds = 6;
  const SimulatedCapture cap = simulate_capture(options_for(c));
  TimingCalibrationOptions o;
  o.min_nod_periods = 8;
  const TimingCalibrationResult r = calibrate_timing(cap.log, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("nod"), std::string::npos) << r.message;
  EXPECT_TRUE(calibrate_timing(RawLog{}).message.size() > 0);
  EXPECT_FALSE(calibrate_timing(RawLog{}).ok);
}

TEST(CalibrateTiming, SceneOutOfRangeFails) {
  SimulationOptions o = options_for(draw_case(6));
  o.scene = parse_scene("chronoscan-scene 1\nname far wall\nplane 0 1 0 100\n", "far.scene");
  o.seconds = 6;
  const SimulatedCapture cap = simulate_capture(o);
  ASSERT_GT(cap.log.scans.size(), 300u);
  const TimingCalibrationResult r = calibrate_timing(cap.log);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.message.empty());
  EXPECT_NE(r.message.find("range"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace chronoscan::laser
