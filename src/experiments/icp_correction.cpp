// The ICP peer of the moving-platform correction (issue 16, thesis sec. 4.1): consecutive
// sub-clouds registered by Open3D in the child process chronoscan-icp-peers
// (bench/peers/icp/README.md has its file formats), chained into a corrected trajectory.
#include "chronoscan/experiments/icp_correction.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"

namespace chronoscan::experiments {

namespace fs = std::filesystem;
using laser::Isometry3;
using laser::Vec3;
using nlohmann::json;

namespace {

constexpr auto kPeerTimeout = std::chrono::seconds(600);
constexpr const char* kPeerName = "chronoscan-icp-peers";

// A private directory for the peer's files, removed with everything in it on every path out.
struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "chronoscan-icp-XXXXXX").string();
    if (!::mkdtemp(tmpl.data()))
      throw std::runtime_error("cannot create a temporary directory for " + std::string(kPeerName));
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

void put_f64(std::string& out, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(out, bits);
}

// subcloud_<k>.bin: little-endian u64 count, then count x (x, y, z) f64.
void write_subcloud(const std::string& path, const std::vector<Vec3>& points) {
  std::string bytes;
  bytes.reserve(8 + 24 * points.size());
  put_u64(bytes, points.size());
  for (const auto& p : points)
    for (int i = 0; i < 3; ++i) put_f64(bytes, p[i]);
  common::write_file_atomically(path, bytes);
}

std::string format_number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// A rotation read from text, projected back onto SO(3) (17 digits leave ~1e-16 of drift).
Isometry3 rigid_from_row_major(const json& values, const std::string& what) {
  if (!values.is_array() || values.size() != 16)
    throw std::runtime_error(what + ": not 16 numbers");
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) {
    M(i / 4, i % 4) = values.at(i).get<double>();
    if (!std::isfinite(M(i / 4, i % 4))) throw std::runtime_error(what + ": not finite");
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw std::runtime_error(what + ": not a rigid transform");
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

// The stages of icp_correct, with their state.
struct IcpRun {
  const laser::MotionInput& input;
  const std::string& peer_exe;
  const IcpOptions& options;
  laser::Trajectory odometry;    // T_odo(t): planar poses at the odometry's samples
  std::vector<double> mid_s;     // each sub-cloud's mid time
  std::vector<Isometry3> T_odo;  // T_odo(mid_s[k])
  std::vector<Isometry3> T_icp;  // T_world_k chained from the registrations
  IcpCorrection out;

  std::string peer_label() const {
    return std::string(kPeerName) + " (" + icp_method_name(options.method) + ")";
  }

  // Each sub-cloud in its own frame at its mid time; the initial guesses from the odometry.
  void write_inputs(const std::string& dir) {
    std::vector<Vec3> points;
    for (std::size_t k = 0; k < input.subclouds.size(); ++k) {
      const auto& sub = input.subclouds[k];
      mid_s.push_back(sub.t_mid_s);
      T_odo.push_back(odometry.at(sub.t_mid_s));
      laser::subcloud_points(input, sub, odometry, sub.t_mid_s, points);
      out.points += points.size();
      write_subcloud(dir + "/subcloud_" + std::to_string(k) + ".bin", points);
    }
    std::string pairs;
    for (std::size_t k = 0; k + 1 < T_odo.size(); ++k) {
      const Eigen::Matrix4d T = (T_odo[k].inverse() * T_odo[k + 1]).matrix();
      pairs += std::to_string(k) + " " + std::to_string(k + 1);
      for (int i = 0; i < 16; ++i) pairs += " " + format_number(T(i / 4, i % 4));
      pairs += "\n";
    }
    common::write_file_atomically(dir + "/pairs.txt", pairs);
  }

  std::vector<std::string> peer_argv(const std::string& dir) const {
    const bool gicp = options.method == IcpMethod::kGeneralized;
    return {peer_exe,
            "--method",
            gicp ? "gicp" : "point-to-plane",
            "--input",
            dir,
            "--out",
            dir + "/results.json",
            "--max-correspondence",
            format_number(options.max_correspondence_m),
            "--voxel",
            format_number(options.voxel_m),
            "--normal-radius",
            format_number(options.normal_radius_m),
            "--normal-max-nn",
            std::to_string(options.normal_max_nn),
            "--max-iterations",
            std::to_string(options.max_iterations),
            "--threads",
            std::to_string(options.threads)};
  }

  void run_peer(const std::string& dir) {
    const std::string log = dir + "/peer.log";
    auto child = common::ChildProcess::start(peer_argv(dir), log);
    const auto status = child.wait(kPeerTimeout);
    if (!status) {
      child.stop(std::chrono::milliseconds(0));
      throw std::runtime_error(peer_label() + ": no result after " +
                               std::to_string(kPeerTimeout.count()) + " s");
    }
    if (*status != 0)
      throw std::runtime_error(peer_label() + " failed (exit " + std::to_string(*status) +
                               "): " + common::last_line_of(log));
  }

  void read_results(const std::string& path) {
    try {
      const json j = json::parse(common::read_file(path));
      out.seconds = j.at("seconds").get<double>();
      const json& pairs = j.at("pairs");
      if (!pairs.is_array() || pairs.size() + 1 != T_odo.size())
        throw std::runtime_error("expected " + std::to_string(T_odo.size() - 1) + " pairs");
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        const json& p = pairs[k];
        const std::string what = "pair " + std::to_string(k);
        if (p.at("prev").get<std::size_t>() != k || p.at("next").get<std::size_t>() != k + 1)
          throw std::runtime_error(what + ": not sub-clouds " + std::to_string(k) + ", " +
                                   std::to_string(k + 1));
        IcpPairResult r;
        r.T_prev_next = rigid_from_row_major(p.at("T_prev_next"), what + " T_prev_next");
        r.fitness = p.at("fitness").get<double>();
        r.inlier_rmse_m = p.at("inlier_rmse").get<double>();
        if (!std::isfinite(r.fitness) || !std::isfinite(r.inlier_rmse_m))
          throw std::runtime_error(what + ": fitness or inlier_rmse not finite");
        out.pairs.push_back(r);
      }
      if (!std::isfinite(out.seconds)) throw std::runtime_error("seconds not finite");
    } catch (const std::exception& e) {  // json::exception or ours
      throw std::runtime_error(peer_label() + ": bad output " + path + ": " + e.what());
    }
  }

  // T_world_k = T_world_(k-1) * T_prev_next from the odometry's pose at the first mid time.
  void chain() {
    if (T_odo.empty()) return;
    T_icp.push_back(T_odo.front());
    for (const auto& p : out.pairs) T_icp.push_back(T_icp.back() * p.T_prev_next);
  }

  // C(t) = T_icp(t_k) T_odo(t_k)^-1 interpolated between mid times (translation linearly,
  // rotation by slerp), held outside them, applied on the left of T_odo(t).
  Isometry3 correction_at(double t_s) const {
    if (T_icp.empty()) return Isometry3::Identity();
    const auto C = [&](std::size_t k) { return Isometry3(T_icp[k] * T_odo[k].inverse()); };
    if (t_s <= mid_s.front()) return C(0);
    if (t_s >= mid_s.back()) return C(mid_s.size() - 1);
    const std::size_t k1 = std::upper_bound(mid_s.begin(), mid_s.end(), t_s) - mid_s.begin();
    const std::size_t k0 = k1 - 1;
    const double s = (t_s - mid_s[k0]) / (mid_s[k1] - mid_s[k0]);
    const Isometry3 C0 = C(k0), C1 = C(k1);
    Isometry3 Ct = Isometry3::Identity();
    Ct.translation() = (1 - s) * C0.translation() + s * C1.translation();
    Ct.linear() = Eigen::Quaterniond(C0.rotation())
                      .slerp(s, Eigen::Quaterniond(C1.rotation()))
                      .toRotationMatrix();
    return Ct;
  }

  void build_trajectory() {
    out.corrected.times_s = odometry.times_s;
    out.corrected.T_world_vehicle.clear();
    for (std::size_t i = 0; i < odometry.times_s.size(); ++i)
      out.corrected.T_world_vehicle.push_back(correction_at(odometry.times_s[i]) *
                                              odometry.T_world_vehicle[i]);
  }
};

}  // namespace

const char* icp_method_name(IcpMethod method) {
  return method == IcpMethod::kGeneralized ? "icp-gicp" : "icp-point-to-plane";
}

std::optional<IcpMethod> parse_icp_method(std::string_view name) {
  if (name == "icp-point-to-plane") return IcpMethod::kPointToPlane;
  if (name == "icp-gicp") return IcpMethod::kGeneralized;
  return std::nullopt;
}

std::string IcpOptions::validate() const {
  const auto in = [](double v, double lo, double hi) {
    return std::isfinite(v) && v >= lo && v <= hi;
  };
  if (method != IcpMethod::kPointToPlane && method != IcpMethod::kGeneralized)
    return "IcpOptions.method is not a known method";
  if (!in(max_correspondence_m, 1e-9, 1e6) || max_correspondence_m <= 0)
    return "IcpOptions.max_correspondence_m must be > 0 and <= 1e6";
  if (!in(voxel_m, 0, 1e6)) return "IcpOptions.voxel_m must be >= 0 (0 = none) and <= 1e6";
  if (!in(normal_radius_m, 1e-9, 1e6) || normal_radius_m <= 0)
    return "IcpOptions.normal_radius_m must be > 0 and <= 1e6";
  if (normal_max_nn < 3 || normal_max_nn > 100000)
    return "IcpOptions.normal_max_nn must be in [3, 100000]";
  if (max_iterations < 1 || max_iterations > 1000000)
    return "IcpOptions.max_iterations must be in [1, 1000000]";
  if (threads < 0 || threads > 4096) return "IcpOptions.threads must be in [0, 4096] (0 = default)";
  return {};
}

std::string find_icp_peer_executable(const std::string& explicit_path) {
  return common::find_sibling_executable(explicit_path, kPeerName, "ICP peer executable");
}

IcpCorrection icp_correct(const laser::MotionInput& input, const laser::Odometry& odometry,
                          const std::string& peer_exe, const IcpOptions& options) {
  if (const auto msg = options.validate(); !msg.empty()) throw std::invalid_argument(msg);
  if (peer_exe.empty())
    throw std::runtime_error(std::string(icp_method_name(options.method)) + ": " + kPeerName +
                             " is not built (it needs Open3D: libopen3d-dev)");
  IcpRun run{input, peer_exe, options, laser::odometry_trajectory(odometry), {}, {}, {}, {}};
  if (input.subclouds.size() >= 2) {
    const TempDir dir;
    run.write_inputs(dir.path);
    run.run_peer(dir.path);
    run.read_results(dir.path + "/results.json");
  } else {
    for (const auto& sub : input.subclouds) {  // nothing to register: the odometry as it is
      run.mid_s.push_back(sub.t_mid_s);
      run.T_odo.push_back(run.odometry.at(sub.t_mid_s));
    }
  }
  run.chain();
  run.build_trajectory();
  return std::move(run.out);
}

}  // namespace chronoscan::experiments
