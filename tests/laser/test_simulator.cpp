// The simulated nodding laser (thesis ch. 3) against its own truth: the nod profile
// (sec. 3.2), the two streams' timing and the pairing (sec. 3.2.1, 3.3.2), lost scans,
// range noise, mixed pixels (fig. 4.9), the frames, and validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <numeric>

#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kDeg = M_PI / 180.0;

SimulationOptions room_options(std::uint64_t seed, double seconds = 10) {
  SimulationOptions o;
  o.scene = builtin_scene("room");
  o.seconds = seconds;
  o.seed = seed;
  return o;
}

/// Timing-only captures: nothing to hit, so no ray casting cost.
SimulationOptions empty_options(std::uint64_t seed, double seconds) {
  SimulationOptions o;
  o.scene.name = "empty";
  o.seconds = seconds;
  o.seed = seed;
  return o;
}

const SimulatedCapture& room_capture() {
  static const SimulatedCapture capture = simulate_capture(room_options(7));
  return capture;
}

double expected_voltage(const NodderMotion& n, double t) {
  return n.encoder_v_min + (n.elevation_deg(t) - n.gamma_min_deg) /
                               (n.gamma_max_deg - n.gamma_min_deg) *
                               (n.encoder_v_max - n.encoder_v_min);
}

/// Revolution start of a logged scan, from the truth's poses (one per revolution, k = 0..).
double revolution_start(const SimulatedCapture& c, const SimulationOptions& o,
                        std::uint32_t scan_id) {
  return c.poses.times_s.at(scan_id - o.first_scan_id);
}

TEST(NodderMotion, LimitsPeriodAndPeakRate) {
  for (double asym : {0.0, 0.1, 0.3}) {
    SCOPED_TRACE("asymmetry " + std::to_string(asym));
    NodderMotion n;
    n.asymmetry = asym;
    n.phase = 0.17;
    double lo = 1e9, hi = -1e9, peak = 0;
    for (double t = 0; t < 2 * n.period_s; t += 1e-4) {
      const double e = n.elevation_deg(t);
      lo = std::min(lo, e);
      hi = std::max(hi, e);
      peak = std::max(peak, std::abs(n.rate_deg_per_s(t)));
      EXPECT_NEAR(n.elevation_deg(t + n.period_s), e, 1e-9);
      const double h = 1e-6;
      const double numeric = (n.elevation_deg(t + h) - n.elevation_deg(t - h)) / (2 * h);
      ASSERT_NEAR(n.rate_deg_per_s(t), numeric, 1e-4) << "t " << t;
    }
    EXPECT_NEAR(lo, -26, 1e-3);
    EXPECT_NEAR(hi, 44, 1e-3);
    // sec. 3.2: "the maximum angular velocity ... is around 180 deg/s".
    if (asym <= 0.1) {
      EXPECT_GT(peak, 175);
      EXPECT_LT(peak, 200);
    }
    if (asym == 0.0) {
      EXPECT_NEAR(peak, 35 * 2 * M_PI / 1.2, 0.01);
    }
    if (asym == 0.1) {
      std::cout << "[ info ] nominal nodder peak rate " << peak << " deg/s\n";
      ::testing::Test::RecordProperty("peak_nod_rate_deg_per_s", std::to_string(peak));
    }
  }
}

TEST(NodderMechanicsAndFrames, ValidateAndPoses) {
  EXPECT_TRUE(nominal_mechanics().validate().empty());
  NodderMechanics m;
  m.gamma_min_deg = 50;
  EXPECT_FALSE(m.validate().empty());
  m = {};
  m.encoder_v_max = m.encoder_v_min;
  EXPECT_FALSE(m.validate().empty());
  m = {};
  m.gamma_max_deg = std::nan("");
  EXPECT_FALSE(m.validate().empty());

  // R = Rz(yaw) Ry(pitch) Rx(roll): check each factor on its own.
  const Isometry3 roll = pose_from_xyz_rpy(Vec3::Zero(), Vec3(90, 0, 0));
  EXPECT_TRUE((roll.linear() * Vec3(0, 1, 0)).isApprox(Vec3(0, 0, 1), 1e-12));
  const Isometry3 pitch = pose_from_xyz_rpy(Vec3::Zero(), Vec3(0, 90, 0));
  EXPECT_TRUE((pitch.linear() * Vec3(0, 0, 1)).isApprox(Vec3(1, 0, 0), 1e-12));
  const Isometry3 yaw = pose_from_xyz_rpy(Vec3(1, 2, 3), Vec3(0, 0, 90));
  EXPECT_TRUE((yaw * Vec3(1, 0, 0)).isApprox(Vec3(1, 3, 3), 1e-12));
  // Order: roll first, then pitch, then yaw.
  const Isometry3 all = pose_from_xyz_rpy(Vec3::Zero(), Vec3(10, 20, 30));
  const Eigen::Matrix3d expect =
      (Eigen::AngleAxisd(30 * kDeg, Vec3::UnitZ()) * Eigen::AngleAxisd(20 * kDeg, Vec3::UnitY()) *
       Eigen::AngleAxisd(10 * kDeg, Vec3::UnitX()))
          .toRotationMatrix();
  EXPECT_TRUE(all.linear().isApprox(expect, 1e-12));

  SensorHeader h;
  h.mount_xyz_m[2] = 0.6;
  h.mount_rpy_deg[1] = 5;
  const Isometry3 T = mount_transform(h);
  EXPECT_TRUE(T.isApprox(pose_from_xyz_rpy(Vec3(0, 0, 0.6), Vec3(0, 5, 0)), 1e-12));
}

TEST(Simulator, ValidateRejectsBadOptions) {
  const SimulationOptions good = room_options(1);
  EXPECT_EQ(good.validate(), "");
  std::vector<std::pair<const char*, std::function<void(SimulationOptions&)>>> bad = {
      {"seconds", [](auto& o) { o.seconds = 0; }},
      {"seconds nan", [](auto& o) { o.seconds = std::nan(""); }},
      {"period", [](auto& o) { o.nodder.period_s = -1; }},
      {"limits", [](auto& o) { o.nodder.gamma_min_deg = 50; }},
      {"asymmetry", [](auto& o) { o.nodder.asymmetry = 2; }},
      {"voltages", [](auto& o) { o.nodder.encoder_v_max = o.nodder.encoder_v_min; }},
      {"voltage noise", [](auto& o) { o.nodder.voltage_noise_v = -1e-3; }},
      {"adc", [](auto& o) { o.nodder.adc_lsb_v = -1; }},
      {"mirror", [](auto& o) { o.scanner.mirror_hz = 0; }},
      {"mode", [](auto& o) { o.scanner.mode = static_cast<AngularMode>(2); }},
      {"unit", [](auto& o) { o.scanner.range_unit_mm = 5; }},
      {"max range", [](auto& o) { o.scanner.max_range_m = 0; }},
      {"sigma", [](auto& o) { o.scanner.range_sigma_m = -0.01; }},
      {"beam width", [](auto& o) { o.scanner.beam_width_deg = -1; }},
      {"mixed threshold", [](auto& o) { o.scanner.mixed_threshold_m = -1; }},
      {"drop", [](auto& o) { o.scanner.drop_probability = 1; }},
      {"offset", [](auto& o) { o.timing.timing_offset_s = std::nan(""); }},
      {"latency", [](auto& o) { o.timing.encoder_latency_s = -0.01; }},
      {"laser before its sweep ends",
       [](auto& o) {
         o.timing.encoder_latency_s = 0.002;
         o.timing.timing_offset_s = 0.002;
       }},
      {"laser jitter", [](auto& o) { o.timing.laser_jitter_mean_s = -1; }},
      {"encoder jitter", [](auto& o) { o.timing.encoder_jitter_mean_s = -1; }},
      {"lead", [](auto& o) { o.timing.encoder_lead_s = INFINITY; }},
      {"mount", [](auto& o) { o.T_vehicle_nodder.linear() *= 2; }},
      {"empty trajectory", [](auto& o) { o.trajectory = Trajectory{}; }},
      {"scan id wrap", [](auto& o) { o.first_scan_id = 0xffffff00u; }},
      {"plane", [](auto& o) { o.scene.planes[0].normal = Vec3::Zero(); }},
      {"cylinder", [](auto& o) { o.scene.cylinders[0].radius = 0; }},
      {"box", [](auto& o) { o.scene.boxes[0].half_size.x() = -1; }},
  };
  for (const auto& [name, change] : bad) {
    SCOPED_TRACE(name);
    SimulationOptions o = good;
    change(o);
    EXPECT_NE(o.validate(), "");
    EXPECT_THROW(simulate_capture(o), std::invalid_argument);
  }
}

TEST(Simulator, DeterministicPerSeed) {
  const auto a = simulate_capture(room_options(3, 2));
  const auto b = simulate_capture(room_options(3, 2));
  const auto c = simulate_capture(room_options(4, 2));
  ASSERT_EQ(a.log.scans.size(), b.log.scans.size());
  for (std::size_t i = 0; i < a.log.scans.size(); ++i) {
    EXPECT_EQ(a.log.scans[i].ranges, b.log.scans[i].ranges);
    EXPECT_EQ(a.log.scans[i].host_time_ns, b.log.scans[i].host_time_ns);
  }
  ASSERT_EQ(a.log.encoder.size(), b.log.encoder.size());
  for (std::size_t i = 0; i < a.log.encoder.size(); ++i)
    EXPECT_EQ(a.log.encoder[i].voltage, b.log.encoder[i].voltage);
  bool differs = a.log.scans.size() != c.log.scans.size();
  for (std::size_t i = 0; !differs && i < a.log.scans.size(); ++i)
    differs = a.log.scans[i].ranges != c.log.scans[i].ranges;
  EXPECT_TRUE(differs);
}

TEST(Simulator, LogShapeAndHeader) {
  SimulationOptions o = room_options(5);
  o.T_vehicle_nodder = pose_from_xyz_rpy(Vec3(0.1, 0.2, 0.6), Vec3(1, -2, 3));
  const auto cap = simulate_capture(o);
  const RawLog& log = cap.log;
  EXPECT_EQ(log.header.mirror_hz, 75);
  EXPECT_EQ(log.header.mode, AngularMode::kQuarterInterleaved);
  EXPECT_EQ(log.header.max_range_m, 32);
  EXPECT_TRUE(mount_transform(log.header).isApprox(o.T_vehicle_nodder, 1e-12));
  EXPECT_NEAR(log.header.mount_rpy_deg[1], -2, 1e-9);
  // 10 s at 75 Hz: 750 revolutions, a few lost.
  EXPECT_NEAR(static_cast<double>(log.scans.size() + cap.truth.dropped_scans), 750, 2);
  EXPECT_NEAR(static_cast<double>(log.encoder.size()), 750 + 0.05 * 75, 2);
  ASSERT_FALSE(log.scans.empty());
  EXPECT_EQ(log.scans.front().scan_id, cap.truth.first_scan_id);
  for (const ScanRecord& s : log.scans) {
    const std::uint32_t k = s.scan_id - o.first_scan_id;
    ASSERT_EQ(s.interleave, k % 4);
    ASSERT_EQ(s.mode, AngularMode::kQuarterInterleaved);
    ASSERT_EQ(s.ranges.size(), s.interleave == 0 ? 181u : 180u);
    ASSERT_EQ(s.range_unit_mm, 1);
  }
  o.scanner.mode = AngularMode::kOneDegree;
  o.scanner.range_unit_mm = 10;
  o.seconds = 1;
  const auto one = simulate_capture(o);
  for (const ScanRecord& s : one.log.scans) {
    ASSERT_EQ(s.interleave, 0);
    ASSERT_EQ(s.ranges.size(), 181u);
    ASSERT_EQ(s.range_unit_mm, 10);
  }
  EXPECT_EQ(one.log.header.mode, AngularMode::kOneDegree);
}

// sec. 3.3.2: each scan has one encoder sample, taken at its sync pulse; the truth's pairing
// names it.
TEST(Simulator, TruthPairingMatchesEncoderVoltages) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SimulationOptions o = empty_options(seed, 6);
    o.scanner.drop_probability = 0.01;
    const auto cap = simulate_capture(o);
    const auto& log = cap.log;
    const auto& n = o.nodder;
    ASSERT_GT(log.scans.size(), 400u);
    // The encoder starts 50 ms early, so the first scan pairs with a later sample.
    EXPECT_GE(cap.truth.pairing_offset_scans, 1);
    EXPECT_LE(cap.truth.pairing_offset_scans, 6);
    const double tol = 5 * n.voltage_noise_v + n.adc_lsb_v;
    double err_right = 0, err_wrong = 0;
    std::size_t count = 0;
    for (const ScanRecord& s : log.scans) {
      const long e =
          static_cast<long>(s.scan_id - cap.truth.first_scan_id) + cap.truth.pairing_offset_scans;
      if (e < 1 || e + 1 >= static_cast<long>(log.encoder.size())) continue;
      const double v_true = expected_voltage(n, revolution_start(cap, o, s.scan_id));
      ASSERT_NEAR(log.encoder[e].voltage, v_true, tol) << "scan " << s.scan_id;
      err_right += std::abs(log.encoder[e].voltage - v_true);
      err_wrong += std::abs(log.encoder[e + 1].voltage - v_true);
      ++count;
    }
    EXPECT_GT(count, 400u);
    EXPECT_GT(err_wrong, 20 * err_right);
  }
  // Encoder logging starting after the laser's: the first scan's sample is not in the log.
  SimulationOptions late = empty_options(9, 3);
  late.timing.encoder_lead_s = -0.05;
  const auto cap = simulate_capture(late);
  EXPECT_LE(cap.truth.pairing_offset_scans, -1);
  const double v0 = expected_voltage(
      late.nodder,
      revolution_start(cap, late, cap.log.scans[0].scan_id - cap.truth.pairing_offset_scans));
  EXPECT_NEAR(cap.log.encoder[0].voltage, v0,
              5 * late.nodder.voltage_noise_v + late.nodder.adc_lsb_v);
}

TEST(Simulator, HostTimesOrderedNonNegativeAndConsistentWithOffset) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    for (double offset : {0.027, -0.02, 0.0}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " offset " + std::to_string(offset));
      SimulationOptions o = empty_options(seed, 10);
      o.timing.timing_offset_s = offset;
      o.first_scan_id = 1000 + static_cast<std::uint32_t>(seed);
      const auto cap = simulate_capture(o);
      const auto& log = cap.log;
      ASSERT_FALSE(log.scans.empty());
      ASSERT_FALSE(log.encoder.empty());
      for (std::size_t i = 0; i < log.scans.size(); ++i) {
        ASSERT_GE(log.scans[i].host_time_ns, 0);
        if (i) {
          ASSERT_GT(log.scans[i].host_time_ns, log.scans[i - 1].host_time_ns);
        }
        if (i) {
          ASSERT_GT(log.scans[i].scan_id, log.scans[i - 1].scan_id);
        }
      }
      for (std::size_t i = 0; i < log.encoder.size(); ++i) {
        ASSERT_GE(log.encoder[i].host_time_ns, 0);
        if (i) {
          ASSERT_GT(log.encoder[i].host_time_ns, log.encoder[i - 1].host_time_ns);
        }
      }
      // The log starts at about host time 0 and covers `seconds`.
      const double first = 1e-9 * static_cast<double>(std::min(log.scans.front().host_time_ns,
                                                               log.encoder.front().host_time_ns));
      EXPECT_LT(first, 0.03);
      EXPECT_NEAR(1e-9 * static_cast<double>(log.scans.back().host_time_ns -
                                             log.scans.front().host_time_ns),
                  10, 0.05);
      // Against the revolution starts: latency plus non-negative jitter of the right mean.
      const double latency_l = o.timing.encoder_latency_s + offset;
      double jl = 0, je = 0, diff = 0;
      std::size_t pairs = 0;
      for (const ScanRecord& s : log.scans) {
        const double t_k = revolution_start(cap, o, s.scan_id);
        const double j = 1e-9 * static_cast<double>(s.host_time_ns) - t_k - latency_l;
        ASSERT_GE(j, -1e-9);
        jl += j;
        const long e =
            static_cast<long>(s.scan_id - cap.truth.first_scan_id) + cap.truth.pairing_offset_scans;
        if (e < 0 || e >= static_cast<long>(log.encoder.size())) continue;
        const double ta = 1e-9 * static_cast<double>(log.encoder[e].host_time_ns);
        const double je_k = ta - t_k - o.timing.encoder_latency_s;
        ASSERT_GE(je_k, -1e-9);
        je += je_k;
        diff += 1e-9 * static_cast<double>(s.host_time_ns - log.encoder[e].host_time_ns);
        ++pairs;
      }
      jl /= static_cast<double>(log.scans.size());
      je /= static_cast<double>(pairs);
      diff /= static_cast<double>(pairs);
      EXPECT_NEAR(jl, o.timing.laser_jitter_mean_s, 0.0006);
      EXPECT_NEAR(je, o.timing.encoder_jitter_mean_s, 0.0005);
      EXPECT_NEAR(diff, offset + o.timing.laser_jitter_mean_s - o.timing.encoder_jitter_mean_s,
                  0.0007);
      EXPECT_EQ(cap.truth.timing_offset_s, offset);
    }
  }
}

TEST(Simulator, DroppedScansMatchProbability) {
  for (std::uint64_t seed : {21u, 22u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SimulationOptions o = empty_options(seed, 60);
    o.scanner.drop_probability = 0.05;
    const auto cap = simulate_capture(o);
    const auto& scans = cap.log.scans;
    std::size_t gaps = 0;
    for (std::size_t i = 1; i < scans.size(); ++i)
      gaps += scans[i].scan_id - scans[i - 1].scan_id - 1;
    EXPECT_EQ(gaps, cap.truth.dropped_scans);
    const double produced = static_cast<double>(scans.back().scan_id - scans.front().scan_id + 1);
    const double p = static_cast<double>(gaps) / produced;
    const double sd = std::sqrt(0.05 * 0.95 / produced);
    EXPECT_NEAR(p, 0.05, 4 * sd);
    EXPECT_EQ(scans.front().scan_id, cap.truth.first_scan_id);
  }
  SimulationOptions none = empty_options(23, 20);
  none.scanner.drop_probability = 0;
  EXPECT_EQ(simulate_capture(none).truth.dropped_scans, 0u);
}

TEST(Simulator, RangeNoiseMatchesSigma) {
  const auto& cap = room_capture();
  const auto& tp = cap.points;
  std::map<std::uint32_t, const ScanRecord*> by_id;
  for (const auto& s : cap.log.scans) by_id[s.scan_id] = &s;
  double sum = 0, sum2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < tp.scan_id.size(); ++i) {
    if (tp.mixed[i]) continue;
    const double r = by_id.at(tp.scan_id[i])->range_m(tp.beam[i]) - tp.true_range_m[i];
    sum += r;
    sum2 += r * r;
    ++n;
  }
  ASSERT_GT(n, 50000u);
  const double mean = sum / static_cast<double>(n);
  const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
  const double expect = std::sqrt(0.015 * 0.015 + 1e-6 / 12);  // noise and 1 mm rounding
  EXPECT_NEAR(sd, expect, 0.02 * expect);
  EXPECT_NEAR(mean, 0, 4 * expect / std::sqrt(static_cast<double>(n)));
  EXPECT_EQ(cap.truth.range_sigma_m, 0.015);

  SimulationOptions quiet = room_options(8, 1);
  quiet.scanner.range_sigma_m = 0;
  const auto q = simulate_capture(quiet);
  std::map<std::uint32_t, const ScanRecord*> qid;
  for (const auto& s : q.log.scans) qid[s.scan_id] = &s;
  for (std::size_t i = 0; i < q.points.scan_id.size(); ++i)
    ASSERT_NEAR(qid.at(q.points.scan_id[i])->range_m(q.points.beam[i]), q.points.true_range_m[i],
                0.0005 + 1e-12);
}

// The truth's points, in the vehicle frame of a stationary capture: on the scene's surfaces,
// at the elevation the nod had at each beam's time (sec. 3.3.3).
TEST(Simulator, TruePointsLieOnSurfacesAtTheBeamsElevation) {
  const SimulationOptions o = room_options(7);
  const auto& cap = room_capture();
  const auto& tp = cap.points;
  ASSERT_EQ(tp.points.size(), tp.scan_id.size());
  ASSERT_EQ(tp.origins.size(), tp.scan_id.size());
  ASSERT_EQ(tp.times_s.size(), tp.scan_id.size());
  ASSERT_EQ(tp.true_range_m.size(), tp.scan_id.size());
  std::size_t logged_returns = 0;
  for (const auto& s : cap.log.scans)
    for (auto r : s.ranges) logged_returns += r != kNoReturn;
  EXPECT_EQ(tp.points.size(), logged_returns);
  std::map<std::uint32_t, std::uint8_t> interleave;
  for (const auto& s : cap.log.scans) interleave[s.scan_id] = s.interleave;
  const Isometry3 T_nv = o.T_vehicle_nodder.inverse();
  for (std::size_t i = 0; i < tp.points.size(); ++i) {
    ASSERT_TRUE(tp.origins[i].isApprox(Vec3(0, 0, 0.6), 1e-12));
    const Vec3 d = (tp.points[i] - tp.origins[i]) / tp.true_range_m[i];
    ASSERT_NEAR(d.norm(), 1, 1e-9);
    // Timing within the sweep and the elevation at that instant.
    const double theta_deg = 0.25 * interleave.at(tp.scan_id[i]) + tp.beam[i];
    const double t_k = revolution_start(cap, o, tp.scan_id[i]);
    ASSERT_NEAR(tp.times_s[i], t_k + theta_deg / (360 * 75), 1e-9);
    const Vec3 pn = T_nv * tp.points[i];
    const double expect_gamma = o.nodder.elevation_deg(tp.times_s[i]);
    const double h = std::hypot(pn.y(), pn.z());
    if (h > 0.05) {
      ASSERT_NEAR(std::atan2(pn.z(), pn.y()) / kDeg, expect_gamma, 1e-6) << i;
    }
    ASSERT_NEAR(std::atan2(h, pn.x()) / kDeg, theta_deg, 1e-6);
    if (!tp.mixed[i]) {
      const auto t = raycast(o.scene, tp.origins[i], d, 40);
      ASSERT_TRUE(t);
      ASSERT_NEAR(*t, tp.true_range_m[i], 1e-6) << "point " << i;
    }
  }
}

// Fig. 4.9: a beam footprint across a depth step returns a range between the two surfaces.
TEST(Simulator, MixedReturnsAtDepthDiscontinuities) {
  const auto& cap = room_capture();
  const auto& tp = cap.points;
  const std::size_t mixed = std::count(tp.mixed.begin(), tp.mixed.end(), 1);
  EXPECT_EQ(mixed, cap.truth.mixed_returns);
  EXPECT_GT(mixed, 100u);
  EXPECT_LT(mixed, tp.points.size() / 20);
  // Next to a mixed return, the surface's range jumps: its neighbours in the scan differ.
  std::map<std::pair<std::uint32_t, int>, double> range;
  for (std::size_t i = 0; i < tp.scan_id.size(); ++i)
    range[{tp.scan_id[i], tp.beam[i]}] = tp.true_range_m[i];
  const Scene& scene = builtin_scene("room");
  std::size_t at_step = 0;
  for (std::size_t i = 0; i < tp.scan_id.size(); ++i) {
    if (!tp.mixed[i]) continue;
    const auto a = range.find({tp.scan_id[i], tp.beam[i] - 1});
    const auto b = range.find({tp.scan_id[i], tp.beam[i] + 1});
    const Vec3 d = (tp.points[i] - tp.origins[i]).normalized();
    const double surface = raycast(scene, tp.origins[i], d, 32).value_or(32);
    bool step = a == range.end() || b == range.end();
    if (a != range.end()) step = step || std::abs(a->second - surface) > 0.3;
    if (b != range.end()) step = step || std::abs(b->second - surface) > 0.3;
    at_step += step;
  }
  EXPECT_GT(static_cast<double>(at_step), 0.9 * static_cast<double>(mixed));

  SimulationOptions off = room_options(7, 1);
  off.scanner.mixed_threshold_m = 1e9;
  EXPECT_EQ(simulate_capture(off).truth.mixed_returns, 0u);
  off.scanner.mixed_threshold_m = 0.3;
  off.scanner.beam_width_deg = 0;
  EXPECT_EQ(simulate_capture(off).truth.mixed_returns, 0u);
}

TEST(Simulator, MovingPlatformPointsInWorldFrame) {
  SimulationOptions o;
  o.scene = builtin_scene("street");
  o.seconds = 3;
  o.seed = 31;
  Trajectory tr;
  for (double t = -1; t <= 5; t += 0.5) {
    tr.times_s.push_back(t);
    tr.T_world_vehicle.push_back(Isometry3(Eigen::Translation3d(0, 5 * t, 0)));
  }
  o.trajectory = tr;
  const auto cap = simulate_capture(o);
  const auto& tp = cap.points;
  ASSERT_GT(tp.points.size(), 10000u);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < tp.points.size(); i += 7) {
    ASSERT_NEAR(tp.origins[i].y(), 5 * tp.times_s[i], 1e-6);
    ASSERT_NEAR(tp.origins[i].z(), 0.6, 1e-9);
    if (tp.mixed[i]) continue;
    const Vec3 d = (tp.points[i] - tp.origins[i]) / tp.true_range_m[i];
    const auto t = raycast(o.scene, tp.origins[i], d, 40);
    ASSERT_TRUE(t);
    ASSERT_NEAR(*t, tp.true_range_m[i], 1e-6);
    ++checked;
  }
  EXPECT_GT(checked, 1000u);
  ASSERT_EQ(cap.poses.times_s.size(), cap.poses.T_world_vehicle.size());
  for (std::size_t k = 0; k < cap.poses.times_s.size(); ++k)
    ASSERT_NEAR(cap.poses.T_world_vehicle[k].translation().y(), 5 * cap.poses.times_s[k], 1e-6);
  EXPECT_EQ(cap.truth.scene, "street");
}

TEST(Simulator, TenSecondRoomCaptureIsFast) {
  const SimulationOptions o = room_options(42, 10);
  const auto start = std::chrono::steady_clock::now();
  const auto cap = simulate_capture(o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[ info ] 10 s room capture: " << cap.log.scans.size() << " scans, "
            << cap.points.points.size() << " returns in " << s << " s\n";
  ::testing::Test::RecordProperty("room_capture_10s_seconds", std::to_string(s));
  EXPECT_LT(s, 3.0);  // typically a small fraction of that; generous for loaded machines
}

}  // namespace
}  // namespace chronoscan::laser
