// The peer a user would try first for a moving platform (issue 16): register consecutive
// sub-clouds with ICP and chain the results into a corrected trajectory. The ICP itself is
// Open3D's (point-to-plane ICP and generalized ICP, Debian's libopen3d-dev), in the separate
// executable chronoscan-icp-peers (bench/peers/icp/), run as a child process on the same
// sub-clouds our method uses, so no chronoscan library links Open3D.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/subclouds.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::experiments {

enum class IcpMethod { kPointToPlane, kGeneralized };
/// "icp-point-to-plane" / "icp-gicp" (the method names in evaluation JSON).
const char* icp_method_name(IcpMethod method);
std::optional<IcpMethod> parse_icp_method(std::string_view name);

struct IcpOptions {
  IcpMethod method = IcpMethod::kPointToPlane;
  double max_correspondence_m = 0.5;  ///< Open3D's max_correspondence_distance
  double voxel_m = 0.05;              ///< voxel down-sampling before registration (0 = none)
  double normal_radius_m = 0.5;       ///< normals: KDTreeSearchParamHybrid radius ...
  int normal_max_nn = 30;             ///< ... and neighbour limit
  int max_iterations = 50;
  int threads = 0;  ///< the peer's OpenMP threads (0 = Open3D's default: every core)
  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// The peer executable: `explicit_path` if given (must be executable, else
/// std::invalid_argument naming it), else chronoscan-icp-peers next to this executable, else
/// "" (not built: Open3D was not found).
std::string find_icp_peer_executable(const std::string& explicit_path = {});

struct IcpPairResult {
  laser::Isometry3 T_prev_next;  ///< sub-cloud k+1's frame in sub-cloud k's (ICP's answer)
  double fitness = 0;            ///< Open3D's: inlier correspondences / source points
  double inlier_rmse_m = 0;
};

struct IcpCorrection {
  laser::Trajectory corrected;  ///< T_world_vehicle at the odometry's rate over the capture
  std::vector<IcpPairResult> pairs;
  double seconds = 0;      ///< the peer's registration time (its own measurement)
  std::size_t points = 0;  ///< points handed to the peer over all sub-clouds
};

/// Each sub-cloud in its own frame (odometry at its mid time, subcloud_points), ICP from the
/// odometry's relative pose as the initial guess, chained from the odometry's pose at the
/// first sub-cloud's mid time; between mid times the correction is interpolated, before
/// the first and after the last it is held. Throws std::runtime_error if `peer_exe` is empty
/// or fails (its stderr's last line), std::invalid_argument for bad options.
IcpCorrection icp_correct(const laser::MotionInput& input, const laser::Odometry& odometry,
                          const std::string& peer_exe, const IcpOptions& options = {});

}  // namespace chronoscan::experiments
