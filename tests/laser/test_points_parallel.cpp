// Point generation on the common thread pool (issue 14): the cloud does not depend on how
// many threads take part (explicit counts, the pool's default, a moving platform's world
// frame), and generate_points_into reusing a cloud gives what a fresh one does.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "chronoscan/common/parallel.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {
namespace {

SimulationOptions options(const std::string& scene, std::uint64_t seed, double seconds) {
  SimulationOptions o;
  o.scene = builtin_scene(scene);
  o.seconds = seconds;
  o.seed = seed;
  o.scanner.drop_probability = 0.02;
  return o;
}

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

void expect_same(const cloud::PointCloud& a, const cloud::PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.viewpoints, b.viewpoints);
  EXPECT_EQ(a.times, b.times);
  ASSERT_EQ(a.extra.size(), b.extra.size());
  for (std::size_t i = 0; i < a.extra.size(); ++i) {
    EXPECT_EQ(a.extra[i].name, b.extra[i].name);
    EXPECT_EQ(a.extra[i].values, b.extra[i].values);
  }
}

// Restores the pool's default thread count however the test ends.
struct DefaultThreads {
  ~DefaultThreads() { common::set_default_threads(0); }
};

TEST(GeneratePointsParallel, DefaultThreadCountDoesNotChangeTheCloud) {
  const std::uint64_t seed = 61;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const SimulationOptions o = options("room", seed, 4);
  const SimulatedCapture cap = simulate_capture(o);
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  DefaultThreads restore;
  PointOptions po;  // threads = 0: the pool's default
  common::set_default_threads(1);
  PointSummary s1, s3;
  const cloud::PointCloud a = generate_points(cap.log, cal, po, nullptr, &s1);
  common::set_default_threads(3);
  const cloud::PointCloud b = generate_points(cap.log, cal, po, nullptr, &s3);
  ASSERT_GT(a.size(), 10000u);
  expect_same(a, b);
  EXPECT_EQ(s1.points, s3.points);
  EXPECT_EQ(s1.scans_used, s3.scans_used);
  EXPECT_EQ(s1.scans_unpaired, s3.scans_unpaired);
  EXPECT_EQ(s1.returns_dropped, s3.returns_dropped);
  EXPECT_EQ(s1.points, a.size());
}

TEST(GeneratePointsParallel, WorldFrameCloudIndependentOfThreads) {
  const std::uint64_t seed = 62;
  SCOPED_TRACE("seed " + std::to_string(seed) + ", street at 1.5 m/s");
  SimulationOptions o = options("street", seed, 4);
  const Trajectory traj = straight_line_trajectory(1.5, -1, 6);
  o.trajectory = traj;
  const SimulatedCapture cap = simulate_capture(o);
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointOptions po;
  po.threads = 1;
  const cloud::PointCloud a = generate_points(cap.log, cal, po, &traj);
  po.threads = 3;
  const cloud::PointCloud b = generate_points(cap.log, cal, po, &traj);
  ASSERT_GT(a.size(), 10000u);
  expect_same(a, b);
}

TEST(GeneratePointsParallel, ReusedCloudMatchesFreshOne) {
  const std::uint64_t seed = 63;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const SimulationOptions o = options("room", seed, 3);
  const SimulatedCapture cap = simulate_capture(o);
  const LaserCalibration cal = true_calibration(cap, o.nodder);
  PointOptions po;
  po.threads = 2;
  const cloud::PointCloud fresh = generate_points(cap.log, cal, po);
  cloud::PointCloud reused;
  PointOptions shifted = po;
  shifted.time_shift_s = 0.004;
  shifted.cubic = false;
  generate_points_into(cap.log, cal, shifted, nullptr, nullptr, reused);
  generate_points_into(cap.log, cal, po, nullptr, nullptr, reused);
  expect_same(fresh, reused);
  // Without ids, the extra columns go.
  po.per_point_ids = false;
  generate_points_into(cap.log, cal, po, nullptr, nullptr, reused);
  EXPECT_TRUE(reused.extra.empty());
  EXPECT_EQ(reused.points, fresh.points);
}

}  // namespace
}  // namespace chronoscan::laser
