// Mechanical calibration (thesis sec. 3.3.1) against the simulator's truth: Delta and
// gamma_min from room captures with perturbed elevation limits, both methods, with and
// without range noise, user regions against RANSAC, the line residual, and refusals.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::laser {
namespace {

/// Room capture k: limits perturbed from the nominal -26 / +44 degrees, a period that is not
/// a whole number of mirror revolutions.
SimulationOptions room_case(int k, double seconds, double range_sigma_m) {
  SimulationOptions o;
  o.scene = builtin_scene("room");
  o.seconds = seconds;
  o.seed = 200 + static_cast<std::uint64_t>(k);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> d(-1.5, 1.5);
  o.nodder.gamma_min_deg = -26 + d(rng);
  o.nodder.gamma_max_deg = 44 + d(rng);
  o.nodder.period_s = 1.2 * (1 + 0.01 * k);
  o.nodder.phase = 0.21 * k;
  o.scanner.range_sigma_m = range_sigma_m;
  return o;
}

std::string describe(const SimulationOptions& o) {
  return "seed " + std::to_string(o.seed) + " gamma_min " + std::to_string(o.nodder.gamma_min_deg) +
         " gamma_max " + std::to_string(o.nodder.gamma_max_deg) + " period " +
         std::to_string(o.nodder.period_s) + " sigma " + std::to_string(o.scanner.range_sigma_m);
}

double delta_of(const NodderMechanics& m) { return m.gamma_max_deg - m.gamma_min_deg; }

const SimulatedCapture& noise_free_capture(int k) {
  static std::map<int, SimulatedCapture> cache;  // node-based: references stay valid
  auto it = cache.find(k);
  if (it == cache.end()) it = cache.emplace(k, simulate_capture(room_case(k, 8, 0))).first;
  return it->second;
}

/// The RANSAC-proposal result on noise_free_capture(k), per method (shared by two tests).
const MechanicalCalibrationResult& ransac_result(int k, MechanicsMethod method) {
  static std::map<std::pair<int, int>, MechanicalCalibrationResult> cache;
  const std::pair<int, int> key(k, static_cast<int>(method));
  auto it = cache.find(key);
  if (it == cache.end()) {
    const SimulatedCapture& cap = noise_free_capture(k);
    MechanicalCalibrationOptions mo;
    mo.method = method;
    it = cache.emplace(key, calibrate_mechanics(cap.log, cap.truth.pairing_offset_scans, mo)).first;
  }
  return it->second;
}

TEST(CalibrateMechanics, NoiseFreeBothMethodsRecoverTheLimits) {
  const auto started = std::chrono::steady_clock::now();
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    const SimulationOptions o = room_case(k, 8, 0);
    SCOPED_TRACE(describe(o));
    const double delta_true = o.nodder.gamma_max_deg - o.nodder.gamma_min_deg;
    for (MechanicsMethod method : {MechanicsMethod::kStripe, MechanicsMethod::kPlane}) {
      SCOPED_TRACE(method == MechanicsMethod::kStripe ? "stripe" : "plane");
      const MechanicalCalibrationResult& r = ransac_result(k, method);
      ASSERT_TRUE(r.ok) << r.message;
      EXPECT_TRUE(r.mechanics.validate().empty());
      EXPECT_NEAR(delta_of(r.mechanics), delta_true, 0.02);
      EXPECT_NEAR(r.mechanics.gamma_min_deg, o.nodder.gamma_min_deg, 0.02);
      EXPECT_NEAR(r.mechanics.gamma_max_deg, o.nodder.gamma_max_deg, 0.03);
      worst = std::max({worst, std::abs(delta_of(r.mechanics) - delta_true),
                        std::abs(r.mechanics.gamma_min_deg - o.nodder.gamma_min_deg)});
      // The voltages are the encoder's observed extremes.
      EXPECT_NEAR(r.mechanics.encoder_v_min, o.nodder.encoder_v_min, 0.002);
      EXPECT_NEAR(r.mechanics.encoder_v_max, o.nodder.encoder_v_max, 0.002);
      EXPECT_GE(r.wall_points, 10u);
      EXPECT_GE(r.floor_points, 10u);
      EXPECT_LT(r.wall_rms_m, 0.005);  // noise-free: a straight wall
      EXPECT_FALSE(r.cost_curve.empty());
      EXPECT_GT(r.levels, 1);
      // The starting point was off by the perturbation; the floor was tilted by about it.
      EXPECT_GT(std::abs(r.floor_tilt_start_deg), 0.01);
    }
  }
  std::cout << "[ info ] noise-free worst error " << worst << " deg, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()
            << " s\n";
}

// Under 15 mm range noise the plane method's Delta is within its own error bar.
TEST(CalibrateMechanics, PlaneMethodUnderRangeNoise) {
  double worst_delta = 0, worst_gmin = 0;
  for (int k = 4; k < 6; ++k) {
    const SimulationOptions o = room_case(k, 10, 0.015);
    SCOPED_TRACE(describe(o));
    const SimulatedCapture cap = simulate_capture(o);
    MechanicalCalibrationOptions mo;
    mo.method = MechanicsMethod::kPlane;
    const MechanicalCalibrationResult r =
        calibrate_mechanics(cap.log, cap.truth.pairing_offset_scans, mo);
    ASSERT_TRUE(r.ok) << r.message;
    const double delta_true = o.nodder.gamma_max_deg - o.nodder.gamma_min_deg;
    const double err = delta_of(r.mechanics) - delta_true;
    EXPECT_GT(r.delta_sigma_deg, 0);
    EXPECT_LT(r.delta_sigma_deg, 0.05);
    EXPECT_LT(std::abs(err), 4 * r.delta_sigma_deg + 0.02) << "sigma " << r.delta_sigma_deg;
    EXPECT_LT(std::abs(err), 0.1);
    EXPECT_NEAR(r.mechanics.gamma_min_deg, o.nodder.gamma_min_deg, 0.1);
    // The residual along the rays is the range noise (plus 1 mm rounding).
    EXPECT_NEAR(r.wall_rms_m, 0.015, 0.004);
    EXPECT_GT(r.wall_points, 1000u);
    worst_delta = std::max(worst_delta, std::abs(err));
    worst_gmin = std::max(worst_gmin, std::abs(r.mechanics.gamma_min_deg - o.nodder.gamma_min_deg));
  }
  std::cout << "[ info ] 15 mm noise, plane method: worst Delta error " << worst_delta
            << " deg, worst gamma_min error " << worst_gmin << " deg\n";
}

// The thesis's GUI step: the user boxes the wall and the floor in the stripe under the
// starting mechanics. Room (nod-axis frame): floor 0.6 m below the axis, ceiling 2.6 m above,
// the wall ahead at y = 3 + (z + 0.6) tan 3 degrees; the limits are off by up to 1.5
// degrees, which moves the stripe by under 0.1 m at these distances.
TEST(CalibrateMechanics, UserRegionsAgreeWithRansac) {
  for (int k = 0; k < 2; ++k) {
    const SimulationOptions o = room_case(k, 8, 0);
    SCOPED_TRACE(describe(o));
    const SimulatedCapture& cap = noise_free_capture(k);
    for (MechanicsMethod method : {MechanicsMethod::kStripe, MechanicsMethod::kPlane}) {
      SCOPED_TRACE(method == MechanicsMethod::kStripe ? "stripe" : "plane");
      MechanicalCalibrationOptions user;
      user.method = method;
      user.wall = StripeRegion{2.7, 3.5, -0.3, 2.3};
      user.floor = StripeRegion{1.3, 2.6, -0.85, -0.4};
      const MechanicalCalibrationResult& a = ransac_result(k, method);
      const MechanicalCalibrationResult b =
          calibrate_mechanics(cap.log, cap.truth.pairing_offset_scans, user);
      ASSERT_TRUE(a.ok) << a.message;
      ASSERT_TRUE(b.ok) << b.message;
      EXPECT_NEAR(delta_of(b.mechanics), delta_of(a.mechanics), 0.05);
      EXPECT_NEAR(b.mechanics.gamma_min_deg, a.mechanics.gamma_min_deg, 0.05);
      EXPECT_NEAR(delta_of(b.mechanics), o.nodder.gamma_max_deg - o.nodder.gamma_min_deg, 0.05);
      // The user's selections lie inside the regions (the refits only drop points).
      EXPECT_GE(b.wall_selection.size(), 10u);
      EXPECT_GE(b.floor_selection.size(), 10u);
    }
  }
}

TEST(CalibrateMechanics, RegionsThatSelectNothingFail) {
  const SimulatedCapture& cap = noise_free_capture(0);
  MechanicalCalibrationOptions mo;
  mo.method = MechanicsMethod::kStripe;
  mo.wall = StripeRegion{10, 11, 0, 1};  // behind the wall
  const MechanicalCalibrationResult r =
      calibrate_mechanics(cap.log, cap.truth.pairing_offset_scans, mo);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("wall"), std::string::npos) << r.message;
  mo.wall.reset();
  mo.floor = StripeRegion{1.3, 2.6, 5, 6};  // no floor up there
  const MechanicalCalibrationResult f =
      calibrate_mechanics(cap.log, cap.truth.pairing_offset_scans, mo);
  EXPECT_FALSE(f.ok);
  EXPECT_NE(f.message.find("floor"), std::string::npos) << f.message;
}

TEST(CalibrateMechanics, BadStartOrInputFails) {
  const SimulatedCapture& cap = noise_free_capture(0);
  const int p = cap.truth.pairing_offset_scans;
  std::vector<std::pair<std::string, NodderMechanics>> bad;
  NodderMechanics m;
  m.gamma_min_deg = 50;
  bad.emplace_back("gamma_min above gamma_max", m);
  m = {};
  m.gamma_max_deg = m.gamma_min_deg;
  bad.emplace_back("empty range", m);
  m = {};
  m.gamma_min_deg = std::nan("");
  bad.emplace_back("nan", m);
  m = {};
  m.encoder_v_max = m.encoder_v_min;
  bad.emplace_back("equal voltages", m);
  m = {};
  m.gamma_max_deg = INFINITY;
  bad.emplace_back("infinite", m);
  for (const auto& [name, start] : bad) {
    SCOPED_TRACE(name);
    MechanicalCalibrationOptions mo;
    mo.start = start;
    // Invalid options throw std::invalid_argument naming the field (issue 14's error rule).
    EXPECT_THROW(calibrate_mechanics(cap.log, p, mo), std::invalid_argument);
    try {
      calibrate_mechanics(cap.log, p, mo);
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("starting mechanics"), std::string::npos) << e.what();
    }
  }
  // No nod at all in the stream, and a pairing that leaves no scan with encoder samples.
  EXPECT_FALSE(calibrate_mechanics(RawLog{}, 0).ok);
  const MechanicalCalibrationResult far = calibrate_mechanics(cap.log, 100000);
  EXPECT_FALSE(far.ok);
  EXPECT_FALSE(far.message.empty());
}

TEST(LineResidual, CollinearPointsAndHandComputedSets) {
  for (std::uint64_t seed = 1; seed <= 100; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-5, 5);
    const double y0 = u(rng), z0 = u(rng), a = u(rng);
    std::vector<double> y, z;
    for (int i = 0; i < 3 + static_cast<int>(seed % 50); ++i) {
      const double s = u(rng);
      y.push_back(y0 + s * std::cos(a));
      z.push_back(z0 + s * std::sin(a));
    }
    EXPECT_NEAR(line_residual(y, z), 0, 1e-9);
    // Off-line points by known perpendicular offsets d_i, balanced (sum d_i = 0, and
    // uncorrelated with the position along the line), add exactly sum d_i^2.
    std::vector<double> yo, zo;
    double expect = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
      for (double d : {-0.01, 0.01}) {
        yo.push_back(y[i] - d * std::sin(a));
        zo.push_back(z[i] + d * std::cos(a));
        expect += d * d;
      }
    }
    EXPECT_NEAR(line_residual(yo, zo), expect, 1e-9);
  }
  // (-2, 0), (2, 0), (0, 1), (0, -1): the best line is z = 0 with distances 0, 0, 1, 1.
  EXPECT_NEAR(line_residual({-2, 2, 0, 0}, {0, 0, 1, -1}), 2, 1e-12);
  // (0, 0), (1, 1), (2, 2), (1, 0): centroid (1, 0.75); scatter syy = 2, szz = 2.75,
  // syz = 2; smaller eigenvalue 2.375 - sqrt(0.375^2 + 4).
  EXPECT_NEAR(line_residual({0, 1, 2, 1}, {0, 1, 2, 0}), 2.375 - std::sqrt(0.140625 + 4), 1e-12);
  // A unit square's corners: isotropic scatter (syy = szz = 1, syz = 0), so every line
  // through the centre leaves 4 * 0.25 = 1.
  EXPECT_NEAR(line_residual({0, 1, 1, 0}, {0, 0, 1, 1}), 1, 1e-12);
  EXPECT_EQ(line_residual({}, {}), 0);
  EXPECT_EQ(line_residual({3}, {4}), 0);
  EXPECT_NEAR(line_residual({1, 2}, {7, -3}), 0, 1e-12);
}

// Against a brute-force oracle: the minimum over directions of the summed squared
// distances to the line through the centroid.
TEST(LineResidual, MatchesBruteForceOverDirections) {
  for (std::uint64_t seed = 1; seed <= 50; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    const double sy = std::exp(g(rng)), sz = 0.3 * std::exp(g(rng));
    std::vector<double> y, z;
    for (int i = 0; i < 20; ++i) {
      y.push_back(3 + sy * g(rng));
      z.push_back(-1 + sz * g(rng) + 0.5 * y.back());
    }
    double my = 0, mz = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
      my += y[i] / 20;
      mz += z[i] / 20;
    }
    auto sse = [&](double phi) {
      double s = 0;
      for (std::size_t i = 0; i < y.size(); ++i) {
        const double d = (y[i] - my) * std::sin(phi) - (z[i] - mz) * std::cos(phi);
        s += d * d;
      }
      return s;
    };
    double best_phi = 0, best = INFINITY;
    for (int i = 0; i < 3600; ++i) {
      const double phi = M_PI * i / 3600;
      if (sse(phi) < best) {
        best = sse(phi);
        best_phi = phi;
      }
    }
    double lo = best_phi - M_PI / 3600, hi = best_phi + M_PI / 3600;
    for (int it = 0; it < 100; ++it) {
      const double a = lo + (hi - lo) / 3, b = hi - (hi - lo) / 3;
      if (sse(a) < sse(b)) {
        hi = b;
      } else {
        lo = a;
      }
    }
    EXPECT_NEAR(line_residual(y, z), sse(0.5 * (lo + hi)), 1e-9 * (1 + best));
  }
}

}  // namespace
}  // namespace chronoscan::laser
