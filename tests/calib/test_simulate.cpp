// The session simulator against its own truth: the target in view of both sensors, crops and
// seeds where a user would put them, the laser points on the target's planes, the images
// showing the model's colours where the truth projects, the rig and rough guess within their
// bounds, and determinism by seed.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/simulate.hpp"

namespace chronoscan::calib {
namespace {

SessionSpec fast_spec(int poses, std::uint64_t seed, bool chessboard = true) {
  SessionSpec s;
  s.poses = poses;
  s.seed = seed;
  s.supersample = 2;
  s.laser_seconds = 10;  // fast: the default 20 s is for accuracy
  s.chessboard = chessboard;
  return s;
}

const SimulatedSession& shared_session() {
  static const SimulatedSession s = simulate_session(fast_spec(3, 21));
  return s;
}

TEST(SessionSpec, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_EQ(SessionSpec{}.validate(), "");
  struct Case {
    const char* field;
    void (*mutate)(SessionSpec&);
  };
  const Case cases[] = {
      {"poses", [](SessionSpec& s) { s.poses = 0; }},
      {"range_sigma_m", [](SessionSpec& s) { s.range_sigma_m = -1; }},
      {"laser_seconds", [](SessionSpec& s) { s.laser_seconds = 0.1; }},
      {"camera", [](SessionSpec& s) { s.camera.fx = 0; }},
      {"supersample", [](SessionSpec& s) { s.supersample = 0; }},
      {"target", [](SessionSpec& s) { s.target.front_width_m = 2; }},
      {"board", [](SessionSpec& s) { s.board.cols = 0; }},
      {"min_distance_m", [](SessionSpec& s) { s.min_distance_m = 5; }},
      {"max_yaw_deg", [](SessionSpec& s) { s.max_yaw_deg = 90; }},
      {"crop_margin_m", [](SessionSpec& s) { s.crop_jitter_m = 1; }},
  };
  for (const Case& c : cases) {
    SessionSpec s;
    c.mutate(s);
    const std::string m = s.validate();
    EXPECT_NE(m.find(c.field), std::string::npos) << c.field << ": " << m;
    EXPECT_THROW(simulate_session(s), std::invalid_argument) << c.field;
  }
}

TEST(SimulateSession, TargetInViewCropAndSeedsWhereTheUserPutsThem) {
  const SimulatedSession& s = shared_session();
  SCOPED_TRACE("seed 21");
  const SessionSpec& spec = s.spec;
  ASSERT_EQ(s.poses.size(), 3u);
  ASSERT_EQ(s.truth.poses.size(), 3u);
  for (std::size_t i = 0; i < s.poses.size(); ++i) {
    const SimulatedPose& p = s.poses[i];
    const PoseTruth& t = s.truth.poses[i];
    const double range = (s.truth.T_camera_laser * t.T_laser_target.translation()).norm();
    EXPECT_GE(range, spec.min_distance_m - 1e-9);
    EXPECT_LE(range, spec.max_distance_m + 1e-9);
    for (int k = 0; k < kTargetCorners; ++k) {
      EXPECT_TRUE(p.crop.contains(t.corners_laser[k])) << "pose " << i << " corner " << k;
      EXPECT_TRUE(camera::in_image(spec.camera, t.corners_px[k]));
      const Vec2 again =
          *camera::project_rectified(spec.camera, s.truth.T_camera_laser * t.corners_laser[k]);
      EXPECT_LT((again - t.corners_px[k]).norm(), 1e-9);
    }
    // The crop is loose: at least crop_margin - crop_jitter beyond the target's board.
    const double loose = spec.crop_margin_m - spec.crop_jitter_m - 1e-9;
    const auto faces = target_faces(spec.target);
    for (const Vec3& q : faces[static_cast<int>(TargetPlane::kBack)])
      for (int a = 0; a < 3; ++a)
        for (double sign : {-1.0, 1.0})
          EXPECT_TRUE(p.crop.contains(t.T_laser_target * q + sign * loose * Vec3::Unit(a)));
    // Seeds within the jitter of the projected region centres.
    const Vec2 front = *camera::project_rectified(
        spec.camera, s.truth.T_camera_laser * (t.T_laser_target * Vec3(0, 0, spec.target.depth_m)));
    EXPECT_LE((p.seeds.front - front).cwiseAbs().maxCoeff(), spec.seed_jitter_px + 1e-9);
    // The crop holds the target's points, most of them on one of its planes.
    std::size_t inside = 0, near_plane = 0;
    const auto planes = target_planes(spec.target);
    for (const Vec3& q : p.target_cloud.points) {
      if (!p.crop.contains(q)) continue;
      ++inside;
      const Vec3 qt = t.T_laser_target.inverse() * q;
      double best = 1e9;
      for (const ModelPlane& pl : planes)
        best = std::min(best, std::abs(pl.normal.dot(qt - pl.point)));
      near_plane += best < 4 * spec.range_sigma_m;
    }
    std::cout << "pose " << i << ": " << inside << " points in the crop, " << near_plane
              << " near a target plane, " << t.mixed_returns << " mixed returns in the capture\n";
    EXPECT_GT(inside, 300u);
    EXPECT_GT(static_cast<double>(near_plane), 0.85 * static_cast<double>(inside));
    // The board capture sees the board.
    std::size_t on_board = 0;
    for (const Vec3& q : p.board_cloud.points) on_board += p.board_crop.contains(q);
    EXPECT_GT(on_board, 100u);
  }
}

TEST(SimulateSession, ImagesShowTheModelColoursWhereTheTruthProjects) {
  const SimulatedSession& s = shared_session();
  const SessionSpec& spec = s.spec;
  for (std::size_t i = 0; i < s.poses.size(); ++i) {
    const depth::Image& im = s.poses[i].target_image;
    ASSERT_EQ(im.channels, 3);
    ASSERT_EQ(im.width, spec.camera.width);
    ASSERT_EQ(im.height, spec.camera.height);
    const Isometry3 T = s.truth.T_camera_laser * s.truth.poses[i].T_laser_target;
    auto colour_at = [&](const Vec3& p_target) {
      const Vec2 px = *camera::project(spec.camera, T * p_target);  // distorted image
      const int x = static_cast<int>(std::lround(px.x())),
                y = static_cast<int>(std::lround(px.y()));
      return Vec3(im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2));
    };
    const Vec3 front = colour_at(Vec3(0, 0, spec.target.depth_m));
    const Vec3 back =
        colour_at(Vec3(-0.25 * (spec.target.base_width_m + spec.target.board_width_m), 0, 0));
    const Rgb& f = spec.target.front_rgb;
    const Rgb& b = spec.target.back_rgb;
    EXPECT_LT((front - Vec3(f[0], f[1], f[2])).norm(), 60) << front.transpose();
    EXPECT_LT((back - Vec3(b[0], b[1], b[2])).norm(), 60) << back.transpose();
  }
}

TEST(SimulateSession, RigAndRoughGuessWithinTheirBounds) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SessionSpec spec = fast_spec(1, seed, false);
    spec.supersample = 1;
    const SimulatedSession s = simulate_session(spec);
    const Vec3 centre = s.truth.T_camera_laser.inverse().translation();
    EXPECT_LE((centre - spec.camera_position_m).cwiseAbs().maxCoeff(), spec.mount_offset_m + 1e-12);
    Eigen::Matrix3d R0;
    R0 << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    const double mount_deg =
        Eigen::AngleAxisd(s.truth.T_camera_laser.linear() * R0.transpose()).angle() * 180 / M_PI;
    EXPECT_LE(mount_deg, std::sqrt(3.0) * spec.mount_rotation_deg + 1e-9);
    const PoseError g = pose_error(s.initial_T_camera_laser, s.truth.T_camera_laser);
    EXPECT_LE(g.rotation_deg, spec.guess_rotation_deg + 1e-9);
    EXPECT_LE((s.initial_T_camera_laser.translation() - s.truth.T_camera_laser.translation())
                  .cwiseAbs()
                  .maxCoeff(),
              spec.guess_translation_m + 1e-12);
  }
}

TEST(SimulateSession, SameSeedSameSessionOtherSeedOther) {
  SessionSpec spec = fast_spec(1, 5, false);
  spec.supersample = 1;
  const SimulatedSession a = simulate_session(spec), b = simulate_session(spec);
  ASSERT_EQ(a.poses[0].target_cloud.size(), b.poses[0].target_cloud.size());
  EXPECT_EQ(a.poses[0].target_cloud.points, b.poses[0].target_cloud.points);
  EXPECT_EQ(a.poses[0].target_image.data, b.poses[0].target_image.data);
  EXPECT_TRUE(a.truth.T_camera_laser.isApprox(b.truth.T_camera_laser, 0));
  spec.seed = 6;
  const SimulatedSession c = simulate_session(spec);
  EXPECT_FALSE(c.truth.T_camera_laser.isApprox(a.truth.T_camera_laser, 1e-6));
}

}  // namespace
}  // namespace chronoscan::calib
