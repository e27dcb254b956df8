// Roll and pitch from vertical planes (thesis sec. 4.1.1, eqs. 4.3-4.7): the rotation and
// cost against independent computations, Nelder-Mead against brute force on a grid, ground
// truth, the single-direction cases of eq. (4.6), outlier rejection and validate().
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/laser/verticality.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;
using Planes = std::vector<cl::PlaneNormal>;

Eigen::Matrix3d rx(double a) {
  Eigen::Matrix3d m;
  m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return m;
}
Eigen::Matrix3d ry(double a) {
  Eigen::Matrix3d m;
  m << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return m;
}

// Normals of world-vertical planes at the given azimuths, seen from a vehicle with attitude
// R_true = Ry(pitch) Rx(roll): n_v = R_true^T n_world, plus Gaussian noise of noise_deg.
Planes vehicle_normals(const std::vector<double>& azimuths_rad, const cl::Tilt& truth,
                       double noise_deg, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, noise_deg * kDeg);
  std::uniform_real_distribution<double> area(1, 5);
  const Eigen::Matrix3d R_true = ry(truth.pitch_rad) * rx(truth.roll_rad);
  Planes out;
  for (const double a : azimuths_rad) {
    const cl::Vec3 n_world(std::cos(a), std::sin(a), 0);
    const cl::Vec3 n = R_true.transpose() * n_world + cl::Vec3(noise(rng), noise(rng), noise(rng));
    out.push_back({n.normalized(), area(rng)});
  }
  return out;
}

// Azimuths near x and near y (spread +-spread), both signs of each: "both directions".
std::vector<double> mixed_azimuths(int n, double spread_rad, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-spread_rad, spread_rad);
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(i * M_PI / 2 + u(rng));  // x, y, -x, -y, ...
  return out;
}

cl::Tilt random_tilt(double max_deg, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-max_deg * kDeg, max_deg * kDeg);
  const double roll = u(rng);
  return {roll, u(rng)};
}

// The minimum of the cost by brute force: a grid over +-12 degrees, then zoomed grids.
cl::Tilt brute_force(const Planes& planes, double alpha, double lambda) {
  cl::Tilt best;
  double best_cost = std::numeric_limits<double>::infinity();
  double step = 0.2 * kDeg, half = 12 * kDeg;
  cl::Tilt centre;
  for (int round = 0; round < 8; ++round) {
    const int n = static_cast<int>(std::round(half / step));
    for (int i = -n; i <= n; ++i) {
      for (int j = -n; j <= n; ++j) {
        const cl::Tilt t{centre.roll_rad + i * step, centre.pitch_rad + j * step};
        const double c = cl::verticality_cost(planes, t, alpha, lambda);
        if (c < best_cost) best_cost = c, best = t;
      }
    }
    centre = best;
    half = 2 * step;
    step /= 5;
  }
  return best;
}

// The regulariser's share of the cost at `tilt`: lambda w(roll, pitch) of eq. (4.6).
double penalty(const Planes& planes, const cl::Tilt& tilt, double alpha, double lambda) {
  return cl::verticality_cost(planes, tilt, alpha, lambda) -
         cl::verticality_cost(planes, tilt, alpha, 0);
}

cl::VerticalityOptions no_filters(double lambda) {
  cl::VerticalityOptions o;
  o.near_vertical_deg = 90;
  o.outlier_deg = 0;
  o.lambda = lambda;
  return o;
}

}  // namespace

TEST(Verticality, TiltRotationIsRyTimesRx) {
  const cl::Tilt t{0.07, -0.03};
  EXPECT_TRUE(cl::tilt_rotation(t).isApprox(ry(t.pitch_rad) * rx(t.roll_rad), 1e-14));
}

TEST(Verticality, AlphaFollowsEq47) {
  EXPECT_DOUBLE_EQ(cl::regulariser_alpha({}), 0.5);
  EXPECT_NEAR(cl::regulariser_alpha({{{1, 0, 0}, 2}, {{-1, 0, 0}, 1}}), 0.0, 1e-15);
  EXPECT_NEAR(cl::regulariser_alpha({{{0, 1, 0}, 2}, {{0, -1, 0}, 3}}), 1.0, 1e-15);
  EXPECT_NEAR(cl::regulariser_alpha({{{1, 0, 0}, 2}, {{0, 1, 0}, 2}}), 0.5, 1e-15);
  // Area-weighted: A_y / A_x = 3 -> (2/pi) atan(3).
  EXPECT_NEAR(cl::regulariser_alpha({{{1, 0, 0}, 1}, {{0, -1, 0}, 3}}), 2 / M_PI * std::atan(3.0),
              1e-15);
  EXPECT_DOUBLE_EQ(cl::regulariser_alpha({{{0, 0, 1}, 1}}), 0.5);
}

TEST(Verticality, CostMatchesRotatedNormals) {
  std::mt19937 rng(11);
  const Planes planes = vehicle_normals({0.3, 1.9, 3.5}, {0.05, -0.02}, 3, rng);
  const cl::Tilt t{-0.04, 0.06};
  double num = 0, den = 0;
  for (const auto& p : planes) {
    const double z = (cl::tilt_rotation(t) * p.normal).z();
    num += p.area_m2 * z * z;
    den += p.area_m2;
  }
  const double alpha = 0.3, lambda = 0.7;
  const double expected = num / den + lambda * ((1 - alpha) * t.roll_rad * t.roll_rad +
                                                alpha * t.pitch_rad * t.pitch_rad);
  EXPECT_NEAR(cl::verticality_cost(planes, t, alpha, lambda), expected, 1e-15);
}

TEST(Verticality, NelderMeadAgreesWithBruteForce) {
  for (unsigned seed = 1; seed <= 12; ++seed) {
    for (const double lambda : {0.01, 1.0}) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " lambda " + std::to_string(lambda));
      std::mt19937 rng(seed);
      std::uniform_real_distribution<double> az(0, 2 * M_PI);
      std::vector<double> azimuths(3 + seed % 6);
      for (double& a : azimuths) a = az(rng);
      const Planes planes = vehicle_normals(azimuths, random_tilt(5, rng), 2, rng);
      const auto r = cl::estimate_tilt(planes, no_filters(lambda));
      ASSERT_EQ(r.planes_used, planes.size());
      EXPECT_DOUBLE_EQ(r.alpha, cl::regulariser_alpha(planes));
      const cl::Tilt b = brute_force(planes, r.alpha, lambda);
      const double brute_cost = cl::verticality_cost(planes, b, r.alpha, lambda);
      EXPECT_NEAR(r.cost, brute_cost, 1e-12);
      EXPECT_LE(r.cost, brute_cost + 1e-14);
      EXPECT_NEAR(r.tilt.roll_rad, b.roll_rad, 1e-5);
      EXPECT_NEAR(r.tilt.pitch_rad, b.pitch_rad, 1e-5);
    }
  }
}

TEST(Verticality, RecoversExactTruth) {
  // Noise-free vertical planes tilted by R_true = Ry(pitch) Rx(roll): lambda = 0 returns the
  // truth itself (the frame convention), lambda = 0.001 within its shrinkage.
  for (unsigned seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const cl::Tilt truth = random_tilt(5, rng);
    const Planes planes = vehicle_normals(mixed_azimuths(6, 20 * kDeg, rng), truth, 0, rng);
    for (const double lambda : {0.0, 0.001}) {
      cl::VerticalityOptions o;
      o.lambda = lambda;
      const auto r = cl::estimate_tilt(planes, o);
      // Shrinkage couples the axes: bound each by the tilt's size.
      const double tolerance = 1e-8 + 5 * lambda * std::hypot(truth.roll_rad, truth.pitch_rad);
      EXPECT_NEAR(r.tilt.roll_rad, truth.roll_rad, tolerance);
      EXPECT_NEAR(r.tilt.pitch_rad, truth.pitch_rad, tolerance);
    }
  }
}

TEST(Verticality, RecoversNoisyTruthWithSmallLambda) {
  for (unsigned seed = 1; seed <= 30; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const cl::Tilt truth = random_tilt(5, rng);
    // 0.05 degrees of noise per component: about 0.025 degrees (1 sigma) per angle.
    const Planes planes = vehicle_normals(mixed_azimuths(10, 20 * kDeg, rng), truth, 0.05, rng);
    cl::VerticalityOptions o;
    o.lambda = 0.001;
    const auto r = cl::estimate_tilt(planes, o);
    EXPECT_EQ(r.planes_used, 10u);
    EXPECT_EQ(r.planes_rejected, 0u);
    EXPECT_TRUE(r.roll_observable);
    EXPECT_TRUE(r.pitch_observable);
    EXPECT_NEAR(r.tilt.roll_rad, truth.roll_rad, 0.1 * kDeg);
    EXPECT_NEAR(r.tilt.pitch_rad, truth.pitch_rad, 0.1 * kDeg);
    // The default lambda shrinks by at most a few percent (the thesis's 1 by about half).
    const auto d = cl::estimate_tilt(planes);
    EXPECT_NEAR(d.tilt.roll_rad, truth.roll_rad, 0.03 * std::abs(truth.roll_rad) + 0.1 * kDeg);
    EXPECT_NEAR(d.tilt.pitch_rad, truth.pitch_rad, 0.03 * std::abs(truth.pitch_rad) + 0.1 * kDeg);
  }
}

TEST(Verticality, ThesisLambdaHalvesMixedEstimates) {
  // Four walls at x, y, -x, -y of equal area: I = 0.5 per axis, alpha = 0.5, so lambda = 1
  // gives argmin of 0.5 (x - x0)^2 + 0.5 x^2: x0 / 2.
  std::mt19937 rng(3);
  const cl::Tilt truth{2 * kDeg, -3 * kDeg};
  Planes planes = vehicle_normals({0, M_PI / 2, M_PI, 3 * M_PI / 2}, truth, 0, rng);
  for (auto& p : planes) p.area_m2 = 1;
  cl::VerticalityOptions o;
  o.lambda = 1;
  const auto r = cl::estimate_tilt(planes, o);
  EXPECT_NEAR(r.alpha, 0.5, 1e-3);
  EXPECT_NEAR(r.tilt.roll_rad / truth.roll_rad, 0.5, 0.01);
  EXPECT_NEAR(r.tilt.pitch_rad / truth.pitch_rad, 0.5, 0.01);
}

TEST(Verticality, NormalsAlongXLeaveRollUnobservable) {
  // sec. 4.1.1: all normals along x -> roll (about x) changes nothing, alpha ~ 0, and eq.
  // (4.6) penalises roll with weight 1 - alpha ~ 1. Pitch is still recovered.
  for (const double lambda : {0.01, 1.0}) {
    SCOPED_TRACE("lambda " + std::to_string(lambda));
    std::mt19937 rng(5);
    const cl::Tilt truth{3 * kDeg, -4 * kDeg};
    const Planes planes = vehicle_normals({0, M_PI, 0, M_PI, 0}, truth, 0.02, rng);
    cl::VerticalityOptions o;
    o.lambda = lambda;
    const auto r = cl::estimate_tilt(planes, o);
    EXPECT_LT(r.alpha, 0.01);
    EXPECT_NEAR(penalty(planes, {0.1, 0}, r.alpha, lambda), 0.01 * lambda, 1e-4 * lambda);
    EXPECT_NEAR(penalty(planes, {0, 0.1}, r.alpha, lambda), 0, 1e-4 * lambda);
    EXPECT_NEAR(r.tilt.roll_rad, 0, 0.05 * kDeg);
    EXPECT_NEAR(r.tilt.pitch_rad, truth.pitch_rad, 0.05 * kDeg);
    EXPECT_FALSE(r.roll_observable);
    EXPECT_TRUE(r.pitch_observable);
    EXPECT_LT(r.roll_information, 0.001);
    EXPECT_GT(r.pitch_information, 0.99);
  }
}

TEST(Verticality, NormalsAlongYLeavePitchUnobservable) {
  // Walls straight ahead (normals along y, forward): pitch (about y) changes nothing, alpha
  // ~ 1 and eq. (4.6) penalises pitch. (The thesis's "normals facing the robot -> roll
  // unobservable" names the angles in its figure's frame; here roll is about x, right.)
  for (const double lambda : {0.01, 1.0}) {
    SCOPED_TRACE("lambda " + std::to_string(lambda));
    std::mt19937 rng(6);
    const cl::Tilt truth{-2.5 * kDeg, 4.5 * kDeg};
    const Planes planes = vehicle_normals({M_PI / 2, -M_PI / 2, M_PI / 2}, truth, 0.02, rng);
    cl::VerticalityOptions o;
    o.lambda = lambda;
    const auto r = cl::estimate_tilt(planes, o);
    EXPECT_GT(r.alpha, 0.99);
    EXPECT_NEAR(penalty(planes, {0.1, 0}, r.alpha, lambda), 0, 1e-4 * lambda);
    EXPECT_NEAR(penalty(planes, {0, 0.1}, r.alpha, lambda), 0.01 * lambda, 1e-4 * lambda);
    EXPECT_NEAR(r.tilt.pitch_rad, 0, 0.05 * kDeg);
    EXPECT_NEAR(r.tilt.roll_rad, truth.roll_rad, 0.05 * kDeg);
    EXPECT_TRUE(r.roll_observable);
    EXPECT_FALSE(r.pitch_observable);
  }
}

TEST(Verticality, RejectsOutlierPlanes) {
  std::mt19937 rng(9);
  const cl::Tilt truth{1.5 * kDeg, -2 * kDeg};
  const Planes inliers = vehicle_normals(mixed_azimuths(10, 30 * kDeg, rng), truth, 0.1, rng);
  Planes planes = inliers;
  // Planes dipping 60 and 80 degrees (30 and 10 degrees from vertical), as large as the rest.
  for (const double dip_deg : {60.0, 80.0}) {
    const double a = (90 - dip_deg) * kDeg;
    const cl::Vec3 n_world(std::cos(a) * std::cos(0.7), std::cos(a) * std::sin(0.7), std::sin(a));
    planes.push_back({(ry(truth.pitch_rad) * rx(truth.roll_rad)).transpose() * n_world, 3});
  }
  const auto clean = cl::estimate_tilt(inliers);
  const auto r = cl::estimate_tilt(planes);  // 60: beyond near_vertical_deg; 80: an outlier
  EXPECT_EQ(r.planes_used, 10u);
  EXPECT_EQ(r.planes_rejected, 1u);
  EXPECT_NEAR(r.tilt.roll_rad, clean.tilt.roll_rad, 1e-8);
  EXPECT_NEAR(r.tilt.pitch_rad, clean.tilt.pitch_rad, 1e-8);
  EXPECT_NEAR(r.tilt.roll_rad, truth.roll_rad, 0.1 * kDeg);

  cl::VerticalityOptions wide;
  wide.near_vertical_deg = 40;  // both take part in the first fit, both are dropped
  const auto w = cl::estimate_tilt(planes, wide);
  EXPECT_EQ(w.planes_used, 10u);
  EXPECT_EQ(w.planes_rejected, 2u);
  EXPECT_NEAR(w.tilt.pitch_rad, clean.tilt.pitch_rad, 1e-8);

  wide.outlier_deg = 0;  // never reject: the outliers pull the fit away
  const auto kept = cl::estimate_tilt(planes, wide);
  EXPECT_EQ(kept.planes_used, 12u);
  EXPECT_EQ(kept.planes_rejected, 0u);
  EXPECT_GT(std::hypot(kept.tilt.roll_rad - truth.roll_rad, kept.tilt.pitch_rad - truth.pitch_rad),
            1 * kDeg);
}

TEST(Verticality, NothingUsableGivesZeroTilt) {
  const Planes planes = {{{0, 0, 1}, 5},             // the floor
                         {{1, 0, 0}, 0},             // no area
                         {{0, 0, 0}, 1},             // no normal
                         {{std::nan(""), 0, 0}, 1},  // not finite
                         {{1, 0, 0}, std::numeric_limits<double>::infinity()}};
  for (const Planes& input : {Planes{}, planes}) {
    const auto r = cl::estimate_tilt(input);
    EXPECT_EQ(r.planes_used, 0u);
    EXPECT_EQ(r.tilt.roll_rad, 0);
    EXPECT_EQ(r.tilt.pitch_rad, 0);
    EXPECT_FALSE(r.roll_observable);
    EXPECT_FALSE(r.pitch_observable);
  }
}

TEST(Verticality, UnnormalisedNormalsAreNormalised) {
  std::mt19937 rng(4);
  Planes planes = vehicle_normals(mixed_azimuths(6, 0.3, rng), {0.02, 0.03}, 0.1, rng);
  const auto a = cl::estimate_tilt(planes);
  for (auto& p : planes) p.normal *= 7.5;
  const auto b = cl::estimate_tilt(planes);
  EXPECT_NEAR(a.tilt.roll_rad, b.tilt.roll_rad, 1e-9);
  EXPECT_NEAR(a.tilt.pitch_rad, b.tilt.pitch_rad, 1e-9);
}

TEST(Verticality, ValidateNamesTheField) {
  EXPECT_EQ(cl::VerticalityOptions{}.validate(), "");
  const auto check = [](void (*set)(cl::VerticalityOptions&), const std::string& field) {
    cl::VerticalityOptions o;
    set(o);
    EXPECT_NE(o.validate().find(field), std::string::npos) << field;
    EXPECT_THROW(cl::estimate_tilt({}, o), std::invalid_argument) << field;
  };
  check([](cl::VerticalityOptions& o) { o.near_vertical_deg = 0; }, "near_vertical_deg");
  check([](cl::VerticalityOptions& o) { o.near_vertical_deg = 91; }, "near_vertical_deg");
  check([](cl::VerticalityOptions& o) { o.lambda = -1; }, "lambda");
  check([](cl::VerticalityOptions& o) { o.lambda = std::nan(""); }, "lambda");
  check([](cl::VerticalityOptions& o) { o.outlier_deg = -0.5; }, "outlier_deg");
  check([](cl::VerticalityOptions& o) { o.min_information = 2; }, "min_information");
}
