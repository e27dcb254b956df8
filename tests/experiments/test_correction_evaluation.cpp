// `laser evaluate-correction`'s library (issue 16): the scoring against oracles (the truth as
// the estimate, known offsets, an independent roll computation), and a tiny evaluation of
// every method whose JSON carries every figure the issue lists.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "chronoscan/experiments/correction_evaluation.hpp"
#include "chronoscan/laser/platform.hpp"

namespace ex = chronoscan::experiments;
namespace laser = chronoscan::laser;
using laser::Vec3;

namespace {

laser::PlatformRun platform_run(std::uint64_t seed, double seconds, double speed) {
  laser::PlatformSpec spec;
  spec.seed = seed;
  spec.seconds = seconds;
  spec.speed_mps = speed;
  return laser::simulate_platform(spec);
}

// The truth with fixed offsets added to every pose's roll, pitch and yaw.
laser::Trajectory offset(const laser::Trajectory& t, const Vec3& rpy_deg) {
  laser::Trajectory o = t;
  for (laser::Isometry3& T : o.T_world_vehicle)
    T = laser::pose_from_xyz_rpy(T.translation(),
                                 laser::rpy_deg_from_rotation(T.linear()) + rpy_deg);
  return o;
}

// 2 runs of 6 s with every method (computed once for the tests that read it).
const ex::CorrectionEvaluation& tiny_evaluation() {
  static const ex::CorrectionEvaluation e = [] {
    ex::CorrectionEvaluationOptions o;
    o.runs = 2;
    o.seconds = 6;
    o.seed = 5;
    for (ex::IcpOptions* icp : {&o.icp_point_to_plane, &o.icp_gicp}) {
      icp->voxel_m = 0.3;  // the peers' registration, coarse and short: fast, not good
      icp->max_iterations = 5;
    }
    return ex::evaluate_correction(o);
  }();
  return e;
}

}  // namespace

TEST(CorrectionScoring, TheTruthAsTheEstimateScoresZero) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const laser::PlatformRun run = platform_run(seed, 10, 0.5);
    const ex::MethodScore s = ex::score_trajectory(run.truth, run.truth, 10);
    EXPECT_NEAR(s.roll_rms_deg, 0, 1e-9);
    EXPECT_NEAR(s.pitch_rms_deg, 0, 1e-9);
    EXPECT_NEAR(s.yaw_final_abs_deg, 0, 1e-9);
  }
}

TEST(CorrectionScoring, FixedOffsetsAreScoredAsThemselves) {
  const laser::PlatformRun run = platform_run(7, 10, 0.5);
  const ex::MethodScore roll = ex::score_trajectory(offset(run.truth, {1.5, 0, 0}), run.truth, 10);
  EXPECT_NEAR(roll.roll_rms_deg, 1.5, 1e-6);
  EXPECT_NEAR(roll.pitch_rms_deg, 0, 1e-6);
  EXPECT_NEAR(roll.yaw_final_abs_deg, 0, 1e-6);
  const ex::MethodScore pitch = ex::score_trajectory(offset(run.truth, {0, -2, 0}), run.truth, 10);
  EXPECT_NEAR(pitch.roll_rms_deg, 0, 1e-6);
  EXPECT_NEAR(pitch.pitch_rms_deg, 2, 1e-6);
  // A heading error of 350 degrees is one of 10 (wrapped).
  const ex::MethodScore yaw = ex::score_trajectory(offset(run.truth, {0, 0, 350}), run.truth, 10);
  EXPECT_NEAR(yaw.yaw_final_abs_deg, 10, 1e-6);
  EXPECT_NEAR(yaw.roll_rms_deg, 0, 1e-6);
}

TEST(CorrectionScoring, OdometryRollErrorIsTheTrueRoll) {
  for (std::uint64_t seed : {11u, 12u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const laser::PlatformRun run = platform_run(seed, 8, 1.0);
    const ex::MethodScore s =
        ex::score_trajectory(laser::odometry_trajectory(run.odometry), run.truth, 8);
    // Independently: roll = atan2(R21, R22) of R = Rz Ry Rx, on the same 20 Hz grid.
    double roll2 = 0, pitch2 = 0;
    for (int k = 0; k <= 160; ++k) {
      const Eigen::Matrix3d R = run.truth.at(k / 20.0).linear();
      const double roll = std::atan2(R(2, 1), R(2, 2)) * 180 / M_PI;
      const double pitch = std::asin(-R(2, 0)) * 180 / M_PI;
      roll2 += roll * roll;
      pitch2 += pitch * pitch;
    }
    EXPECT_NEAR(s.roll_rms_deg, std::sqrt(roll2 / 161), 1e-6);
    EXPECT_NEAR(s.pitch_rms_deg, std::sqrt(pitch2 / 161), 1e-6);
    EXPECT_GT(s.roll_rms_deg, 0.1);  // the platform does roll
  }
}

TEST(CorrectionScoring, SurfaceDistanceIsAlongTheTrueNormal) {
  // A wall x = 5 seen from the origin: the truth's normal comes from the ray cast.
  laser::Scene scene;
  scene.planes.push_back({Vec3(1, 0, 0), 5});
  laser::TruePoints truth;
  chronoscan::cloud::PointCloud vehicle;
  std::vector<double> sid, beam;
  for (int i = 0; i < 40; ++i) {
    const Vec3 p(5, 0.1 * i - 2, 0.05 * i);
    truth.scan_id.push_back(100 + i / 10);
    truth.beam.push_back(static_cast<std::uint16_t>(i % 10));
    truth.points.push_back(p);
    truth.origins.push_back(Vec3::Zero());
    truth.times_s.push_back(0.01 * i);
    truth.true_range_m.push_back(p.norm());
    truth.mixed.push_back(i == 3);  // mixed: not scored
    vehicle.points.push_back(Vec3::Zero());
    sid.push_back(100 + i / 10);
    beam.push_back(i % 10);
  }
  vehicle.points.push_back(Vec3::Zero());  // no truth entry: not scored
  sid.push_back(999);
  beam.push_back(0);
  vehicle.extra.push_back({"scan_id", "uint", sid});
  vehicle.extra.push_back({"beam", "ushort", beam});
  const ex::SurfaceTruth st = ex::surface_truth(vehicle, truth, scene, 30);
  ASSERT_EQ(st.points, 39u);
  EXPECT_FALSE(st.scored[3]);
  EXPECT_FALSE(st.scored[40]);
  // Moved 2 cm off the wall and 30 cm along it: 2 cm from the surface, 30.07 cm from the point.
  chronoscan::cloud::PointCloud world = vehicle;
  for (std::size_t i = 0; i < 40; ++i) world.points[i] = truth.points[i] + Vec3(0.02, 0.3, 0);
  const ex::SurfaceScore s = ex::score_surface(world, st);
  EXPECT_EQ(s.points, 39u);
  EXPECT_NEAR(s.surface_rms_m, 0.02, 1e-9);
  EXPECT_NEAR(s.point_rms_m, std::hypot(0.02, 0.3), 1e-9);
  // Ranges beyond the limit are not scored.
  EXPECT_LT(ex::surface_truth(vehicle, truth, scene, 5.5).points, 39u);
  world.points.pop_back();
  EXPECT_THROW(ex::score_surface(world, st), std::invalid_argument);
}

TEST(CorrectionScoring, QuantilesInterpolate) {
  const ex::Quantiles q = ex::quantiles({4, 1, 3, 2, 5});
  EXPECT_DOUBLE_EQ(q.p50, 3);
  EXPECT_DOUBLE_EQ(q.p95, 4.8);
  EXPECT_DOUBLE_EQ(q.mean, 3);
  EXPECT_TRUE(std::isnan(ex::quantiles({}).p50));
}

TEST(CorrectionEvaluation, InvalidOptionsNameTheField) {
  const auto error = [](void (*edit)(ex::CorrectionEvaluationOptions&)) {
    ex::CorrectionEvaluationOptions o;
    edit(o);
    return o.validate();
  };
  EXPECT_EQ(ex::CorrectionEvaluationOptions().validate(), "");
  EXPECT_EQ(error([](auto& o) { o.runs = 0; }).rfind("runs:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.seconds = -1; }).rfind("seconds:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.speed_mps = 0; }).rfind("speed_mps:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.methods = {"odometry", "kalman"}; }).rfind("methods:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.methods = {"planes", "planes"}; }).rfind("methods:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.methods.clear(); }).rfind("methods:", 0), 0u);
  EXPECT_EQ(error([](auto& o) { o.icp_gicp.max_iterations = 0; }).rfind("icp_gicp.", 0), 0u);
  EXPECT_EQ(error([](auto& o) {
              o.icp_point_to_plane.voxel_m = -1;
            }).rfind("icp_point_to_plane.voxel_m", 0),
            0u);
  EXPECT_EQ(error([](auto& o) { o.max_surface_range_m = 0; }).rfind("max_surface_range_m", 0), 0u);
  ex::CorrectionEvaluationOptions o;
  o.runs = 0;
  EXPECT_THROW(ex::evaluate_correction(o), std::invalid_argument);
}

TEST(CorrectionEvaluation, IcpWithoutItsPeerIsNotOkWithAMessage) {
  ex::CorrectionEvaluationOptions o;
  o.runs = 2;
  o.seconds = 4;
  o.methods = {"odometry", "icp-point-to-plane", "icp-gicp"};
  o.icp_peer = "/nonexistent/chronoscan-icp-peers";
  const ex::CorrectionEvaluation e = ex::evaluate_correction(o);
  EXPECT_FALSE(e.icp_available);
  ASSERT_EQ(e.runs.size(), 2u);
  for (const ex::RunScore& r : e.runs) {
    ASSERT_EQ(r.methods.size(), 3u);
    EXPECT_TRUE(r.methods[0].ok) << r.methods[0].message;
    for (std::size_t k = 1; k < 3; ++k) {
      EXPECT_FALSE(r.methods[k].ok);
      EXPECT_NE(r.methods[k].message.find("nonexistent"), std::string::npos)
          << r.methods[k].message;
    }
  }
  EXPECT_EQ(e.methods[1].runs_failed, 2u);
  EXPECT_NE(ex::correction_evaluation_table(e).find("icp-gicp failed in 2 runs"),
            std::string::npos);
}

TEST(CorrectionEvaluation, JsonCarriesEveryFigureOfTheIssue) {
  const ex::CorrectionEvaluation& e = tiny_evaluation();
  const nlohmann::json j = nlohmann::json::parse(ex::correction_evaluation_json(e));
  for (const std::string& method : ex::correction_method_names()) {
    SCOPED_TRACE(method);
    ASSERT_TRUE(j["methods"].contains(method));
    const nlohmann::json& m = j["methods"][method];
    for (const char* figure :
         {"roll_rms_deg", "pitch_rms_deg", "yaw_final_abs_deg", "surface_rms_m"}) {
      ASSERT_TRUE(m.contains(figure)) << figure;
      EXPECT_TRUE(m[figure].contains("p50")) << figure;
      EXPECT_TRUE(m[figure].contains("p95")) << figure;
    }
    EXPECT_TRUE(m.contains("roll_reduction"));
  }
  EXPECT_TRUE(j["truth_surface_rms_m"]["p50"].is_number());
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][1]["seed"], 6);
  EXPECT_TRUE(j["runs"][0]["methods"]["planes"].contains("surface_rms_m"));
  EXPECT_NE(ex::correction_evaluation_table(e).find("planes-thesis"), std::string::npos);
}

TEST(CorrectionEvaluation, OdometryScoresAreTheTruthsAttitude) {
  const ex::CorrectionEvaluation& e = tiny_evaluation();
  for (const ex::RunScore& r : e.runs) {
    SCOPED_TRACE("seed " + std::to_string(r.seed));
    const ex::MethodScore& odo = r.methods.at(0);
    ASSERT_EQ(odo.method, "odometry");
    ASSERT_TRUE(odo.ok) << odo.message;
    laser::PlatformSpec spec = e.options.platform;
    spec.seed = r.seed;
    spec.seconds = r.seconds;
    spec.speed_mps = r.speed_mps;
    const laser::PlatformRun run = laser::simulate_platform(spec);
    double roll2 = 0;
    const int n = static_cast<int>(std::floor(r.seconds * 20 + 1e-9));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Matrix3d R = run.truth.at(k / 20.0).linear();
      const double roll = std::atan2(R(2, 1), R(2, 2)) * 180 / M_PI;
      roll2 += roll * roll;
    }
    EXPECT_NEAR(odo.roll_rms_deg, std::sqrt(roll2 / (n + 1)), 1e-6);
    // The cloud from the true trajectory: about the range noise (1.5 cm), points off by
    // little more; every method's cloud is further off.
    EXPECT_GT(r.truth_surface_rms_m, 0.003);
    EXPECT_LT(r.truth_surface_rms_m, 0.025);
    EXPECT_LT(r.truth_point_rms_m, 0.04);
    EXPECT_GE(r.truth_point_rms_m, r.truth_surface_rms_m);
    EXPECT_GT(odo.surface_rms_m, r.truth_surface_rms_m);
  }
}
