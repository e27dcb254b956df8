// Session directories: a simulated session written and read back, the truth kept out of
// session.json, corrupt session files refused naming the file and the field, and a seeded
// 6-pose session end to end (observe_session + solve_extrinsics against the truth).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "chronoscan/calib/extrinsics.hpp"
#include "chronoscan/calib/session.hpp"
#include "chronoscan/calib/simulate.hpp"

namespace chronoscan::calib {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

class SessionDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("chronoscan-session-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

SimulatedSession small_session(int poses, std::uint64_t seed) {
  SessionSpec s;
  s.poses = poses;
  s.seed = seed;
  s.supersample = 2;
  s.laser_seconds = 10;  // fast: the default 20 s is for accuracy
  return simulate_session(s);
}

TEST(PoseXyzRpy, RoundTrips) {
  for (const PoseXyzRpy& p :
       {PoseXyzRpy{{0.1, -0.2, 0.3}, {10, -20, 170}}, PoseXyzRpy{{0, 0, 0}, {-179, 45, -90}}}) {
    const PoseXyzRpy q = to_xyz_rpy(to_isometry(p));
    EXPECT_TRUE(to_isometry(q).isApprox(to_isometry(p), 1e-12));
    EXPECT_LT((q.xyz_m - p.xyz_m).norm(), 1e-15);
  }
  const Isometry3 T = to_isometry({{1, 2, 3}, {0, 0, 90}});
  EXPECT_LT((T.linear() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-12);  // yaw about z
}

TEST_F(SessionDir, WriteReadRoundTripKeepsTheTruthApart) {
  const SimulatedSession sim = small_session(2, 3);
  write_session(dir_.string(), sim);
  for (const char* f :
       {"session.json", "camera.yaml", "target.json", "truth.json", "pose00/target.ply",
        "pose00/target.png", "pose00/seeds.txt", "pose01/board.ply", "pose01/board.png"})
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
  EXPECT_EQ(slurp(dir_ / "session.json").find("truth"), std::string::npos);
  EXPECT_NE(slurp(dir_ / "truth.json").find("T_camera_laser"), std::string::npos);

  const Session s = read_session(dir_.string());
  EXPECT_EQ(s.dir, dir_.string());
  ASSERT_EQ(s.poses.size(), 2u);
  EXPECT_EQ(s.camera.width, sim.spec.camera.width);
  EXPECT_DOUBLE_EQ(s.camera.fx, sim.spec.camera.fx);
  EXPECT_DOUBLE_EQ(s.camera.dist.k1, sim.spec.camera.dist.k1);
  EXPECT_DOUBLE_EQ(s.target.depth_m, sim.spec.target.depth_m);
  EXPECT_EQ(s.board.cols, sim.spec.board.cols);
  EXPECT_TRUE(s.initial_T_camera_laser.isApprox(sim.initial_T_camera_laser, 1e-9));
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(s.poses[i].crop.min.isApprox(sim.poses[i].crop.min, 1e-15));
    EXPECT_TRUE(s.poses[i].crop.max.isApprox(sim.poses[i].crop.max, 1e-15));
    ASSERT_TRUE(s.poses[i].seeds && s.poses[i].board_crop && s.poses[i].board_image);
    const RegionSeeds seeds = read_region_seeds((dir_ / *s.poses[i].seeds).string());
    EXPECT_LT((seeds.front - sim.poses[i].seeds.front).norm(), 1e-12);
    EXPECT_LT((seeds.back - sim.poses[i].seeds.back).norm(), 1e-12);
  }
  // format_session_json reads back to the same session.
  spit(dir_ / "session.json", format_session_json(s));
  const Session again = read_session(dir_.string());
  EXPECT_EQ(again.poses[1].laser, s.poses[1].laser);
  EXPECT_TRUE(again.initial_T_camera_laser.isApprox(s.initial_T_camera_laser, 1e-12));
}

TEST_F(SessionDir, CorruptSessionFilesNameTheFileAndField) {
  SessionSpec spec;
  spec.poses = 1;
  spec.supersample = 1;
  spec.laser_seconds = 2.4;
  spec.chessboard = false;
  write_session(dir_.string(), simulate_session(spec));
  const std::string good = slurp(dir_ / "session.json");
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  struct Case {
    std::string text, field;
  };
  const Case cases[] = {
      {"{", "invalid JSON"},
      {"[]", "top level"},
      {replaced("\"camera\": \"camera.yaml\"", "\"camera\": 3"), "camera"},
      {replaced("\"camera\": \"camera.yaml\"", "\"camera\": \"nope.yaml\""), "nope.yaml"},
      {replaced("\"target\": \"target.json\",", ""), "target"},
      {replaced("\"cols\": 9", "\"cols\": 1"), "board.cols"},
      {replaced("\"poses\": [", "\"poses\": 5, \"x\": ["), "x: unknown key"},
      {replaced("\"laser\": \"pose00/target.ply\",", ""), "poses[0].laser"},
      {replaced("\"image\": \"pose00/target.png\"", "\"image\": \"\""), "poses[0].image"},
      {replaced("\"crop\": [", "\"crop\": [1, "), "poses[0].crop"},
      {replaced("\"xyz_m\"", "\"xyz\""), "initial_T_camera_laser"},
      {replaced("\"laser\":", "\"board_laser\": \"b.ply\", \"laser\":"), "poses[0].board_image"},
  };
  for (const Case& c : cases) {
    spit(dir_ / "session.json", c.text);
    try {
      read_session(dir_.string());
      ADD_FAILURE() << "accepted: " << c.field;
    } catch (const CalibFileError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(c.field), std::string::npos) << m;
      if (c.field != "nope.yaml") {
        EXPECT_NE(m.find("session.json"), std::string::npos) << m;
      }
    }
  }
  fs::remove(dir_ / "session.json");
  EXPECT_THROW(read_session(dir_.string()), CalibFileError);
}

TEST_F(SessionDir, SixPoseSessionEndToEndRecoversTheTruth) {
  SessionSpec spec;
  spec.poses = 6;
  spec.seed = 7;
  spec.supersample = 2;
  spec.laser_seconds = 10;
  spec.chessboard = false;
  SCOPED_TRACE("seed 7, 6 poses");
  const SimulatedSession sim = simulate_session(spec);
  write_session(dir_.string(), sim);
  const Session session = read_session(dir_.string());
  const std::vector<PoseObservation> obs = observe_session(session, {});
  ASSERT_EQ(obs.size(), 6u);
  for (const PoseObservation& o : obs) {
    EXPECT_TRUE(o.laser.ok) << "pose " << o.pose << ": " << o.laser.message;
    EXPECT_TRUE(o.image.ok) << "pose " << o.pose << ": " << o.image.message;
    if (!o.ok()) continue;
    double laser_mm = 0, image_px = 0;
    for (int k = 0; k < kTargetCorners; ++k) {
      laser_mm = std::max(
          laser_mm,
          1e3 * (o.laser.corners_laser[k] - sim.truth.poses[o.pose].corners_laser[k]).norm());
      image_px = std::max(image_px,
                          (o.image.corners_px[k] - sim.truth.poses[o.pose].corners_px[k]).norm());
    }
    std::cout << "pose " << o.pose << ": worst corner " << laser_mm << " mm (laser), " << image_px
              << " px (image)\n";
  }
  const std::vector<Correspondence> c = correspondences(obs);
  ExtrinsicsOptions eo;
  eo.initial_T_camera_laser = session.initial_T_camera_laser;
  const ExtrinsicsResult r = solve_extrinsics(c, session.camera, eo);
  ASSERT_TRUE(r.converged) << r.message;
  const PoseError e = pose_error(r.T_camera_laser, sim.truth.T_camera_laser);
  std::cout << "6 poses: rotation error " << e.rotation_deg << " deg, translation error "
            << 1e3 * e.translation_m << " mm, training RMS " << r.rms_px << " px\n";
  EXPECT_LT(e.rotation_deg, 0.2);
  EXPECT_LT(e.translation_m, 0.01);
}

}  // namespace
}  // namespace chronoscan::calib
