// Shared by the ICP correction's tests: a scratch directory, hand-made sub-clouds and
// odometry, and small encoders of the peer's files (bench/peers/icp/README.md).
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/subclouds.hpp"

namespace icp_test {

namespace fs = std::filesystem;
namespace cl = chronoscan::laser;
using cl::Isometry3;
using cl::Vec3;

// A directory for one test, removed at the end.
struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::temp_directory_path() /
            ("chronoscan-icp-test-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
  std::string path(const std::string& name) const { return (dir / name).string(); }
};

inline std::string write_script(const Scratch& s, const std::string& body) {
  const std::string p = s.path("peer.sh");
  chronoscan::common::write_file_atomically(p, "#!/bin/sh\n" + body);
  ::chmod(p.c_str(), 0755);
  return p;
}

inline std::string numbers(const Isometry3& T) {
  std::ostringstream o;
  o.precision(17);
  for (int i = 0; i < 16; ++i) o << (i ? ", " : "") << T.matrix()(i / 4, i % 4);
  return o.str();
}

inline double angle_rad(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

// Sub-cloud k holds `points[k]` (vehicle frame) in one slice, over mid_k -+ 0.3 step, with
// mid_k = first_mid + k step exactly.
inline cl::MotionInput motion_input(const std::vector<std::vector<Vec3>>& points,
                                    double first_mid_s = 0.3, double step_s = 1.0) {
  cl::MotionInput in;
  for (std::size_t k = 0; k < points.size(); ++k) {
    cl::ScanSlice slice;
    cl::SubCloud sub;
    sub.t_mid_s = first_mid_s + step_s * k;
    sub.t_begin_s = sub.t_mid_s - 0.3 * step_s;
    sub.t_end_s = sub.t_mid_s + 0.3 * step_s;
    sub.first_slice = in.slices.size();
    sub.end_slice = sub.first_slice + 1;
    sub.points = points[k].size();
    for (std::size_t i = 0; i < points[k].size(); ++i) {
      slice.point_index.push_back(in.vehicle.points.size());
      in.vehicle.points.push_back(points[k][i]);
      in.vehicle.times.push_back(sub.t_begin_s + (sub.t_end_s - sub.t_begin_s) * i /
                                                     std::max<std::size_t>(1, points[k].size()));
    }
    slice.t_s = sub.t_mid_s;
    in.slices.push_back(slice);
    in.subclouds.push_back(sub);
  }
  return in;
}

inline cl::Odometry curved_odometry() {  // samples every 1/8 s: the mid times below are samples
  cl::Odometry odo;
  for (int i = 0; i <= 32; ++i) {
    const double t = i * 0.125;
    odo.samples.push_back({t, t, 0.2 * t * t, 0.3 * t, NAN, NAN});
  }
  return odo;
}

inline void write_bin(const std::string& path, const std::vector<Vec3>& points,
                      std::uint64_t count) {
  std::string b;
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<char>((count >> (8 * i)) & 0xff));
  for (const auto& p : points) b.append(reinterpret_cast<const char*>(p.data()), 24);
  chronoscan::common::write_file_atomically(path, b);
}

}  // namespace icp_test
