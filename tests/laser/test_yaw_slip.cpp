// Yaw slip (thesis sec. 4.1.2, eq. 4.8): synthetic walls seen from a vehicle whose odometry
// heading drifts from the truth, turned into the odometry's world frame as the correction
// pipeline does; both modes must recover the correction theta_k (true heading minus odometry
// heading), with the sign tested on its own, and tracks must beat pairs on long runs.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "chronoscan/laser/yaw_slip.hpp"

namespace cl = chronoscan::laser;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, cl::Vec3::UnitZ()).toRotationMatrix(); }

struct Wall {
  cl::Vec3 normal, center, along;  // horizontal unit normal, centre, unit direction along it
  double half_length = 5;
  double visibility = 0.85;  // chance of being seen when in range
};

struct Scenario {
  std::vector<std::vector<cl::PlaneSighting>> sightings;
  std::vector<double> t_s;
  std::vector<double> theta_true;  // true heading - odometry heading, relative to k = 0
};

struct ScenarioSpec {
  std::size_t subclouds = 40;
  std::size_t walls = 12;
  double noise_deg = 0.3;   // one sighting's normal noise at 1 m^2 (x 1/sqrt(area))
  std::size_t clutter = 2;  // spurious planes per sub-cloud
  double slip_rate_sigma_deg_s = 1.0;
};

// A vehicle drives at 0.5 m/s with turns; its odometry heading drifts by 15 % of the turn
// plus a random slip rate. Each wall in range is seen (normal towards the vehicle, centroid
// where the vehicle faces it) in the vehicle frame, then mapped by the odometry's pose.
Scenario make_scenario(std::uint64_t seed, const ScenarioSpec& spec) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::normal_distribution<double> gauss(0, 1);
  std::vector<Wall> walls(spec.walls);
  for (Wall& w : walls) {
    const double a = 2 * 3.14159265358979323846 * uni(rng);
    w.normal = cl::Vec3(std::cos(a), std::sin(a), 0);
    w.along = cl::Vec3(-std::sin(a), std::cos(a), 0);
    w.center = cl::Vec3(24 * uni(rng) - 12, 24 * uni(rng) - 12, 1.5);
    w.half_length = 2 + 6 * uni(rng);
    w.visibility = uni(rng) < 0.25 ? 0.3 : 0.85;  // some walls are seen only sometimes
  }
  Scenario s;
  double heading_true = 0, heading_odo = 0, turn_rate = 0;
  cl::Vec3 p_true(0, 0, 0), p_odo(0, 0, 0);
  const double dt = 0.6;
  for (std::size_t k = 0; k < spec.subclouds; ++k) {
    if (k > 0) {
      if (uni(rng) < 0.15)
        turn_rate = (uni(rng) < 0.5 ? 0.0 : 25 * kDeg) * (uni(rng) < 0.5 ? 1 : -1);
      if (p_true.norm() > 8) turn_rate = 25 * kDeg;  // stay among the walls
      const double slip = 0.15 * turn_rate + spec.slip_rate_sigma_deg_s * kDeg * gauss(rng);
      heading_true += turn_rate * dt;
      heading_odo += (turn_rate + slip) * dt;
      p_true += 0.5 * dt * cl::Vec3(std::cos(heading_true), std::sin(heading_true), 0);
      p_odo += 0.5 * dt * cl::Vec3(std::cos(heading_odo), std::sin(heading_odo), 0);
    }
    s.t_s.push_back(0.6 * static_cast<double>(k) + 0.05 * uni(rng));
    s.theta_true.push_back(heading_true - heading_odo);
    // p_odo_world = R_odo R_true^T (p_world - p_true) + p_odo
    const Eigen::Matrix3d R = rz(heading_odo) * rz(heading_true).transpose();
    std::vector<cl::PlaneSighting> seen;
    for (const Wall& w : walls) {
      const double along =
          std::clamp((p_true - w.center).dot(w.along), -w.half_length, w.half_length);
      const cl::Vec3 c_world = w.center + along * w.along;
      if ((c_world - p_true).norm() > 18 || uni(rng) > w.visibility) continue;
      const cl::Vec3 n_world = w.normal.dot(p_true - c_world) >= 0 ? w.normal : -w.normal;
      cl::PlaneSighting p;
      p.area_m2 = 1 + 7 * uni(rng);
      const double noise = spec.noise_deg * kDeg / std::sqrt(p.area_m2) * gauss(rng);
      p.normal = R * rz(noise) * n_world;
      p.centroid = R * (c_world + 0.3 * gauss(rng) * w.along - p_true) + p_odo;
      p.offset_m = p.normal.dot(p.centroid);
      seen.push_back(p);
    }
    for (std::size_t c = 0; c < spec.clutter; ++c) {
      const double a = 2 * 3.14159265358979323846 * uni(rng);
      cl::PlaneSighting p;
      p.normal = cl::Vec3(std::cos(a), std::sin(a), 0);
      p.centroid = p_odo + cl::Vec3(10 * uni(rng) - 5, 10 * uni(rng) - 5, 1);
      p.offset_m = p.normal.dot(p.centroid);
      p.area_m2 = 0.5 + 1.5 * uni(rng);
      seen.push_back(p);
    }
    std::shuffle(seen.begin(), seen.end(), rng);
    s.sightings.push_back(seen);
  }
  return s;
}

double rms_error_deg(const cl::YawSlipResult& r, const Scenario& s) {
  double sum = 0;
  for (std::size_t k = 0; k < s.t_s.size(); ++k) {
    const double e = r.correction_rad[k] - s.theta_true[k];
    sum += e * e;
  }
  return std::sqrt(sum / static_cast<double>(s.t_s.size())) / kDeg;
}

cl::YawOptions with_mode(cl::YawMode mode) {
  cl::YawOptions o;
  o.mode = mode;
  return o;
}

cl::PlaneSighting wall_sighting(double normal_angle_rad) {
  cl::PlaneSighting p;
  p.normal = cl::Vec3(std::cos(normal_angle_rad), std::sin(normal_angle_rad), 0);
  p.centroid = -4 * p.normal + cl::Vec3(0, 0, 1);  // 4 m from the vehicle, normal towards it
  p.offset_m = p.normal.dot(p.centroid);
  p.area_m2 = 4;
  return p;
}

}  // namespace

// The odometry's heading gains 0.5 degrees per sub-cloud on the truth: a static wall then turns
// by +0.5 degrees per sub-cloud in the odometry's world frame, and theta_k (added to the
// odometry's heading) must take it back: theta_k = -0.5 k degrees, omega = -0.5 deg / T_S.
TEST(YawSlip, SignConventionUndoesTheOdometrysDrift) {
  for (const cl::YawMode mode : {cl::YawMode::kPairs, cl::YawMode::kTracks}) {
    SCOPED_TRACE(cl::yaw_mode_name(mode));
    std::vector<std::vector<cl::PlaneSighting>> sightings;
    std::vector<double> t;
    for (int k = 0; k < 10; ++k) {
      const double drift = 0.5 * kDeg * k;  // odometry heading - true heading
      // Wall normal at 30 degrees in the truth; in the vehicle frame R_true^T n; in the
      // odometry's world R_odo R_true^T n = Rz(drift) n.
      sightings.push_back({wall_sighting(30 * kDeg + drift)});
      t.push_back(0.6 * k);
    }
    const cl::YawSlipResult r = cl::estimate_yaw_slip(sightings, t, with_mode(mode));
    ASSERT_EQ(r.correction_rad.size(), 10u);
    EXPECT_EQ(r.correction_rad[0], 0.0);
    EXPECT_EQ(r.rate_rad_s[0], 0.0);
    // Pairs are exact; the tracks' prior on the rate shrinks it a little (2 % here).
    const double relative = mode == cl::YawMode::kPairs ? 1e-9 : 0.05;
    for (int k = 1; k < 10; ++k) {
      EXPECT_NEAR(r.correction_rad[k], -0.5 * kDeg * k, relative * 0.5 * kDeg * k + 1e-9) << k;
      EXPECT_NEAR(r.rate_rad_s[k], -0.5 * kDeg / 0.6, relative * 0.5 * kDeg / 0.6 + 1e-9) << k;
      EXPECT_EQ(r.matches[k], 1u);
    }
    EXPECT_EQ(r.unmatched_subclouds, 0u);
    EXPECT_EQ(r.tracks, mode == cl::YawMode::kTracks ? 1u : 0u);
  }
}

TEST(YawSlip, BothModesRecoverTheCorrectionWithNoiseAndClutter) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scenario s = make_scenario(seed, {});
    double drift_rms = 0;
    for (double v : s.theta_true) drift_rms += v * v;
    drift_rms = std::sqrt(drift_rms / static_cast<double>(s.theta_true.size())) / kDeg;
    const auto pairs = cl::estimate_yaw_slip(s.sightings, s.t_s, with_mode(cl::YawMode::kPairs));
    const auto tracks = cl::estimate_yaw_slip(s.sightings, s.t_s, with_mode(cl::YawMode::kTracks));
    EXPECT_LT(rms_error_deg(pairs, s), 1.0);
    EXPECT_LT(rms_error_deg(tracks, s), 0.5);
    EXPECT_LT(rms_error_deg(tracks, s), 0.25 * drift_rms);  // the odometry's own error
    EXPECT_GT(tracks.tracks, 5u);
  }
}

TEST(YawSlip, TracksBeatPairsOverLongSequences) {
  ScenarioSpec spec;
  spec.subclouds = 150;
  double pairs_sum = 0, tracks_sum = 0;
  for (std::uint64_t seed = 11; seed <= 16; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scenario s = make_scenario(seed, spec);
    pairs_sum +=
        rms_error_deg(cl::estimate_yaw_slip(s.sightings, s.t_s, with_mode(cl::YawMode::kPairs)), s);
    tracks_sum += rms_error_deg(
        cl::estimate_yaw_slip(s.sightings, s.t_s, with_mode(cl::YawMode::kTracks)), s);
  }
  RecordProperty("pairs_rms_deg", std::to_string(pairs_sum / 6));
  RecordProperty("tracks_rms_deg", std::to_string(tracks_sum / 6));
  EXPECT_LT(tracks_sum, 0.5 * pairs_sum)
      << "pairs " << pairs_sum / 6 << " tracks " << tracks_sum / 6;
}

// One wall, missing from sub-clouds 4 and 5: pairs cannot bridge the gap (no rate there), tracks
// rejoin the wall across it (max_track_gap = 3) and keep one track.
TEST(YawSlip, TracksBridgeMissingSightings) {
  std::vector<std::vector<cl::PlaneSighting>> sightings;
  std::vector<double> t;
  for (int k = 0; k < 10; ++k) {
    if (k == 4 || k == 5)
      sightings.push_back({});
    else
      sightings.push_back({wall_sighting(-60 * kDeg + 0.4 * kDeg * k)});
    t.push_back(0.6 * k);
  }
  const auto tracks = cl::estimate_yaw_slip(sightings, t, with_mode(cl::YawMode::kTracks));
  EXPECT_EQ(tracks.tracks, 1u);
  EXPECT_EQ(tracks.unmatched_subclouds, 2u);  // 4 and 5 (6 rejoins the track)
  EXPECT_EQ(tracks.matches[6], 1u);
  EXPECT_NEAR(tracks.correction_rad[9], -0.4 * kDeg * 9, 0.05 * kDeg);
  const auto pairs = cl::estimate_yaw_slip(sightings, t, with_mode(cl::YawMode::kPairs));
  EXPECT_EQ(pairs.unmatched_subclouds, 3u);  // 4, 5, 6
  EXPECT_EQ(pairs.matches[6], 0u);
  EXPECT_NEAR(pairs.correction_rad[9], -0.4 * kDeg * 6, 1e-3 * kDeg);  // three steps lost

  cl::YawOptions no_gap = with_mode(cl::YawMode::kTracks);
  no_gap.max_track_gap = 1;
  EXPECT_EQ(cl::estimate_yaw_slip(sightings, t, no_gap).tracks, 2u);
}

// Planes that do not agree in offset, angle or centroid distance are not the same plane.
TEST(YawSlip, MatchingThresholdsSeparatePlanes) {
  const cl::PlaneSighting a = wall_sighting(0);
  cl::PlaneSighting far = a;  // 1 m behind
  far.centroid -= a.normal;
  far.offset_m -= 1;
  cl::PlaneSighting turned = wall_sighting(10 * kDeg);
  cl::PlaneSighting flipped = a;  // the same plane seen from the other side
  flipped.normal = -a.normal;
  flipped.offset_m = -a.offset_m;
  for (const auto& b : {far, turned, flipped}) {
    const auto r = cl::estimate_yaw_slip({{a}, {b}}, {0.0, 0.6}, with_mode(cl::YawMode::kPairs));
    EXPECT_EQ(r.matches[1], 0u);
    EXPECT_EQ(r.correction_rad[1], 0.0);
  }
}

TEST(YawSlip, DegenerateInputsGiveZeroCorrections) {
  EXPECT_TRUE(cl::estimate_yaw_slip({}, {}).correction_rad.empty());
  const auto one = cl::estimate_yaw_slip({{wall_sighting(0)}}, {1.0});
  ASSERT_EQ(one.correction_rad.size(), 1u);
  EXPECT_EQ(one.correction_rad[0], 0.0);
  const auto none = cl::estimate_yaw_slip({{}, {}, {}}, {0.0, 0.6, 1.2});
  EXPECT_EQ(none.unmatched_subclouds, 2u);
  for (double v : none.correction_rad) EXPECT_EQ(v, 0.0);
}

TEST(YawSlip, ValidateNamesTheBadField) {
  EXPECT_EQ(cl::YawOptions{}.validate(), "");
  const auto message = [](auto change) {
    cl::YawOptions o;
    change(o);
    return o.validate();
  };
  EXPECT_NE(message([](cl::YawOptions& o) { o.match_angle_deg = 0; }).find("match_angle_deg"),
            std::string::npos);
  EXPECT_NE(message([](cl::YawOptions& o) { o.match_angle_deg = 95; }).find("match_angle_deg"),
            std::string::npos);
  EXPECT_NE(message([](cl::YawOptions& o) { o.match_distance_m = -1; }).find("match_distance_m"),
            std::string::npos);
  EXPECT_NE(message([](cl::YawOptions& o) { o.match_centroid_m = NAN; }).find("match_centroid_m"),
            std::string::npos);
  EXPECT_NE(
      message([](cl::YawOptions& o) { o.prior_rate_sigma_deg_s = 0; }).find("prior_rate_sigma"),
      std::string::npos);
  EXPECT_NE(message([](cl::YawOptions& o) {
              o.observation_sigma_deg = INFINITY;
            }).find("observation_sigma_deg"),
            std::string::npos);
  cl::YawOptions bad;
  bad.match_distance_m = 0;
  try {
    cl::estimate_yaw_slip({{}, {}}, {0.0, 1.0}, bad);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("YawOptions.match_distance_m"), std::string::npos);
  }
}

TEST(YawSlip, MismatchedOrUnorderedInputsThrow) {
  EXPECT_THROW(cl::estimate_yaw_slip({{}, {}}, {0.0}), std::invalid_argument);
  EXPECT_THROW(cl::estimate_yaw_slip({{}, {}}, {1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(cl::estimate_yaw_slip({{}, {}}, {0.0, NAN}), std::invalid_argument);
}

TEST(YawSlip, ModeNamesRoundTrip) {
  for (const cl::YawMode mode : {cl::YawMode::kPairs, cl::YawMode::kTracks})
    EXPECT_EQ(cl::parse_yaw_mode(cl::yaw_mode_name(mode)), mode);
  EXPECT_FALSE(cl::parse_yaw_mode("Pairs").has_value());
  EXPECT_FALSE(cl::parse_yaw_mode("").has_value());
}
