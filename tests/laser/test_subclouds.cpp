// The moving-platform correction's input (thesis sec. 4.1.1, eq. 4.1) against the simulator's
// truth: nod extremes at the NodderMotion's turning times, one sub-cloud per half nod, slices
// that hold every point exactly once with the raw log's 2D geometry, and sub-cloud points
// that are the true points in the reference pose's frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "chronoscan/laser/moving_capture.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/subclouds.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kRev = 1.0 / 75;  // s, one scan

SimulationOptions options(const std::string& scene, std::uint64_t seed, double seconds) {
  SimulationOptions o;
  o.scene = builtin_scene(scene);
  o.seconds = seconds;
  o.seed = seed;
  o.nodder.period_s = 1.2 * 1.013;
  o.nodder.phase = 0.37;
  o.nodder.gamma_min_deg = -25.3;
  o.nodder.gamma_max_deg = 43.1;
  return o;
}

/// The NodderMotion's turning times in [t0, t1]: u(phi) = m / 2 (a maximum for odd m),
/// solved by bisection (u is increasing for |asymmetry| < 2).
std::vector<std::pair<double, bool>> true_extremes(const NodderMotion& n, double t0, double t1) {
  const auto u = [&n](double phi) {
    return phi + n.asymmetry / (4 * M_PI) * (1 - std::cos(2 * M_PI * phi));
  };
  std::vector<std::pair<double, bool>> out;
  const double phi0 = t0 / n.period_s + n.phase, phi1 = t1 / n.period_s + n.phase;
  for (long m = static_cast<long>(std::floor(2 * u(phi0))); m <= 2 * u(phi1) + 1; ++m) {
    double lo = phi0 - 1, hi = phi1 + 1;
    for (int it = 0; it < 100; ++it) ((u(0.5 * (lo + hi)) < 0.5 * m) ? lo : hi) = 0.5 * (lo + hi);
    const double t = (0.5 * (lo + hi) - n.phase) * n.period_s;
    if (t >= t0 && t <= t1) out.push_back({t, m % 2 != 0});
  }
  return out;
}

double encoder_time(const SimulatedCapture& cap, std::size_t k) {
  return 1e-9 * static_cast<double>(cap.log.encoder[k].host_time_ns) - cap.truth.encoder_latency_s;
}

/// Every true extreme well inside the encoder stream is found within a scan period, and
/// nothing else is.
void expect_extremes(const SimulatedCapture& cap, const NodderMotion& nod,
                     const std::vector<double>& found) {
  const double t0 = encoder_time(cap, 0) + 0.15, t1 = encoder_time(cap, cap.log.encoder.size() - 1);
  const auto truth = true_extremes(nod, t0, t1 - 0.15);
  ASSERT_GE(truth.size(), 4u);
  for (const auto& [t, is_max] : truth) {
    double best = 1e9;
    for (double f : found) best = std::min(best, std::abs(f - t));
    EXPECT_LT(best, kRev) << "true extreme at " << t << (is_max ? " (max)" : " (min)");
  }
  const auto all = true_extremes(nod, t0 - 1, t1 + 1);
  for (double f : found) {
    double best = 1e9;
    for (const auto& e : all) best = std::min(best, std::abs(f - e.first));
    EXPECT_LT(best, kRev) << "found " << f << " is no extreme";
  }
  EXPECT_TRUE(std::is_sorted(found.begin(), found.end()));
}

TEST(NodExtremes, MatchTheNodderMotion) {
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SimulationOptions o = options("room", seed, 5);
    o.nodder.phase = 0.1 * static_cast<double>(seed);
    o.scanner.mode = AngularMode::kOneDegree;
    const SimulatedCapture cap = simulate_capture(o);
    expect_extremes(cap, o.nodder, nod_extremes(cap.log, true_calibration(cap)));
  }
}

TEST(NodExtremes, RobustToEncoderNoiseJitterAndReversedEncoder) {
  SimulationOptions o = options("room", 8, 5);
  o.scanner.mode = AngularMode::kOneDegree;
  o.nodder.voltage_noise_v = 0.01;  // ~0.2 degrees, 30x the default
  o.timing.encoder_jitter_mean_s = 0.012;
  o.nodder.encoder_v_min = 4.4;  // voltage falls as the elevation rises
  o.nodder.encoder_v_max = 0.6;
  const SimulatedCapture cap = simulate_capture(o);
  const std::vector<double> found = nod_extremes(cap.log, true_calibration(cap));
  expect_extremes(cap, o.nodder, found);
}

TEST(NodExtremes, RefusesACalibrationWithoutTimingOrMechanics) {
  SimulationOptions o = options("room", 2, 1);
  o.scanner.mode = AngularMode::kOneDegree;
  const SimulatedCapture cap = simulate_capture(o);
  LaserCalibration cal = true_calibration(cap);
  cal.timing.reset();
  EXPECT_THROW(nod_extremes(cap.log, cal), std::invalid_argument);
  cal = true_calibration(cap);
  cal.mechanics.reset();
  EXPECT_THROW(nod_extremes(cap.log, cal), std::invalid_argument);
  EXPECT_THROW(prepare_motion_input(cap.log, cal), std::invalid_argument);
}

const SimulatedCapture& room_capture() {
  static const SimulatedCapture cap = simulate_capture(options("room", 21, 6));
  return cap;
}

TEST(PrepareMotionInput, SlicesHoldEveryPointOnceWithTheLogsGeometry) {
  SCOPED_TRACE("seed 21 room");
  const SimulatedCapture& cap = room_capture();
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  const cloud::PointCloud& c = in.vehicle;
  ASSERT_GT(c.size(), 50000u);
  EXPECT_EQ(in.summary.points, c.size());
  std::vector<int> seen(c.size(), 0);
  const double T = kRev;
  for (std::size_t j = 0; j < in.slices.size(); ++j) {
    const ScanSlice& s = in.slices[j];
    ASSERT_FALSE(s.point_index.empty());
    ASSERT_EQ(s.points_2d.size(), s.point_index.size());
    ASSERT_EQ(s.beams.size(), s.point_index.size());
    if (j > 0) {
      ASSERT_LT(in.slices[j - 1].t_s, s.t_s);
    }
    const ScanRecord* rec = nullptr;
    for (const ScanRecord& r : cap.log.scans)
      if (r.scan_id == s.scan_id) rec = &r;
    ASSERT_NE(rec, nullptr);
    for (std::size_t k = 0; k < s.point_index.size(); ++k) {
      const std::size_t i = s.point_index[k];
      ++seen[i];
      if (k > 0) {
        ASSERT_LT(s.beams[k - 1], s.beams[k]);
      }
      // p_V = T_vn Rx(gamma) (x, y, 0) with T_vn a translation: x is kept, the range too.
      const Vec3 pn = c.points[i] - Vec3(0, 0, 0.6);
      ASSERT_NEAR(s.points_2d[k].x(), pn.x(), 1e-9);
      ASSERT_NEAR(s.points_2d[k].norm(), pn.norm(), 1e-9);
      ASSERT_NEAR(s.points_2d[k].norm(), rec->range_m(s.beams[k]), 1e-12);
      // The slice's time is its middle beam's (beam 90) on the points' time axis.
      const double theta = rec->start_angle_deg() + static_cast<double>(s.beams[k]);
      ASSERT_NEAR(c.times[i], s.t_s + (theta - rec->start_angle_deg() - 90) / 360 * T, 2e-6);
    }
  }
  for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 1) << "point " << i;
}

TEST(PrepareMotionInput, OneSubCloudPerHalfNod) {
  const SimulationOptions o = options("room", 21, 6);
  const SimulatedCapture& cap = room_capture();
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  const double P = o.nodder.period_s;
  // 6 s hold 2 x 6 / 1.216 = 9.9 half nods: at least 8 whole ones between extremes, and
  // the capture's partial first and last ones when they are long enough.
  EXPECT_GE(in.subclouds.size(), 8u);
  EXPECT_LE(in.subclouds.size(), 11u);
  std::size_t whole = 0;
  for (std::size_t k = 0; k < in.subclouds.size(); ++k) {
    const SubCloud& s = in.subclouds[k];
    SCOPED_TRACE("sub-cloud " + std::to_string(k));
    ASSERT_LT(s.first_slice, s.end_slice);
    if (k > 0) {
      EXPECT_LE(in.subclouds[k - 1].end_slice, s.first_slice);
      EXPECT_NE(in.subclouds[k - 1].rising, s.rising);
    }
    EXPECT_DOUBLE_EQ(s.t_mid_s, 0.5 * (s.t_begin_s + s.t_end_s));
    const bool end = k == 0 || k + 1 == in.subclouds.size();
    const bool partial = end && s.t_end_s - s.t_begin_s < 0.5 * P - 0.03 * P - kRev;
    // A stroke lasts 0.5 -+ asymmetry / 2 pi of the period; a partial one at least half that.
    if (partial) {
      EXPECT_GE(s.t_end_s - s.t_begin_s, 0.5 * 0.5 * P);
    } else {
      ++whole;
      EXPECT_NEAR(s.t_end_s - s.t_begin_s, 0.5 * P, 0.03 * P + kRev);
    }
    std::size_t pts = 0;
    for (std::size_t j = s.first_slice; j < s.end_slice; ++j) {
      pts += in.slices[j].points_2d.size();
      EXPECT_GE(in.slices[j].t_s, s.t_begin_s);
      EXPECT_LT(in.slices[j].t_s, s.t_end_s);
    }
    EXPECT_EQ(pts, s.points);
    // Rising: the true elevation grows from its first slice to its last.
    const double g0 = o.nodder.elevation_deg(in.slices[s.first_slice].t_s);
    const double g1 = o.nodder.elevation_deg(in.slices[s.end_slice - 1].t_s);
    EXPECT_EQ(s.rising, g1 > g0);
    if (!partial) {
      EXPECT_GT(std::abs(g1 - g0), 60);
    }
  }
  EXPECT_GE(whole, 8u);
  ASSERT_GE(in.nod_extremes_s.size() + 1, in.subclouds.size());
}

TEST(PrepareMotionInput, PartialAndSmallHalfNodsAreLeftOut) {
  // The encoder stream starts 0.45 s before the laser's: the first half nod between two
  // extremes is only partly covered by scans.
  SimulationOptions o = options("room", 22, 4);
  o.scanner.mode = AngularMode::kOneDegree;
  o.timing.encoder_lead_s = 0.45;
  o.nodder.phase = 0.4;
  const SimulatedCapture cap = simulate_capture(o);
  const LaserCalibration cal = true_calibration(cap);
  SubCloudOptions all;
  all.min_fraction = 0;
  all.min_points = 1;
  const MotionInput a = prepare_motion_input(cap.log, cal, {}, all);
  SubCloudOptions whole;
  whole.min_fraction = 0.9;
  const MotionInput w = prepare_motion_input(cap.log, cal, {}, whole);
  ASSERT_GE(a.subclouds.size(), w.subclouds.size() + 1);
  // The partial one starts at its first slice, not at the extreme before the laser started.
  const SubCloud& p = a.subclouds.front();
  EXPECT_DOUBLE_EQ(p.t_begin_s, a.slices[p.first_slice].t_s);
  EXPECT_GT(p.t_begin_s, a.nod_extremes_s.front() + 2 * kRev);
  for (const SubCloud& s : w.subclouds) EXPECT_GT(s.t_end_s - s.t_begin_s, 0.45 * 1.2);
  SubCloudOptions many;
  many.min_points = 1000000;
  EXPECT_TRUE(prepare_motion_input(cap.log, cal, {}, many).subclouds.empty());
}

TEST(PrepareMotionInput, ValidatesItsOptions) {
  SubCloudOptions o;
  EXPECT_EQ(o.validate(), "");
  o.min_fraction = -0.1;
  EXPECT_NE(o.validate().find("min_fraction"), std::string::npos);
  o.min_fraction = 1.5;
  EXPECT_NE(o.validate().find("min_fraction"), std::string::npos);
  o.min_fraction = NAN;
  EXPECT_NE(o.validate().find("min_fraction"), std::string::npos);
  const SimulatedCapture& cap = room_capture();
  EXPECT_THROW(prepare_motion_input(cap.log, true_calibration(cap), {}, o), std::invalid_argument);
}

/// A turning, rolling trajectory sampled at 100 Hz (yaw rate 0.4 rad/s, roll +-3 degrees).
Trajectory wobbly_trajectory(double t0, double t1) {
  Trajectory tr;
  for (double t = t0; t <= t1; t += 0.01) {
    const double yaw = 0.4 * t;
    const Vec3 xyz(-0.5 * std::sin(yaw), 0.5 * t * std::cos(yaw), 0.02 * std::sin(9 * t));
    tr.times_s.push_back(t);
    tr.T_world_vehicle.push_back(
        pose_from_xyz_rpy(xyz, Vec3(3 * std::sin(5 * t), 1.5 * std::cos(3 * t), yaw * 57.29578)));
  }
  return tr;
}

TEST(SubCloudPoints, AreTheTruePointsInTheReferenceFrame) {
  SimulationOptions o = options("room", 23, 4);
  o.scanner.range_sigma_m = 0;
  o.nodder.voltage_noise_v = 0;
  o.nodder.adc_lsb_v = 0;
  o.scanner.beam_width_deg = 0;
  o.trajectory = wobbly_trajectory(-1, 6);
  SCOPED_TRACE("seed 23 room, moving");
  const SimulatedCapture cap = simulate_capture(o);
  const MotionInput in = prepare_motion_input(cap.log, true_calibration(cap));
  ASSERT_GE(in.subclouds.size(), 4u);
  std::unordered_map<std::uint64_t, std::size_t> truth;
  for (std::size_t i = 0; i < cap.points.points.size(); ++i)
    truth.emplace((static_cast<std::uint64_t>(cap.points.scan_id[i]) << 16) | cap.points.beam[i],
                  i);
  const std::vector<double>& beam = in.vehicle.extra[1].values;
  ASSERT_EQ(in.vehicle.extra[1].name, "beam");
  std::vector<Vec3> q;
  std::vector<std::size_t> slice_of;
  for (const SubCloud& sub : {in.subclouds[1], in.subclouds[3]}) {
    subcloud_points(in, sub, *o.trajectory, sub.t_mid_s, q, &slice_of);
    ASSERT_EQ(q.size(), sub.points);
    ASSERT_EQ(slice_of.size(), q.size());
    const Isometry3 T_ref_inv = o.trajectory->at(sub.t_mid_s).inverse();
    double worst = 0, worst_exact = 0;
    std::size_t k = 0;
    for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j) {
      for (std::size_t n = 0; n < in.slices[j].point_index.size(); ++n, ++k) {
        ASSERT_EQ(slice_of[k], j);
        const std::size_t i = in.slices[j].point_index[n];
        const auto key = (static_cast<std::uint64_t>(in.slices[j].scan_id) << 16) |
                         static_cast<std::uint64_t>(beam[i]);
        const std::size_t t = truth.at(key);
        worst = std::max(worst, (q[k] - T_ref_inv * cap.points.points[t]).norm());
        // Against a trajectory lookup per point (the slice-wise interpolation's oracle).
        const Vec3 exact =
            T_ref_inv * (o.trajectory->at(in.vehicle.times[i]) * in.vehicle.points[i]);
        worst_exact = std::max(worst_exact, (q[k] - exact).norm());
      }
    }
    EXPECT_LT(worst, 0.003);
    EXPECT_LT(worst_exact, 2e-4);
  }
  SubCloud bad = in.subclouds[0];
  bad.end_slice = in.slices.size() + 1;
  EXPECT_THROW(subcloud_points(in, bad, *o.trajectory, 0, q), std::invalid_argument);
}

}  // namespace
}  // namespace chronoscan::laser
