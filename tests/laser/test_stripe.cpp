// The stripe helpers shared by both calibrations: Algorithm 1's signed area against the
// shoelace formula, the encoder interpolation, the nod's turning points on simulated
// captures, and the mid-beam selection against a brute-force oracle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/stripe.hpp"
#include "chronoscan/laser/timing_calibration.hpp"

namespace chronoscan::laser {
namespace {

constexpr double kDeg = M_PI / 180.0;

double shoelace(const std::vector<double>& x, const std::vector<double>& y) {
  double a = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const std::size_t j = (i + 1) % x.size();
    a += x[i] * y[j] - x[j] * y[i];
  }
  return 0.5 * a;
}

/// A random simple polygon, star-shaped about (cy, cz), counter-clockwise.
void star_polygon(std::mt19937_64& rng, std::size_t count, std::vector<double>& y,
                  std::vector<double>& z) {
  // Angles in order with gaps under pi, so the centre is inside: simple and CCW.
  std::uniform_real_distribution<double> jitter(0, 0.45), radius(0.2, 5), centre(-20, 20);
  std::vector<double> a(count);
  for (std::size_t i = 0; i < count; ++i)
    a[i] = (static_cast<double>(i) + jitter(rng)) * 2 * M_PI / static_cast<double>(count);
  const double cy = centre(rng), cz = centre(rng);
  y.resize(count);
  z.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double r = radius(rng);
    y[i] = cy + r * std::cos(a[i]);
    z[i] = cz + r * std::sin(a[i]);
  }
}

TEST(SignedCurveArea, EqualsShoelaceOnClosedPolygons) {
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const std::size_t count = 3 + seed % 40;
    std::vector<double> y, z;
    star_polygon(rng, count, y, z);
    const double expect = shoelace(y, z);
    ASSERT_GT(expect, 0);  // counter-clockwise in (y, z)
    // Algorithm 1 takes the curve as a polyline: closed by repeating the first point.
    std::vector<double> yc = y, zc = z;
    yc.push_back(y.front());
    zc.push_back(z.front());
    const double area = signed_curve_area(yc, zc);
    EXPECT_NEAR(area, expect, 1e-9 * (1 + std::abs(expect)));
    EXPECT_GT(area, 0);
    // Reversed traversal: the same area, the other sign.
    std::reverse(yc.begin(), yc.end());
    std::reverse(zc.begin(), zc.end());
    EXPECT_NEAR(signed_curve_area(yc, zc), -expect, 1e-9 * (1 + std::abs(expect)));
    // A closed curve's area does not depend on where it starts, nor on where it lies.
    std::vector<double> ys(count + 1), zs(count + 1);
    const std::size_t s = static_cast<std::size_t>(rng() % count);
    for (std::size_t i = 0; i <= count; ++i) {
      ys[i] = y[(s + i) % count] + 7.5;
      zs[i] = z[(s + i) % count] - 3.25;
    }
    EXPECT_NEAR(signed_curve_area(ys, zs), expect, 1e-9 * (1 + std::abs(expect)));
  }
}

// Self-intersecting closed curves (a wrong pairing's figure of eight): the formula is the
// shoelace sum whatever the shape, so lobes of opposite orientation cancel.
TEST(SignedCurveArea, SelfIntersectingCurvesAndFigureEight) {
  for (std::uint64_t seed = 400; seed < 500; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-10, 10);
    const std::size_t count = 3 + seed % 30;
    std::vector<double> y(count), z(count);
    for (std::size_t i = 0; i < count; ++i) {
      y[i] = u(rng);
      z[i] = u(rng);
    }
    const double expect = shoelace(y, z);
    y.push_back(y.front());
    z.push_back(z.front());
    EXPECT_NEAR(signed_curve_area(y, z), expect, 1e-9 * (1 + std::abs(expect)));
  }
  // A figure of eight of two equal unit squares traversed in opposite senses: zero.
  const std::vector<double> y = {0, 1, 1, 2, 2, 1, 1, 0, 0};
  const std::vector<double> z = {0, 0, 1, 1, 0, 0, 1, 1, 0};
  // Lobe 1 (0..1): (0,0)->(1,0)->(1,1)->(0,1): counter-clockwise, +1. Lobe 2 (1..2):
  // (1,1)->(2,1)->(2,0)->(1,0): clockwise, -1.
  EXPECT_NEAR(signed_curve_area(y, z), 0, 1e-15);
  // The unit square on its own, both ways; and an open stretch: the area between the
  // polyline and the z axis (a vertical segment at y = 1 from z = 0 to 2: 2).
  EXPECT_DOUBLE_EQ(signed_curve_area({0, 1, 1, 0, 0}, {0, 0, 1, 1, 0}), 1);
  EXPECT_DOUBLE_EQ(signed_curve_area({0, 0, 1, 1, 0}, {0, 1, 1, 0, 0}), -1);
  EXPECT_DOUBLE_EQ(signed_curve_area({1, 1}, {0, 2}), 2);
  EXPECT_DOUBLE_EQ(signed_curve_area({1, 3}, {0, 2}), 4);
  EXPECT_EQ(signed_curve_area({}, {}), 0);
  EXPECT_EQ(signed_curve_area({1}, {1}), 0);
}

TEST(InterpolateElevation, PassesThroughSamplesAndClamps) {
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-30, 45);
    const std::size_t count = 1 + seed % 20;
    std::vector<double> e(count);
    for (auto& v : e) v = u(rng);
    for (std::size_t i = 0; i < count; ++i)
      EXPECT_DOUBLE_EQ(interpolate_elevation(e, static_cast<double>(i)), e[i]) << "k " << i;
    for (double k : {-0.5, -1.0, -1e9, -1e-12}) EXPECT_EQ(interpolate_elevation(e, k), e.front());
    const double last = static_cast<double>(count - 1);
    for (double k : {last + 1e-9, last + 0.5, last + 1e9})
      EXPECT_EQ(interpolate_elevation(e, k), e.back());
    // Between two samples a Catmull-Rom segment stays within reach of its neighbours.
    for (std::size_t i = 0; i + 1 < count; ++i) {
      const double v = interpolate_elevation(e, static_cast<double>(i) + 0.5);
      EXPECT_TRUE(std::isfinite(v));
      EXPECT_LE(std::abs(v), 2 * 75);
    }
  }
  EXPECT_THROW(interpolate_elevation({}, 0), std::invalid_argument);
  EXPECT_EQ(interpolate_elevation({3.5}, 0.7), 3.5);
}

TEST(InterpolateElevation, ReproducesLinearDataInTheInterior) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const double a = std::uniform_real_distribution<double>(-30, 30)(rng);
    const double b = std::uniform_real_distribution<double>(-3, 3)(rng);
    const std::size_t count = 4 + seed % 30;
    std::vector<double> e(count);
    for (std::size_t i = 0; i < count; ++i) e[i] = a + b * static_cast<double>(i);
    std::uniform_real_distribution<double> k_of(1.0, static_cast<double>(count - 2));
    for (int j = 0; j < 200; ++j) {
      const double k = k_of(rng);
      ASSERT_NEAR(interpolate_elevation(e, k), a + b * k, 1e-12) << "k " << k;
    }
  }
}

// The end segments ([0, 1] and [n-2, n-1]) reproduce linear data as well (the missing
// neighbour is extrapolated linearly; a copy of the end sample would halve the end tangent).
TEST(InterpolateElevation, ReproducesLinearDataInTheEndSegments) {
  const std::vector<double> e = {0, 1, 2, 3};
  EXPECT_NEAR(interpolate_elevation(e, 0.5), 0.5, 1e-12);
  EXPECT_NEAR(interpolate_elevation(e, 2.5), 2.5, 1e-12);
}

TEST(InterpolateElevation, SinusoidFarBetterThanLinear) {
  // The nod sampled at the mirror rate: 35 deg amplitude, 20 to 120 samples per period.
  for (double per : {20.0, 37.3, 90.0, 91.7, 120.0}) {
    SCOPED_TRACE("samples per period " + std::to_string(per));
    const double amp = 35, mid = 9, phase = 0.3;
    auto f = [&](double k) { return mid - amp * std::cos(2 * M_PI * k / per + phase); };
    const std::size_t count = static_cast<std::size_t>(3 * per);
    std::vector<double> e(count);
    for (std::size_t i = 0; i < count; ++i) e[i] = f(static_cast<double>(i));
    double err_cubic = 0, err_linear = 0;
    for (double k = 1; k <= static_cast<double>(count - 2); k += 0.01) {
      const std::size_t i = static_cast<std::size_t>(k);
      const double w = k - static_cast<double>(i);
      const double lin = e[i] + w * (e[i + 1] - e[i]);
      err_cubic = std::max(err_cubic, std::abs(interpolate_elevation(e, k) - f(k)));
      err_linear = std::max(err_linear, std::abs(lin - f(k)));
    }
    // Linear: amp h^2 / 8 with h = 2 pi / per. Catmull-Rom: third order, a fraction of it.
    const double h = 2 * M_PI / per;
    EXPECT_NEAR(err_linear, amp * h * h / 8, 0.05 * amp * h * h / 8);
    EXPECT_LT(err_cubic, 0.5 * h * err_linear);
    EXPECT_LT(err_cubic, 0.05 * err_linear);
  }
}

SimulationOptions encoder_only(std::uint64_t seed, double seconds, double period_s) {
  SimulationOptions o;
  o.scene.name = "empty";
  o.seconds = seconds;
  o.seed = seed;
  o.nodder.period_s = period_s;
  return o;
}

TEST(FindTurningPoints, SimulatedNodsAlternateWithThePeriodAndLimits) {
  for (int k = 0; k < 8; ++k) {
    const std::uint64_t seed = 31 + static_cast<std::uint64_t>(k);
    SCOPED_TRACE("seed " + std::to_string(seed) + " k " + std::to_string(k));
    SimulationOptions o = encoder_only(seed, 10, 1.2 * (1 + 0.01 * (k - 3)));
    o.nodder.phase = 0.13 * k;
    o.nodder.asymmetry = 0.05 * (k % 4);
    o.nodder.encoder_v_min = 0.4 + 0.05 * k;
    o.nodder.encoder_v_max = 4.6 - 0.03 * k;
    if (k == 5) o.nodder.voltage_noise_v = 0.001;
    const SimulatedCapture cap = simulate_capture(o);
    const TurningPoints tp = find_turning_points(cap.log);
    ASSERT_EQ(tp.maxima.size(), tp.max_voltage.size());
    ASSERT_EQ(tp.minima.size(), tp.min_voltage.size());
    // 10 s of a ~1.2 s nod: 7 or 8 of each.
    EXPECT_GE(tp.maxima.size(), 7u);
    EXPECT_GE(tp.minima.size(), 7u);
    EXPECT_LE(tp.maxima.size(), 9u);
    // Alternation: merge them by index; the kinds must alternate.
    std::vector<std::pair<std::size_t, int>> all;
    for (std::size_t i : tp.maxima) all.emplace_back(i, +1);
    for (std::size_t i : tp.minima) all.emplace_back(i, -1);
    std::sort(all.begin(), all.end());
    for (std::size_t i = 1; i < all.size(); ++i) {
      ASSERT_NE(all[i].second, all[i - 1].second) << "at encoder index " << all[i].first;
      ASSERT_GT(all[i].first, all[i - 1].first);
    }
    const double per_samples = o.nodder.period_s * o.scanner.mirror_hz;
    EXPECT_NEAR(tp.period_samples, per_samples, 1.0);
    // Each maximum is at a top of the true nod: its sample time is within two samples of
    // a top, and its voltage within 2 mV of encoder_v_max.
    const double tol_v = 0.002;
    for (std::size_t i = 0; i < tp.maxima.size(); ++i) {
      SCOPED_TRACE("maximum " + std::to_string(i));
      EXPECT_NEAR(tp.max_voltage[i], o.nodder.encoder_v_max, tol_v);
      EXPECT_GT(cap.log.encoder[tp.maxima[i]].voltage, o.nodder.encoder_v_max - 0.02);
    }
    for (std::size_t i = 0; i < tp.minima.size(); ++i) {
      SCOPED_TRACE("minimum " + std::to_string(i));
      EXPECT_NEAR(tp.min_voltage[i], o.nodder.encoder_v_min, tol_v);
      EXPECT_LT(cap.log.encoder[tp.minima[i]].voltage, o.nodder.encoder_v_min + 0.02);
    }
    // Spacings: every max-to-max and min-to-min gap is within a few samples of a period.
    for (std::size_t i = 1; i < tp.maxima.size(); ++i)
      EXPECT_NEAR(static_cast<double>(tp.maxima[i] - tp.maxima[i - 1]), per_samples, 3);
    for (std::size_t i = 1; i < tp.minima.size(); ++i)
      EXPECT_NEAR(static_cast<double>(tp.minima[i] - tp.minima[i - 1]), per_samples, 3);
  }
}

TEST(FindTurningPoints, DegenerateStreams) {
  RawLog log;
  EXPECT_TRUE(find_turning_points(log).maxima.empty());
  for (int i = 0; i < 100; ++i) log.encoder.push_back({i * 13'333'333LL, 2.5});
  const TurningPoints flat = find_turning_points(log);
  EXPECT_TRUE(flat.maxima.empty());
  EXPECT_TRUE(flat.minima.empty());
  EXPECT_EQ(flat.period_samples, 0);
  // Under one nod: at most one extremum of each kind, no period.
  const SimulatedCapture cap = simulate_capture(encoder_only(3, 1.0, 1.2));
  const TurningPoints one = find_turning_points(cap.log);
  EXPECT_LE(one.maxima.size(), 1u);
  EXPECT_LE(one.minima.size(), 1u);
  EXPECT_EQ(one.period_samples, 0);
}

/// A scan with the given beams' ranges (all others a 5 m return).
ScanRecord make_scan(std::uint32_t id, AngularMode mode, std::uint8_t interleave,
                     std::uint8_t unit_mm = 1) {
  ScanRecord s;
  s.scan_id = id;
  s.host_time_ns = 1'000'000LL * id;
  s.mode = mode;
  s.interleave = interleave;
  s.range_unit_mm = unit_mm;
  s.ranges.assign(expected_beam_count(mode, interleave),
                  static_cast<std::uint16_t>(5000 / unit_mm));
  return s;
}

TEST(ExtractStripe, QuarterInterleavesByTolerance) {
  RawLog log;
  for (std::uint8_t il = 0; il < 4; ++il)
    log.scans.push_back(make_scan(100 + il, AngularMode::kQuarterInterleaved, il));
  // Nearest beams to 90 degrees: 90 (il 0), 90.25 (il 1), 89.5 or 90.5 (il 2), 89.75 (il 3).
  auto stripe = [&](double tol) {
    StripeOptions o;
    o.tolerance_deg = tol;
    return extract_stripe(log, o);
  };
  {
    const auto s = stripe(0.1);
    ASSERT_EQ(s.size(), 1u);
    EXPECT_EQ(s[0].scan, 0u);
    EXPECT_NEAR(s[0].theta_rad, 90 * kDeg, 1e-12);
    EXPECT_NEAR(s[0].sweep_fraction, 0.25, 1e-12);
    EXPECT_EQ(s[0].scan_number, 0);
    EXPECT_NEAR(s[0].range_m, 5, 1e-12);
  }
  {
    const auto s = stripe(0.3);
    ASSERT_EQ(s.size(), 3u);
    EXPECT_EQ(s[0].scan, 0u);
    EXPECT_EQ(s[1].scan, 1u);
    EXPECT_EQ(s[2].scan, 3u);
    EXPECT_NEAR(s[1].theta_rad, 90.25 * kDeg, 1e-12);
    EXPECT_NEAR(s[2].theta_rad, 89.75 * kDeg, 1e-12);
    EXPECT_EQ(s[2].scan_number, 3);
    EXPECT_NEAR(s[2].sweep_fraction, 89.75 / 360, 1e-12);
  }
  {
    const auto s = stripe(0.5);
    ASSERT_EQ(s.size(), 4u);
    EXPECT_NEAR(std::abs(s[2].theta_rad / kDeg - 90), 0.5, 1e-9);
  }
  // kNoReturn at the chosen beam drops the scan even when a neighbour has a return.
  log.scans[0].ranges[90] = kNoReturn;
  {
    const auto s = stripe(0.3);
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0].scan, 1u);
  }
}

TEST(ExtractStripe, MatchesBruteForceOracle) {
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const AngularMode mode = seed % 2 ? AngularMode::kQuarterInterleaved : AngularMode::kOneDegree;
    const std::uint8_t unit = seed % 3 == 0 ? 10 : 1;
    RawLog log;
    std::uint32_t id = 7000 + static_cast<std::uint32_t>(seed);
    std::uniform_real_distribution<double> range_m(0, 40);
    for (int s = 0; s < 120; ++s) {
      id += 1 + (rng() % 10 == 0 ? 2 : 0);  // lost scans leave gaps
      const std::uint8_t il =
          mode == AngularMode::kQuarterInterleaved ? static_cast<std::uint8_t>(id % 4) : 0;
      ScanRecord sc = make_scan(id, mode, il, unit);
      for (auto& r : sc.ranges) {
        const double m = range_m(rng);
        r = rng() % 8 == 0 ? kNoReturn
                           : static_cast<std::uint16_t>(std::max(1.0, std::round(m * 1000 / unit)));
      }
      log.scans.push_back(std::move(sc));
    }
    StripeOptions o;
    o.beam_deg = std::uniform_real_distribution<double>(5, 175)(rng);  // no ties at random
    o.tolerance_deg = std::uniform_real_distribution<double>(0.05, 0.8)(rng);
    o.min_range_m = std::uniform_real_distribution<double>(0.1, 3)(rng);
    o.max_range_m = std::uniform_real_distribution<double>(20, 35)(rng);
    const std::vector<StripeSample> got = extract_stripe(log, o);
    // Oracle: the nearest beam of every scan, if within tolerance and a usable range.
    std::vector<StripeSample> expect;
    for (std::size_t s = 0; s < log.scans.size(); ++s) {
      const ScanRecord& sc = log.scans[s];
      std::size_t best = 0;
      double best_d = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < sc.ranges.size(); ++i) {
        const double d = std::abs(sc.start_angle_deg() + static_cast<double>(i) - o.beam_deg);
        if (d < best_d) {
          best_d = d;
          best = i;
        }
      }
      if (best_d > o.tolerance_deg) continue;
      if (sc.ranges[best] == kNoReturn) continue;
      const double r = sc.range_m(best);
      if (r < o.min_range_m || r > o.max_range_m) continue;
      StripeSample p;
      p.scan = s;
      p.scan_number = static_cast<double>(sc.scan_id - log.scans.front().scan_id);
      p.range_m = r;
      p.theta_rad = (sc.start_angle_deg() + static_cast<double>(best)) * kDeg;
      p.sweep_fraction = (sc.start_angle_deg() + static_cast<double>(best)) / 360;
      expect.push_back(p);
    }
    ASSERT_EQ(got.size(), expect.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].scan, expect[i].scan);
      EXPECT_EQ(got[i].scan_number, expect[i].scan_number);
      EXPECT_DOUBLE_EQ(got[i].range_m, expect[i].range_m);
      EXPECT_NEAR(got[i].theta_rad, expect[i].theta_rad, 1e-12);
      EXPECT_NEAR(got[i].sweep_fraction, expect[i].sweep_fraction, 1e-12);
      EXPECT_LE(std::abs(got[i].theta_rad / kDeg - o.beam_deg), o.tolerance_deg + 1e-9);
      EXPECT_NE(log.scans[got[i].scan].ranges[static_cast<std::size_t>(std::lround(
                    got[i].theta_rad / kDeg - log.scans[got[i].scan].start_angle_deg()))],
                kNoReturn);
    }
  }
  EXPECT_TRUE(extract_stripe(RawLog{}).empty());
}

// On a simulated room capture: the stripe is the beam straight ahead of every scan whose
// return is in range, and its ranges are those of the logged beam.
TEST(ExtractStripe, SimulatedRoomCapture) {
  SimulationOptions o;
  o.scene = builtin_scene("room");
  o.seconds = 2;
  o.seed = 5;
  const SimulatedCapture cap = simulate_capture(o);
  StripeOptions so;
  so.tolerance_deg = 0.3;
  const auto s = extract_stripe(cap.log, so);
  std::size_t expected = 0;
  for (const ScanRecord& sc : cap.log.scans) expected += sc.interleave != 2;
  EXPECT_EQ(s.size(), expected);  // the room is closed: every beam returns
  for (const StripeSample& p : s) {
    EXPECT_NE(cap.log.scans[p.scan].interleave, 2);
    EXPECT_GT(p.range_m, 1.0);
    EXPECT_LT(p.range_m, 5.0);
  }
}

}  // namespace
}  // namespace chronoscan::laser
