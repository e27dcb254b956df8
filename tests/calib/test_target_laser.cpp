// Locating the target in nodding-laser data (thesis sec. 4.2.3) against ground truth: the
// target scanned by the real laser simulator (15 mm range noise, mixed returns at the board's
// rim), points generated with the true calibration, located, and its corners and pose
// compared with the truth; the covariance's consistency; the refusals; and eq. (4.12)'s cost
// against numerical differences.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <random>
#include <stdexcept>

#include "chronoscan/calib/target_laser.hpp"
#include "chronoscan/calib/target_scene.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"

namespace chronoscan::calib {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct SimCase {
  Isometry3 T_laser_target = Isometry3::Identity();  ///< truth (vehicle frame = laser frame)
  cloud::PointCloud cloud;
  TargetLaserOptions options;
};

laser::LaserCalibration true_calibration(const laser::SimulatedCapture& cap,
                                         const laser::NodderMotion& nod) {
  laser::LaserCalibration cal;
  laser::TimingCalibration t;
  t.pairing_offset_scans = cap.truth.pairing_offset_scans;
  t.first_scan_id = cap.truth.first_scan_id;
  t.offset_s = cap.truth.timing_offset_s;
  t.offset_timestamps_s = cap.truth.timing_offset_s;
  t.encoder_latency_s = cap.truth.encoder_latency_s;
  cal.timing = t;
  cal.mechanics = laser::NodderMechanics{nod.gamma_min_deg, nod.gamma_max_deg, nod.encoder_v_min,
                                         nod.encoder_v_max};
  return cal;
}

/// The target facing the laser (its z towards -y), `distance_m` ahead, turned by yaw about
/// the vertical and pitch about its own x axis.
Isometry3 target_pose(double distance_m, double lateral_m, double height_m, double yaw_deg,
                      double pitch_deg) {
  Eigen::Matrix3d facing;
  facing << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // x -> x, y -> z, z -> -y
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_deg * kDeg, Vec3::UnitZ()).toRotationMatrix() * facing *
               Eigen::AngleAxisd(pitch_deg * kDeg, Vec3::UnitX()).toRotationMatrix();
  T.translation() = Vec3(lateral_m, distance_m, height_m);
  return T;
}

/// Simulates a 10 s capture of the target (and a floor) and turns it into points with the
/// true calibration; the crop box is a loose 1.9 m cube round the target above the floor.
SimCase simulate(const Isometry3& T_world_target, std::uint64_t seed, bool with_target = true) {
  laser::SimulationOptions o;
  o.scene.name = "target";
  o.scene.planes.push_back(laser::Plane{Vec3::UnitZ(), 0});  // floor
  const TargetModel model;
  if (with_target) {
    add_target_to_laser_scene(o.scene, model, T_world_target);
  } else {  // a flat wall where the target would be
    const Vec3 c = T_world_target.translation();
    o.scene.polygons.push_back(laser::Polygon{
        {c + Vec3(-1, 0, -0.6), c + Vec3(1, 0, -0.6), c + Vec3(1, 0, 0.9), c + Vec3(-1, 0, 0.9)}});
  }
  o.seconds = 10;  // a stationary rig captures for a while (SessionSpec::laser_seconds)
  o.seed = seed;
  o.scanner.range_sigma_m = 0.015;
  const laser::SimulatedCapture cap = laser::simulate_capture(o);
  laser::PointOptions po;
  po.threads = 1;
  po.per_point_ids = false;
  SimCase s;
  s.T_laser_target = T_world_target;
  s.cloud = laser::generate_points(cap.log, true_calibration(cap, o.nodder), po);
  const Vec3 c = T_world_target.translation();
  s.options.crop.min = Vec3(c.x() - 0.95, c.y() - 0.95, 0.12);
  s.options.crop.max = c + Vec3(0.95, 0.95, 0.95);
  s.options.sensor_origin = o.T_vehicle_nodder.translation();
  s.options.seed = seed;
  return s;
}

/// A seeded random case: 2-4 m ahead, yaw and pitch within +-30 deg.
SimCase random_case(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> dist(2, 4), lat(-0.4, 0.4), h(0.75, 0.95), ang(-30, 30);
  const double d = dist(rng), l = lat(rng), z = h(rng), yaw = ang(rng), pitch = ang(rng);
  return simulate(target_pose(d, l, z, yaw, pitch), seed);
}

std::string error_message(const SimCase& s, const TargetLaserOptions& options) {
  return locate_target_in_laser(s.cloud, TargetModel{}, options).message;
}

}  // namespace

// Two seeded poses with every face in view (20 poses: see the report).
TEST(TargetLaser, LocatesSimulatedTargetCornersToMillimetres) {
  const TargetModel model;
  const auto corners = target_corners(model);
  double se = 0, worst = 0;
  int n = 0;
  for (std::uint64_t seed : {3, 17}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SimCase s = random_case(seed);
    common::CollectingLog log;
    const TargetLaserResult r = locate_target_in_laser(s.cloud, model, s.options, &log);
    std::string notes;
    for (const std::string& line : log.lines) notes += line + "\n";
    ASSERT_TRUE(r.ok) << r.message << "\n" << notes;
    EXPECT_EQ(r.message, "");
    EXPECT_GE(log.lines.size(), 7u);  // a note per stage
    for (int i = 0; i < kTargetCorners; ++i) {
      const double e = (r.corners_laser[i] - s.T_laser_target * corners[i]).norm();
      se += e * e;
      worst = std::max(worst, e);
      ++n;
    }
    EXPECT_NEAR(r.rms_m, 0.015, 0.004);  // the range noise, seen along the normals
    for (int p = 0; p < kTargetPlanes; ++p)
      EXPECT_GE(r.plane_points[p], s.options.min_plane_points);
    EXPECT_EQ(r.points.size(), r.cropped_points);
    EXPECT_EQ(r.labels.size(), r.points.size());
  }
  const double rms = std::sqrt(se / n);
  std::cout << "[ info ] corner error over 2 seeds: rms " << 1000 * rms << " mm, max "
            << 1000 * worst << " mm\n";
  EXPECT_LT(rms, 0.006);
  EXPECT_LT(worst, 0.015);
}

TEST(TargetLaser, CovarianceIsConsistentWithTheTrueError) {
  // The normalised squared pose error e^T C^-1 e (6 parameters) averages 6 when the
  // covariance is right; a few seeded cases here (their mean is loose), 20 in the report.
  double sum = 0;
  int ok = 0;
  for (std::uint64_t seed : {12, 16}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SimCase s = random_case(seed);
    const TargetLaserResult r = locate_target_in_laser(s.cloud, TargetModel{}, s.options);
    ASSERT_TRUE(r.ok) << r.message;
    const TargetPose e = pose_vector(r.T_laser_target) - pose_vector(s.T_laser_target);
    const double nees = e.dot(r.covariance.ldlt().solve(e));
    EXPECT_LT(nees, 40);
    sum += nees;
    ++ok;
  }
  const double mean = sum / ok;
  std::cout << "[ info ] mean normalised squared pose error over " << ok << " cases: " << mean
            << " (6 expected)\n";
  EXPECT_GT(mean, 0.3);
  EXPECT_LT(mean, 20);
}

TEST(TargetLaser, RefusesWhatIsNotAUsableTarget) {
  const SimCase front = simulate(target_pose(3, 0, 0.85, 0, 0), 7);
  TargetLaserOptions o = front.options;
  o.crop.min = Vec3(5, 5, 5);
  o.crop.max = Vec3(6, 6, 6);
  EXPECT_EQ(error_message(front, o), "crop box holds 0 points");
  o = front.options;
  o.crop.min = front.T_laser_target.translation() - Vec3(0.05, 0.3, 0.05);
  o.crop.max = front.T_laser_target.translation() + Vec3(0.05, 0.3, 0.05);
  EXPECT_NE(error_message(front, o).find("points, fewer than the 120 a target needs"),
            std::string::npos)
      << error_message(front, o);

  const SimCase edge_on = simulate(target_pose(3, 0, 0.85, 88, 0), 8);
  const std::string e = error_message(edge_on, edge_on.options);
  EXPECT_TRUE(e.rfind("target seen edge-on", 0) == 0 || e.rfind("crop box holds", 0) == 0) << e;

  const SimCase wall = simulate(target_pose(3, 0, 0.85, 0, 0), 9, false);
  EXPECT_EQ(error_message(wall, wall.options),
            "target seen edge-on: only 1 of 5 plane directions found");
}

TEST(TargetLaser, InvalidOptionsThrowNamingTheField) {
  const cloud::PointCloud empty;
  struct Case {
    void (*change)(TargetLaserOptions&);
    const char* field;
  };
  const Case cases[] = {
      {[](TargetLaserOptions& o) { o.crop.max.x() = -2; }, "TargetLaserOptions.crop"},
      {[](TargetLaserOptions& o) { o.sensor_origin.y() = NAN; },
       "TargetLaserOptions.sensor_origin"},
      {[](TargetLaserOptions& o) { o.ransac.threshold_m = -1; }, "RansacPlaneOptions.threshold_m"},
      {[](TargetLaserOptions& o) { o.normal_neighbours = 2; },
       "TargetLaserOptions.normal_neighbours"},
      {[](TargetLaserOptions& o) { o.gate_deg = 0; }, "TargetLaserOptions.gate_deg"},
      {[](TargetLaserOptions& o) { o.kmeans_max_iterations = 0; }, "kmeans_max_iterations"},
      {[](TargetLaserOptions& o) { o.min_plane_points = 1; },
       "TargetLaserOptions.min_plane_points"},
      {[](TargetLaserOptions& o) { o.max_iterations = 0; }, "TargetLaserOptions.max_iterations"},
      {[](TargetLaserOptions& o) { o.merge_deg = 95; }, "TargetLaserOptions.merge_deg"},
      {[](TargetLaserOptions& o) { o.up_hint = Vec3::Zero(); }, "TargetLaserOptions.up_hint"},
      {[](TargetLaserOptions& o) { o.min_gated_points = 2; },
       "TargetLaserOptions.min_gated_points"},
      {[](TargetLaserOptions& o) { o.refine_rounds = -1; }, "TargetLaserOptions.refine_rounds"},
      {[](TargetLaserOptions& o) { o.refine_sigmas = 0; }, "TargetLaserOptions.refine_sigmas"},
      {[](TargetLaserOptions& o) { o.edge_margin_m = NAN; }, "TargetLaserOptions.edge_margin_m"},
      {[](TargetLaserOptions& o) { o.max_rms_m = 0; }, "TargetLaserOptions.max_rms_m"},
  };
  EXPECT_EQ(TargetLaserOptions{}.validate(), "");
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    TargetLaserOptions o;
    c.change(o);
    try {
      locate_target_in_laser(empty, TargetModel{}, o);
      ADD_FAILURE() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << e.what();
    }
  }
  TargetModel bad;
  bad.depth_m = 0;
  EXPECT_THROW(locate_target_in_laser(empty, bad, TargetLaserOptions{}), std::invalid_argument);
}

TEST(TargetLaser, CostResidualAndJacobianMatchNumericalDifferences) {
  const auto planes = target_planes(TargetModel{});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    TargetPose pose;
    for (int k = 0; k < 6; ++k) pose[k] = (k < 3 ? 1.0 : 3.0) * g(rng);
    const ModelPlane& plane = planes[trial % kTargetPlanes];
    const Vec3 x(g(rng), 3 + g(rng), g(rng));
    Eigen::Matrix<double, 1, 6> J;
    const double r = target_fit_residual(pose, plane, x, &J);
    // Oracle: eq. (4.12) written out with Eigen's rotation.
    const Isometry3 T = pose_isometry(pose);
    const Vec3 Rn = T.linear() * plane.normal;
    EXPECT_NEAR(r, Rn.dot(x - T.linear() * plane.point - T.translation()), 1e-12);
    EXPECT_EQ(target_fit_residual(pose, plane, x), r);
    for (int k = 0; k < 6; ++k) {
      const double h = 1e-6;
      TargetPose a = pose, b = pose;
      a[k] += h;
      b[k] -= h;
      const double numeric =
          (target_fit_residual(a, plane, x) - target_fit_residual(b, plane, x)) / (2 * h);
      EXPECT_NEAR(J[k], numeric, 1e-6 * (1 + std::abs(numeric))) << "parameter " << k;
    }
  }
  // pose_vector and pose_isometry are inverses.
  const Isometry3 T = target_pose(3, 0.2, 0.9, 20, -10);
  EXPECT_LT((pose_isometry(pose_vector(T)).matrix() - T.matrix()).norm(), 1e-12);
}

TEST(TargetLaser, ClassifiedCloudAndCropBoxText) {
  const SimCase s = random_case(15);
  const TargetLaserResult r = locate_target_in_laser(s.cloud, TargetModel{}, s.options);
  ASSERT_TRUE(r.ok) << r.message;
  const cloud::PointCloud c = classified_cloud(r);
  ASSERT_EQ(c.size(), r.points.size());
  ASSERT_EQ(c.colors.size(), c.size());
  std::array<std::size_t, kTargetPlanes> seen{};
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (r.labels[i] < 0) {
      EXPECT_EQ(c.colors[i], (cloud::Rgb{128, 128, 128}));
      continue;
    }
    ++seen[r.labels[i]];
    EXPECT_TRUE(s.options.crop.contains(r.points[i]));
  }
  EXPECT_EQ(seen, r.plane_points);
  EXPECT_NE(c.colors.front(), cloud::Rgb{});

  const CropBox b = parse_crop_box("-1,2,0.5,1,4.5,2");
  EXPECT_EQ(b.min, Vec3(-1, 2, 0.5));
  EXPECT_EQ(b.max, Vec3(1, 4.5, 2));
  for (const char* bad :
       {"", "1,2,3", "1,2,3,4,5,x", "0,0,0,1,1,0", "0,0,0,1,1,1,1", "nan,0,0,1,1,1"}) {
    SCOPED_TRACE(bad);
    try {
      parse_crop_box(bad, "--crop");
      ADD_FAILURE() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("--crop: ", 0), 0u) << e.what();
    }
  }
}

}  // namespace chronoscan::calib
