// Point generation (thesis sec. 3.3.3) against the simulator's noise-free truth: with the
// true calibration the cloud is the truth up to rounding, in the vehicle and the world frame;
// a timing error costs what the thesis predicts; and the bookkeeping (viewpoints, times,
// ids, unpaired scans, threads, refusals).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "chronoscan/laser/evaluation.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/stream_timing.hpp"

namespace chronoscan::laser {
namespace {

/// No noise anywhere but the range's 1 mm rounding.
SimulationOptions quiet_options(const std::string& scene, std::uint64_t seed, double seconds) {
  SimulationOptions o;
  o.scene = builtin_scene(scene);
  o.seconds = seconds;
  o.seed = seed;
  o.nodder.period_s = 1.2 * 1.013;
  o.nodder.gamma_min_deg = -25.3;
  o.nodder.gamma_max_deg = 43.1;
  o.nodder.encoder_v_min = 0.45;
  o.nodder.encoder_v_max = 4.62;
  o.nodder.voltage_noise_v = 0;
  o.nodder.adc_lsb_v = 0;
  o.scanner.range_sigma_m = 0;
  o.scanner.drop_probability = 0.01;
  o.first_scan_id = 4242;
  return o;
}

/// The calibration the simulator used.
LaserCalibration true_calibration(const SimulatedCapture& cap, const NodderMotion& nod) {
  LaserCalibration cal;
  TimingCalibration t;
  t.pairing_offset_scans = cap.truth.pairing_offset_scans;
  t.first_scan_id = cap.truth.first_scan_id;
  t.offset_s = cap.truth.timing_offset_s;
  t.offset_timestamps_s = cap.truth.timing_offset_s;
  t.encoder_latency_s = cap.truth.encoder_latency_s;
  cal.timing = t;
  cal.mechanics =
      NodderMechanics{nod.gamma_min_deg, nod.gamma_max_deg, nod.encoder_v_min, nod.encoder_v_max};
  return cal;
}

const cloud::ExtraProperty& extra(const cloud::PointCloud& c, const std::string& name) {
  for (const auto& e : c.extra)
    if (e.name == name) return e;
  throw std::runtime_error("no extra property " + name);
}

struct Match {
  double max_m = 0, rms_m = 0, max_origin_m = 0, max_time_s = 0;
  std::size_t matched = 0, unmatched = 0;
};

/// Every cloud point against its truth entry by (scan_id, beam).
Match match_truth(const cloud::PointCloud& c, const SimulatedCapture& cap) {
  std::unordered_map<std::uint64_t, std::size_t> index;
  const TruePoints& t = cap.points;
  for (std::size_t i = 0; i < t.points.size(); ++i)
    index.emplace((static_cast<std::uint64_t>(t.scan_id[i]) << 16) | t.beam[i], i);
  const auto& sid = extra(c, "scan_id").values;
  const auto& beam = extra(c, "beam").values;
  Match m;
  double se = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto key =
        (static_cast<std::uint64_t>(sid[i]) << 16) | static_cast<std::uint64_t>(beam[i]);
    const auto it = index.find(key);
    if (it == index.end()) {
      ++m.unmatched;
      continue;
    }
    const std::size_t j = it->second;
    const double e = (c.points[i] - t.points[j]).norm();
    m.max_m = std::max(m.max_m, e);
    se += e * e;
    m.max_origin_m = std::max(m.max_origin_m, (c.viewpoints[i] - t.origins[j]).norm());
    m.max_time_s = std::max(m.max_time_s, std::abs(c.times[i] - t.times_s[j]));
    ++m.matched;
  }
  if (m.matched) m.rms_m = std::sqrt(se / static_cast<double>(m.matched));
  return m;
}

const SimulatedCapture& room_capture() {
  static const SimulatedCapture cap = simulate_capture(quiet_options("room", 51, 6));
  return cap;
}

TEST(GeneratePoints, TrueCalibrationReproducesTruthInVehicleFrame) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  SCOPED_TRACE("seed 51 room");
  const SimulatedCapture& cap = room_capture();
  PointSummary sum;
  const cloud::PointCloud c =
      generate_points(cap.log, true_calibration(cap, o.nodder), {}, nullptr, &sum);
  EXPECT_TRUE(c.validate().empty()) << c.validate();
  ASSERT_GT(c.size(), 50000u);
  EXPECT_EQ(sum.points, c.size());
  EXPECT_EQ(sum.scans_used + sum.scans_unpaired, cap.log.scans.size());
  // Every logged return of a paired scan is a point (the room is all within 0.1-31.9 m).
  std::map<std::uint32_t, bool> paired;
  for (double v : extra(c, "scan_id").values) paired[static_cast<std::uint32_t>(v)] = true;
  EXPECT_EQ(paired.size(), sum.scans_used);
  std::size_t expected = 0;
  for (std::uint32_t id : cap.points.scan_id) expected += paired.count(id);
  EXPECT_EQ(c.size(), expected);
  const Match m = match_truth(c, cap);
  EXPECT_EQ(m.unmatched, 0u);
  EXPECT_EQ(m.matched, c.size());
  EXPECT_LT(m.max_m, 0.002);
  EXPECT_LT(m.rms_m, 0.001);
  // Times: the encoder's jitter-free axis less its latency is the true beam time.
  EXPECT_LT(m.max_time_s, 1e-4);
  // Stationary: the viewpoint is the nod axis's origin, T_vehicle_nodder's translation.
  for (const Vec3& v : c.viewpoints)
    ASSERT_TRUE(v.isApprox(Vec3(0, 0, 0.6), 1e-12)) << v.transpose();
  const PointErrorStats st = point_errors(c, cap, ErrorBand{0, 40, false});
  EXPECT_EQ(st.points, c.size());
  EXPECT_LT(st.rms_m, 0.001);
  std::cout << "[ info ] true calibration, vehicle frame: max " << m.max_m * 1e3 << " mm, rms "
            << m.rms_m * 1e3 << " mm, max time error " << m.max_time_s * 1e6 << " us\n";
}

TEST(GeneratePoints, TrueCalibrationReproducesTruthInWorldFrame) {
  SimulationOptions o = quiet_options("street", 52, 6);
  SCOPED_TRACE("seed 52 street, 2 m/s");
  const Trajectory traj = straight_line_trajectory(2.0, -1, 8);
  o.trajectory = traj;
  const SimulatedCapture cap = simulate_capture(o);
  const cloud::PointCloud c = generate_points(cap.log, true_calibration(cap, o.nodder), {}, &traj);
  ASSERT_GT(c.size(), 20000u);
  const Match m = match_truth(c, cap);
  EXPECT_EQ(m.unmatched, 0u);
  EXPECT_LT(m.max_m, 0.002);
  EXPECT_LT(m.max_origin_m, 0.001);  // the viewpoints move with the vehicle
  EXPECT_LT(m.max_time_s, 1e-4);
  // The vehicle moved 12 m: a stationary cloud would be far off.
  const cloud::PointCloud still = generate_points(cap.log, true_calibration(cap, o.nodder));
  EXPECT_GT(match_truth(still, cap).rms_m, 1.0);
  std::cout << "[ info ] true calibration, world frame: max " << m.max_m * 1e3 << " mm\n";
}

TEST(GeneratePoints, LinearInterpolationWorseButUnderOneCentimetre) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointOptions po;
  const Match cubic = match_truth(generate_points(cap.log, cal, po), cap);
  po.cubic = false;
  const cloud::PointCloud lin = generate_points(cap.log, cal, po);
  const Match linear = match_truth(lin, cap);
  EXPECT_EQ(linear.unmatched, 0u);
  EXPECT_GT(linear.max_m, 1.5 * cubic.max_m);
  EXPECT_GT(linear.rms_m, 1.5 * cubic.rms_m);
  EXPECT_LT(linear.max_m, 0.01);
  std::cout << "[ info ] linear: max " << linear.max_m * 1e3 << " mm, rms " << linear.rms_m * 1e3
            << " mm; cubic: max " << cubic.max_m * 1e3 << " mm, rms " << cubic.rms_m * 1e3
            << " mm\n";
}

// sec. 3.2.1: a timing error tau moves each point by about r sin(theta) tau dgamma/dt.
TEST(GeneratePoints, TimeShiftCostsThePredictedError) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  for (double tau : {0.01, -0.01, 0.004}) {
    SCOPED_TRACE("time_shift_s " + std::to_string(tau));
    PointOptions po;
    po.time_shift_s = tau;
    const cloud::PointCloud c = generate_points(cap.log, cal, po);
    const ErrorBand band{1, 10, true};
    const PointErrorStats st = point_errors(c, cap, band, std::abs(tau), &o.nodder);
    ASSERT_GT(st.points, 10000u);
    EXPECT_GT(st.predicted_axis_rms_m, 0.005);
    EXPECT_NEAR(st.rms_m, st.predicted_axis_rms_m, 0.15 * st.predicted_axis_rms_m);
    std::cout << "[ info ] shift " << tau * 1e3 << " ms: rms " << st.rms_m * 1e3
              << " mm, predicted (axis) " << st.predicted_axis_rms_m * 1e3 << " mm\n";
    // The times move with the lookup.
    const Match m = match_truth(c, cap);
    EXPECT_NEAR(m.max_time_s, std::abs(tau), 1e-4);
  }
}

TEST(GeneratePoints, TimesIncreaseWithinEachScanAndIdsAreOptional) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  const cloud::PointCloud c = generate_points(cap.log, cal);
  ASSERT_EQ(c.times.size(), c.size());
  ASSERT_EQ(c.viewpoints.size(), c.size());
  const auto& sid = extra(c, "scan_id").values;
  const auto& beam = extra(c, "beam").values;
  EXPECT_EQ(extra(c, "scan_id").type, "uint");
  EXPECT_EQ(extra(c, "beam").type, "ushort");
  std::size_t scans = 1;
  for (std::size_t i = 1; i < c.size(); ++i) {
    if (sid[i] == sid[i - 1]) {
      ASSERT_GT(c.times[i], c.times[i - 1]) << "scan " << sid[i];
      ASSERT_GT(beam[i], beam[i - 1]);
      // One degree of the sweep: 1 / (360 * 75) s per beam.
      ASSERT_NEAR((c.times[i] - c.times[i - 1]) / (beam[i] - beam[i - 1]), 1.0 / (360 * 75), 1e-8);
    } else {
      ASSERT_GT(sid[i], sid[i - 1]);
      ASSERT_GT(c.times[i], c.times[i - 1]);  // the next scan starts after this one ends
      ++scans;
    }
  }
  EXPECT_GT(scans, 400u);
  PointOptions po;
  po.per_point_ids = false;
  const cloud::PointCloud bare = generate_points(cap.log, cal, po);
  EXPECT_TRUE(bare.extra.empty());
  ASSERT_EQ(bare.size(), c.size());
  EXPECT_EQ(bare.points, c.points);
  EXPECT_EQ(bare.times, c.times);
}

TEST(GeneratePoints, ThreadsGiveIdenticalClouds) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointOptions po;
  po.threads = 1;
  PointSummary s1, s2, s4;
  const cloud::PointCloud a = generate_points(cap.log, cal, po, nullptr, &s1);
  po.threads = 2;
  const cloud::PointCloud b = generate_points(cap.log, cal, po, nullptr, &s2);
  po.threads = 4;
  const cloud::PointCloud d = generate_points(cap.log, cal, po, nullptr, &s4);
  for (const cloud::PointCloud* x : {&b, &d}) {
    ASSERT_EQ(x->size(), a.size());
    EXPECT_EQ(x->points, a.points);
    EXPECT_EQ(x->viewpoints, a.viewpoints);
    EXPECT_EQ(x->times, a.times);
    ASSERT_EQ(x->extra.size(), a.extra.size());
    for (std::size_t i = 0; i < a.extra.size(); ++i)
      EXPECT_EQ(x->extra[i].values, a.extra[i].values);
  }
  EXPECT_EQ(s1.points, s2.points);
  EXPECT_EQ(s1.scans_used, s2.scans_used);
  EXPECT_EQ(s1.returns_dropped, s4.returns_dropped);
}

// The encoder starting 100 ms after the laser: the first scans have no encoder samples
// around them. A negative offset also runs the laser's last scans past the encoder's end.
TEST(GeneratePoints, ScansNearTheEndsAreUnpaired) {
  SimulationOptions o = quiet_options("room", 53, 3);
  o.timing.encoder_lead_s = -0.1;
  o.timing.timing_offset_s = -0.03;
  SCOPED_TRACE("seed 53, lead -0.1 s, offset -30 ms");
  const SimulatedCapture cap = simulate_capture(o);
  ASSERT_LT(cap.truth.pairing_offset_scans, -3);
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointSummary sum;
  const cloud::PointCloud c = generate_points(cap.log, cal, {}, nullptr, &sum);
  // Oracle: scan n (scan_id - first) needs encoder samples k0 = n + p to k0 + 1/2.
  const double M = static_cast<double>(cap.log.encoder.size());
  std::size_t unpaired = 0, head = 0, tail = 0, dropped = 0, kept = 0;
  std::map<std::uint32_t, bool> unpaired_ids;
  for (const ScanRecord& s : cap.log.scans) {
    const double k0 =
        static_cast<double>(s.scan_id - cap.truth.first_scan_id) + cap.truth.pairing_offset_scans;
    std::size_t usable = 0;
    for (std::uint16_t r : s.ranges) usable += r != kNoReturn && r >= 100 && r <= 31900;
    if (k0 < 0 || k0 + 0.5 > M - 1) {
      ++unpaired;
      (k0 < 0 ? head : tail) += 1;
      unpaired_ids[s.scan_id] = true;
    } else {
      kept += usable;
      dropped += s.ranges.size() - usable;
    }
  }
  EXPECT_GE(head, 3u);
  EXPECT_GE(tail, 1u);
  EXPECT_EQ(sum.scans_unpaired, unpaired);
  EXPECT_EQ(sum.scans_used, cap.log.scans.size() - unpaired);
  EXPECT_EQ(sum.points, kept);
  EXPECT_EQ(sum.returns_dropped, dropped);
  for (double v : extra(c, "scan_id").values)
    ASSERT_EQ(unpaired_ids.count(static_cast<std::uint32_t>(v)), 0u) << "scan " << v;
}

// The scans paired with the first and the last encoder segment ([0, 1] and [M-2, M-1])
// are as accurate as the others (the missing Catmull-Rom neighbour is extrapolated).
TEST(GeneratePoints, EndSegmentScansAreAccurate) {
  SimulationOptions o = quiet_options("room", 53, 3);
  o.timing.encoder_lead_s = -0.1;
  o.timing.timing_offset_s = -0.03;
  o.nodder.phase = 0.2;  // the nod near its fastest when the encoder log starts
  SCOPED_TRACE("seed 53, lead -0.1 s, offset -30 ms, phase 0.2");
  const SimulatedCapture cap = simulate_capture(o);
  const cloud::PointCloud c = generate_points(cap.log, true_calibration(cap, o.nodder));
  const Match m = match_truth(c, cap);
  EXPECT_EQ(m.unmatched, 0u);
  EXPECT_LT(m.max_m, 0.002);
}

TEST(GeneratePoints, RefusesBadCalibrationAndHandlesEmptyLogs) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration good = true_calibration(cap, o.nodder);
  LaserCalibration c = good;
  c.timing->first_scan_id += 1;
  EXPECT_THROW(generate_points(cap.log, c), std::invalid_argument);
  c = good;
  c.timing.reset();
  EXPECT_THROW(generate_points(cap.log, c), std::invalid_argument);
  c = good;
  c.mechanics.reset();
  EXPECT_THROW(generate_points(cap.log, c), std::invalid_argument);
  c = good;
  c.mechanics->gamma_max_deg = c.mechanics->gamma_min_deg - 1;
  EXPECT_THROW(generate_points(cap.log, c), std::invalid_argument);
  // Missing parts are refused even for an empty log.
  EXPECT_THROW(generate_points(RawLog{}, LaserCalibration{}), std::invalid_argument);

  PointSummary sum;
  sum.points = 99;
  const cloud::PointCloud empty = generate_points(RawLog{}, good, {}, nullptr, &sum);
  EXPECT_TRUE(empty.empty());
  EXPECT_EQ(sum.points, 0u);
  EXPECT_EQ(sum.scans_used, 0u);
  // Scans but no encoder stream to pair them with.
  RawLog no_encoder = cap.log;
  no_encoder.encoder.clear();
  EXPECT_TRUE(generate_points(no_encoder, good).empty());
  // An explicit mount overrides the header's.
  LaserCalibration raised = good;
  raised.T_vehicle_nodder = Isometry3(Eigen::Translation3d(0, 0, 1.6));
  const cloud::PointCloud a = generate_points(cap.log, good);
  const cloud::PointCloud b = generate_points(cap.log, raised);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); i += 997) {
    EXPECT_NEAR((b.points[i] - a.points[i] - Vec3(0, 0, 1)).norm(), 0, 1e-9);
    EXPECT_NEAR((b.viewpoints[i] - Vec3(0, 0, 1.6)).norm(), 0, 1e-12);
  }
}

// Range limits: kNoReturn and returns outside [min, max] are dropped and counted.
TEST(GeneratePoints, RangeLimitsDropReturns) {
  const SimulationOptions o = quiet_options("room", 51, 6);
  const SimulatedCapture& cap = room_capture();
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointOptions po;
  po.min_range_m = 2.0;
  po.max_range_m = 4.0;
  PointSummary sum;
  const cloud::PointCloud c = generate_points(cap.log, cal, po, nullptr, &sum);
  ASSERT_GT(c.size(), 1000u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const double r = (c.points[i] - c.viewpoints[i]).norm();
    ASSERT_GE(r, 2.0 - 1e-9);
    ASSERT_LE(r, 4.0 + 1e-9);
  }
  std::size_t beams = 0;
  std::map<std::uint32_t, bool> used;
  for (double v : extra(c, "scan_id").values) used[static_cast<std::uint32_t>(v)] = true;
  for (const ScanRecord& s : cap.log.scans)
    if (used.count(s.scan_id)) beams += s.ranges.size();
  EXPECT_EQ(sum.points + sum.returns_dropped, beams);
}

}  // namespace
}  // namespace chronoscan::laser
