// The ICP peer of the moving-platform correction (issue 16) with Open3D's real peer, when it
// was built: known transforms between room-corner sub-clouds, and hostile input.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"
#include "chronoscan/experiments/icp_correction.hpp"
#include "experiments/icp_test_support.hpp"

namespace fs = std::filesystem;
namespace ex = chronoscan::experiments;
namespace cl = chronoscan::laser;
using cl::Isometry3;
using cl::Vec3;
using namespace icp_test;

namespace {

// A room corner in the world frame: floor z = -0.5, walls x = 0 and y = 0, a box's face.
std::vector<Vec3> room_points(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.003);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) {
    const double c = u(rng), a = 8 * u(rng), b = -0.5 + 3 * u(rng);
    Vec3 p = c < 0.4   ? Vec3(8 * u(rng), 8 * u(rng), -0.5)
             : c < 0.7 ? Vec3(0, a, b)
             : c < 0.9 ? Vec3(a, 0, b)
                       : Vec3(5 + u(rng), 6, -0.5 + u(rng));
    out.push_back(p + Vec3(noise(rng), noise(rng), noise(rng)));
  }
  return out;
}

}  // namespace

// Three sub-clouds of a room corner seen from known 6-DOF poses P_k; the odometry is their
// planar part, perturbed by up to 8 cm and 1.5 degrees. Both Open3D methods must recover
// P_k^-1 P_(k+1) to millimetres and hundredths of a degree from the odometry's guess.
TEST(IcpPeer, OpenThreeDRecoversKnownTransformsFromARoomCorner) {
  const std::string peer = ex::find_icp_peer_executable();
  if (peer.empty()) GTEST_SKIP() << "chronoscan-icp-peers was not built (needs libopen3d-dev)";
  const unsigned seed = 5;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Isometry3> P;
  std::vector<std::vector<Vec3>> pts;
  cl::Odometry odo;
  for (int k = 0; k < 3; ++k) {
    const double x = 4 + 0.4 * k, y = 3.5 + 0.3 * k, yaw = 0.6 + 0.08 * k;
    P.push_back(cl::planar_pose(x, y, yaw) *
                cl::pose_from_xyz_rpy(Vec3::Zero(), Vec3(1.5 * u(rng), 1.5 * u(rng), 0)));
    std::vector<Vec3> v;
    for (const auto& p : room_points(rng, 3000)) v.push_back(P.back().inverse() * p);
    pts.push_back(v);
    const double dx = 0.08 * u(rng), dy = 0.08 * u(rng), dyaw = 0.026 * u(rng);
    for (double t : {k + 0.0, k + 0.6}) odo.samples.push_back({t, x + dx, y + dy, yaw + dyaw});
  }
  const auto in = motion_input(pts);
  for (auto m : {ex::IcpMethod::kPointToPlane, ex::IcpMethod::kGeneralized}) {
    SCOPED_TRACE(ex::icp_method_name(m));
    ex::IcpOptions o;
    o.method = m;
    o.threads = 1;
    // Seed 5 gives 2.2 mm, 0.053 deg (point-to-plane, its normals blur the room's edges) and
    // 0.4 mm, 0.008 deg (GICP), from 90-110 mm and 2.8-3.9 deg off.
    const bool gicp = m == ex::IcpMethod::kGeneralized;
    const double tol_m = gicp ? 1.5e-3 : 5e-3, tol_deg = gicp ? 0.03 : 0.1;
    const auto r = ex::icp_correct(in, odo, peer, o);
    ASSERT_EQ(r.pairs.size(), 2u);
    EXPECT_EQ(r.points, 9000u);
    EXPECT_GT(r.seconds, 0);
    const auto O = [&](int k) { return cl::odometry_trajectory(odo).at(k + 0.3); };
    for (int k = 0; k < 2; ++k) {
      const Isometry3 truth = P[k].inverse() * P[k + 1];
      const Isometry3 init_err = (O(k).inverse() * O(k + 1)).inverse() * truth;
      EXPECT_GT(init_err.translation().norm() + angle_rad(init_err.rotation()), 0.03);
      const Isometry3 err = r.pairs[k].T_prev_next.inverse() * truth;
      EXPECT_LT(err.translation().norm(), tol_m) << "pair " << k;
      EXPECT_LT(angle_rad(err.rotation()) * 180 / M_PI, tol_deg) << "pair " << k;
      EXPECT_GT(r.pairs[k].fitness, 0.9);
    }
    // After the last mid time the correction is held: the last sample is T_icp(t_2).
    const Isometry3 want = O(0) * P[0].inverse() * P[2];
    const Isometry3 err = r.corrected.T_world_vehicle.back().inverse() * want;
    EXPECT_LT(err.translation().norm(), 5e-3);
    EXPECT_LT(angle_rad(err.rotation()) * 180 / M_PI, 0.1);
  }
}

// Hostile input: the real peer exits with status 1 and a message, writes nothing, never crashes.
TEST(IcpPeer, TheRealPeerRejectsBadInput) {
  const std::string peer = ex::find_icp_peer_executable();
  if (peer.empty()) GTEST_SKIP() << "chronoscan-icp-peers was not built (needs libopen3d-dev)";
  Scratch s("hostile");
  const std::vector<Vec3> ten(10, Vec3(1, 2, 3));
  const std::string pairs = "0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n";
  struct Case {
    const char* name;
    std::string bin1;  // subcloud_1.bin's contents ("" = missing)
    std::string pairs_txt;
    const char* expect;
  };
  std::string nan_bin;
  {
    std::vector<Vec3> bad = ten;
    bad[4].y() = NAN;
    write_bin(s.path("x"), bad, 10);
    nan_bin = chronoscan::common::read_file(s.path("x"));
  }
  write_bin(s.path("x"), ten, 11);
  const std::string miscounted = chronoscan::common::read_file(s.path("x"));
  write_bin(s.path("x"), ten, 10);
  const std::string good = chronoscan::common::read_file(s.path("x"));
  const std::vector<Case> cases = {
      {"count", miscounted, pairs, "does not match the size"},
      {"nan", nan_bin, pairs, "point 4 is not finite"},
      {"missing", "", pairs, "subcloud_1.bin: cannot open"},
      {"scaled", good, "0 1 2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n", "not a rigid transform"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path dir = s.dir / c.name;
    fs::create_directories(dir);
    write_bin((dir / "subcloud_0.bin").string(), ten, 10);
    if (!c.bin1.empty())
      chronoscan::common::write_file_atomically((dir / "subcloud_1.bin").string(), c.bin1);
    chronoscan::common::write_file_atomically((dir / "pairs.txt").string(), c.pairs_txt);
    const std::string out = (dir / "out.json").string(), log = (dir / "log").string();
    auto child = chronoscan::common::ChildProcess::start(
        {peer, "--method", "gicp", "--input", dir.string(), "--out", out}, log);
    EXPECT_EQ(child.wait(std::chrono::seconds(30)), 1);
    const std::string text = chronoscan::common::read_file(log);
    EXPECT_NE(text.find("chronoscan-icp-peers: error:"), std::string::npos) << text;
    EXPECT_NE(text.find(c.expect), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(out));
  }
}
