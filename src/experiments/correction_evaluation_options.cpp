// The evaluation's options (correction_evaluation.hpp): the method names, the ICP peers'
// tuned settings and validation.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "chronoscan/experiments/correction_evaluation.hpp"

namespace chronoscan::experiments {
namespace {

// A nested Options' message under `field`: "platform.seconds must be ..." for
// "PlatformSpec.seconds must be ...", "planes.lines.min_points: ..." for "lines.min_points: ...".
std::string nested(const std::string& field, const std::string& message) {
  const std::size_t dot = message.find('.'), space = message.find(' ');
  const bool typed = dot != std::string::npos && dot < space &&
                     std::isupper(static_cast<unsigned char>(message[0]));
  return field + "." + (typed ? message.substr(dot + 1) : message);
}

}  // namespace

IcpOptions tuned_icp_options(IcpMethod method) {
  // The grid (mean over the 5 tuning runs of roll RMS + pitch RMS + final |yaw|, degrees;
  // odometry: 13.8): point-to-plane 5.41-5.79, best at 0.25 m / 0.15 m; GICP 6.09-7.28, best
  // at 1.0 m / none. See docs/results.md.
  IcpOptions o;
  o.method = method;
  if (method == IcpMethod::kPointToPlane) {
    o.max_correspondence_m = 0.25;
    o.voxel_m = 0.15;
  } else {
    o.max_correspondence_m = 1.0;
    o.voxel_m = 0;
  }
  return o;
}

std::vector<std::string> correction_method_names() {
  return {"odometry", "planes", "planes-thesis", "icp-point-to-plane", "icp-gicp"};
}

std::string CorrectionEvaluationOptions::validate() const {
  if (runs < 1) return "runs: must be >= 1";
  if (!(seconds > 0) || !std::isfinite(seconds)) return "seconds: must be > 0";
  if (!std::isfinite(seconds_max) || seconds_max < 0) return "seconds_max: must be >= 0";
  if (!(speed_mps > 0) || !std::isfinite(speed_mps)) return "speed_mps: must be > 0";
  if (scene.empty()) return "scene: must not be empty";
  if (methods.empty()) return "methods: must not be empty";
  const std::vector<std::string> known = correction_method_names();
  std::set<std::string> seen;
  for (const std::string& m : methods) {
    if (std::find(known.begin(), known.end(), m) == known.end())
      return "methods: unknown method \"" + m + "\"";
    if (!seen.insert(m).second) return "methods: \"" + m + "\" given twice";
  }
  laser::PlatformSpec p = platform;
  p.seconds = std::max(seconds, seconds_max);
  p.speed_mps = speed_mps;
  if (std::string e = p.validate(); !e.empty()) return nested("platform", e);
  if (platform.margin_s < std::max(0.0, capture.encoder_lead_s))
    return "platform.margin_s: must cover capture.encoder_lead_s (the log starts that early)";
  laser::CaptureSpec c = capture;
  c.scene = scene;
  c.seconds = p.seconds;
  if (std::string e = c.validate(); !e.empty()) return nested("capture", e);
  if (std::string e = planes.validate(); !e.empty()) return nested("planes", e);
  if (std::string e = icp_point_to_plane.validate(); !e.empty())
    return nested("icp_point_to_plane", e);
  if (std::string e = icp_gicp.validate(); !e.empty()) return nested("icp_gicp", e);
  if (!(max_surface_range_m > 0)) return "max_surface_range_m: must be > 0";
  if (threads < 0) return "threads: must be >= 0";
  return {};
}

}  // namespace chronoscan::experiments
