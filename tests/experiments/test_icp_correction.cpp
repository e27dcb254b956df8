// The ICP peer of the moving-platform correction (issue 16): options, the peer's discovery,
// and the chaining and interpolation maths against scripted fake peers.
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

TEST(IcpCorrection, NameTable) {
  for (auto m : {ex::IcpMethod::kPointToPlane, ex::IcpMethod::kGeneralized})
    EXPECT_EQ(ex::parse_icp_method(ex::icp_method_name(m)), m);
  EXPECT_STREQ(ex::icp_method_name(ex::IcpMethod::kPointToPlane), "icp-point-to-plane");
  EXPECT_STREQ(ex::icp_method_name(ex::IcpMethod::kGeneralized), "icp-gicp");
  for (const char* bad : {"", "gicp", "point-to-plane", "ICP-GICP", "icp-gicp "})
    EXPECT_FALSE(ex::parse_icp_method(bad)) << bad;
}

TEST(IcpCorrection, ValidateNamesTheField) {
  EXPECT_EQ(ex::IcpOptions{}.validate(), "");
  const auto msg = [](auto edit) {
    ex::IcpOptions o;
    edit(o);
    return o.validate();
  };
  EXPECT_NE(msg([](auto& o) { o.max_correspondence_m = 0; }).find("max_correspondence_m"),
            std::string::npos);
  EXPECT_NE(msg([](auto& o) { o.max_correspondence_m = NAN; }).find("max_correspondence_m"),
            std::string::npos);
  EXPECT_NE(msg([](auto& o) { o.voxel_m = -0.1; }).find("voxel_m"), std::string::npos);
  EXPECT_EQ(msg([](auto& o) { o.voxel_m = 0; }), "");
  EXPECT_NE(msg([](auto& o) { o.normal_radius_m = INFINITY; }).find("normal_radius_m"),
            std::string::npos);
  EXPECT_NE(msg([](auto& o) { o.normal_max_nn = 2; }).find("normal_max_nn"), std::string::npos);
  EXPECT_NE(msg([](auto& o) { o.max_iterations = 0; }).find("max_iterations"), std::string::npos);
  EXPECT_NE(msg([](auto& o) { o.threads = -1; }).find("threads"), std::string::npos);
  ex::IcpOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(ex::icp_correct(motion_input({{}, {}}), curved_odometry(), "/bin/true", bad),
               std::invalid_argument);
}

TEST(IcpCorrection, FindPeerExecutable) {
  Scratch s("find");
  const std::string plain = s.path("not-executable");
  chronoscan::common::write_file_atomically(plain, "data");
  ::chmod(plain.c_str(), 0644);
  EXPECT_THROW(ex::find_icp_peer_executable(plain), std::invalid_argument);
  EXPECT_THROW(ex::find_icp_peer_executable(s.path("missing")), std::invalid_argument);
  EXPECT_THROW(ex::find_icp_peer_executable(s.dir.string()), std::invalid_argument);
  EXPECT_EQ(ex::find_icp_peer_executable("/bin/sh"), "/bin/sh");
  const std::string found = ex::find_icp_peer_executable();  // "" when Open3D was not found
  if (!found.empty()) {
    EXPECT_EQ(fs::path(found).filename(), "chronoscan-icp-peers");
    EXPECT_EQ(fs::path(found).parent_path(),
              fs::path(chronoscan::common::self_executable()).parent_path());
  }
}

TEST(IcpCorrection, AMissingPeerThrows) {
  const auto in = motion_input({{Vec3(1, 2, 0)}, {Vec3(1, 3, 0)}});
  EXPECT_THROW(ex::icp_correct(in, curved_odometry(), ""), std::runtime_error);
  EXPECT_THROW(ex::icp_correct(in, curved_odometry(), "/no/such/chronoscan-icp-peers"),
               std::runtime_error);
}

TEST(IcpCorrection, OneSubCloudKeepsTheOdometryWithoutRunningThePeer) {
  const auto odo = curved_odometry();
  const auto r = ex::icp_correct(motion_input({{Vec3(1, 2, 0)}}), odo, "/bin/false");
  const auto T = cl::odometry_trajectory(odo);
  ASSERT_EQ(r.corrected.times_s, T.times_s);
  for (std::size_t i = 0; i < T.times_s.size(); ++i)
    EXPECT_TRUE(r.corrected.T_world_vehicle[i].isApprox(T.T_world_vehicle[i], 1e-15));
  EXPECT_TRUE(r.pairs.empty());
}

// A shell-script peer returns known transforms: the chain at the mid times, the interpolated
// correction between them and the held one outside, the files the peer was given.
TEST(IcpCorrection, ChainsAndInterpolatesTheFakePeersAnswer) {
  Scratch s("fake");
  const Isometry3 T01 = cl::pose_from_xyz_rpy(Vec3(0.8, 0.3, 0.05), Vec3(1.5, -2, 10));
  const Isometry3 T12 = cl::pose_from_xyz_rpy(Vec3(0.6, -0.2, -0.03), Vec3(-1, 0.5, -6));
  const std::string json =
      "{\"seconds\": 0.25, \"pairs\": [{\"prev\": 0, \"next\": 1, "
      "\"T_prev_next\": [" +
      numbers(T01) +
      "], \"fitness\": 0.9, "
      "\"inlier_rmse\": 0.01}, {\"prev\": 1, \"next\": 2, \"T_prev_next\": [" +
      numbers(T12) + "], \"fitness\": 0.8, \"inlier_rmse\": 0.02}]}";
  const std::string peer = write_script(
      s,
      "while [ $# -gt 0 ]; do case \"$1\" in --input) in=\"$2\";; --out) out=\"$2\";; esac; "
      "shift; done\ncp -r \"$in\" " +
          s.path("given") + "\necho \"$in\" > " + s.path("dir") + "\ncat > \"$out\" <<'EOF'\n" +
          json + "\nEOF\n");
  // Mid times 0.5, 1.25, 2.0 (odometry samples); a few points each.
  std::mt19937 rng(11);
  SCOPED_TRACE("seed 11");
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<std::vector<Vec3>> pts(3);
  for (auto& p : pts)
    for (int i = 0; i < 5; ++i) p.push_back(Vec3(u(rng), u(rng), u(rng)));
  const auto in = motion_input(pts, 0.5, 0.75);
  const auto odo = curved_odometry();
  const auto r = ex::icp_correct(in, odo, peer);
  std::string peer_dir = chronoscan::common::read_file(s.path("dir"));
  peer_dir.erase(peer_dir.find_last_not_of('\n') + 1);
  EXPECT_FALSE(peer_dir.empty());
  EXPECT_FALSE(fs::exists(peer_dir)) << "the temporary directory is left: " << peer_dir;

  const auto O = [&](double t) { return cl::planar_pose(t, 0.2 * t * t, 0.3 * t); };
  const Isometry3 I0 = O(0.5), I1 = I0 * T01, I2 = I1 * T12;  // T_icp at the mid times
  ASSERT_EQ(r.pairs.size(), 2u);
  EXPECT_DOUBLE_EQ(r.seconds, 0.25);
  EXPECT_DOUBLE_EQ(r.pairs[1].fitness, 0.8);
  EXPECT_DOUBLE_EQ(r.pairs[1].inlier_rmse_m, 0.02);
  EXPECT_EQ(r.points, 15u);
  ASSERT_EQ(r.corrected.times_s.size(), odo.samples.size());
  const Isometry3 C0 = I0 * O(0.5).inverse(), C1 = I1 * O(1.25).inverse(),
                  C2 = I2 * O(2.0).inverse();
  for (std::size_t i = 0; i < odo.samples.size(); ++i) {
    const double t = odo.samples[i].t_s;
    SCOPED_TRACE("t = " + std::to_string(t));
    Isometry3 C;  // independent of slerp: R0 exp(s log(R0^T R1))
    const auto blend = [&](const Isometry3& A, const Isometry3& B, double w) {
      Eigen::AngleAxisd d(A.rotation().transpose() * B.rotation());
      d.angle() *= w;
      Isometry3 X = Isometry3::Identity();
      X.linear() = A.rotation() * d.toRotationMatrix();
      X.translation() = (1 - w) * A.translation() + w * B.translation();
      return X;
    };
    if (t <= 0.5)
      C = C0;
    else if (t <= 1.25)
      C = blend(C0, C1, (t - 0.5) / 0.75);
    else if (t <= 2.0)
      C = blend(C1, C2, (t - 1.25) / 0.75);
    else
      C = C2;
    EXPECT_TRUE(r.corrected.T_world_vehicle[i].isApprox(C * O(t), 1e-12));
    if (t == 1.25) {
      EXPECT_TRUE(r.corrected.T_world_vehicle[i].isApprox(I1, 1e-12));
    }
    if (t == 2.0) {
      EXPECT_TRUE(r.corrected.T_world_vehicle[i].isApprox(I2, 1e-12));
    }
  }
  // What the peer was given: the odometry's relative poses, each sub-cloud in its frame.
  std::istringstream pairs(chronoscan::common::read_file(s.path("given/pairs.txt")));
  for (int k = 0; k < 2; ++k) {
    const double tk = 0.5 + 0.75 * k;
    const Eigen::Matrix4d want = (O(tk).inverse() * O(tk + 0.75)).matrix();
    std::size_t a, b;
    ASSERT_TRUE(pairs >> a >> b);
    EXPECT_EQ(a, std::size_t(k));
    EXPECT_EQ(b, std::size_t(k + 1));
    for (int i = 0; i < 16; ++i) {
      double v;
      ASSERT_TRUE(pairs >> v);
      EXPECT_NEAR(v, want(i / 4, i % 4), 1e-15);
    }
  }
  const std::string bin = chronoscan::common::read_file(s.path("given/subcloud_2.bin"));
  std::vector<Vec3> want;
  cl::subcloud_points(in, in.subclouds[2], cl::odometry_trajectory(odo), 2.0, want);
  ASSERT_EQ(bin.size(), 8 + 24 * want.size());
  std::uint64_t count = 0;
  for (int i = 7; i >= 0; --i) count = (count << 8) | static_cast<unsigned char>(bin[i]);
  EXPECT_EQ(count, want.size());
  for (std::size_t i = 0; i < want.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      double v;
      std::memcpy(&v, bin.data() + 8 + 24 * i + 8 * c, 8);  // x86 and ARM: little endian
      EXPECT_EQ(v, want[i][c]);
    }
}

TEST(IcpCorrection, BadPeerOutputNamesThePeer) {
  Scratch s("bad");
  const auto in = motion_input({{Vec3(1, 2, 0)}, {Vec3(1, 3, 0)}});
  const auto odo = curved_odometry();
  const std::string args =
      "while [ $# -gt 0 ]; do case \"$1\" in --out) out=\"$2\";; esac; shift; done\n";
  for (const std::string& output :
       {std::string("not json {"), std::string("{\"seconds\": 1, \"pairs\": []}"),
        std::string(
            "{\"seconds\": 1, \"pairs\": [{\"prev\": 0, \"next\": 1, \"T_prev_next\": "
            "[2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], \"fitness\": 1, \"inlier_rmse\": 0}]}")}) {
    const std::string peer = write_script(s, args + "echo '" + output + "' > \"$out\"\n");
    try {
      ex::icp_correct(in, odo, peer);
      ADD_FAILURE() << "no exception for " << output;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("chronoscan-icp-peers (icp-point-to-plane)"),
                std::string::npos)
          << e.what();
    }
  }
  const std::string failing = write_script(s, "echo noise\necho 'it went wrong' >&2\nexit 3\n");
  try {
    ex::icp_correct(in, odo, failing);
    ADD_FAILURE() << "no exception for a failing peer";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("exit 3): it went wrong"), std::string::npos) << e.what();
  }
}
