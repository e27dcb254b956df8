// Corner files of the two locators (docs/calib.md, "Corner files"); see corner_files.hpp.
#include "chronoscan/calib/corner_files.hpp"

#include <stdexcept>

#include "calib_file_json.hpp"
#include "chronoscan/common/atomic_file.hpp"

namespace chronoscan::calib {
namespace {

constexpr const char* kLaserFormat = "chronoscan-target-laser-corners";
constexpr const char* kImageFormat = "chronoscan-target-image-corners";
constexpr int kVersion = 1;
constexpr std::int64_t kMaxCount = std::int64_t{1} << 40;

using detail::Json;

std::string read_text(const std::string& path) {
  try {
    return common::read_file(path);
  } catch (const std::runtime_error& e) {
    throw CalibFileError(e.what());
  }
}

std::size_t count(const detail::JsonFileReader& r, const Json& doc, const char* key) {
  const Json* v = r.optional_member(doc, key);
  return v ? static_cast<std::size_t>(r.integer(*v, key, 0, kMaxCount)) : 0;
}

void read_plane_points(const detail::JsonFileReader& r, const Json& v,
                       std::array<std::size_t, kTargetPlanes>& out) {
  if (!v.is_object()) r.fail("plane_points", "expected an object of plane names");
  for (const auto& item : v.items()) {
    int plane = -1;
    for (int p = 0; p < kTargetPlanes; ++p)
      if (item.key() == target_plane_name(static_cast<TargetPlane>(p))) plane = p;
    if (plane < 0)
      r.fail("plane_points",
             "unknown plane '" + item.key() + "' (expected front, back, top, bottom, left, right)");
    out[static_cast<std::size_t>(plane)] = static_cast<std::size_t>(
        r.integer(item.value(), "plane_points." + item.key(), 0, kMaxCount));
  }
}

}  // namespace

std::string format_laser_corners(const TargetLaserResult& result, const std::string& source) {
  if (!result.ok) throw std::invalid_argument("format_laser_corners: the target was not located");
  Json j = Json::object();
  j["format"] = kLaserFormat;
  j["version"] = kVersion;
  j["source"] = source;
  Json corners = Json::array();
  for (const Vec3& c : result.corners_laser) {
    if (!c.allFinite()) throw std::invalid_argument("format_laser_corners: non-finite corner");
    corners.push_back(detail::vector_json(c));
  }
  j["corners_laser"] = corners;
  j["T_laser_target"] = detail::transform_json(result.T_laser_target);
  j["covariance"] = detail::matrix_json(result.covariance);
  Json planes = Json::object();
  for (int p = 0; p < kTargetPlanes; ++p)
    planes[target_plane_name(static_cast<TargetPlane>(p))] =
        result.plane_points[static_cast<std::size_t>(p)];
  j["plane_points"] = planes;
  j["rms_m"] = result.rms_m;
  j["iterations"] = result.iterations;
  j["cropped_points"] = result.cropped_points;
  j["ransac_planes"] = result.ransac_planes;
  j["gated_out"] = result.gated_out;
  return detail::dump_json(j);
}

std::string format_image_corners(const TargetImageResult& result, const std::string& source) {
  if (!result.ok) throw std::invalid_argument("format_image_corners: the target was not located");
  Json j = Json::object();
  j["format"] = kImageFormat;
  j["version"] = kVersion;
  j["source"] = source;
  Json corners = Json::array();
  for (const Vec2& c : result.corners_px) {
    if (!c.allFinite()) throw std::invalid_argument("format_image_corners: non-finite corner");
    corners.push_back(detail::vector_json(c));
  }
  j["corners_px"] = corners;
  Json rms = Json::array();
  for (double v : result.line_rms_px) rms.push_back(v);
  j["line_rms_px"] = rms;
  j["front_region_px"] = result.front_region_px;
  j["back_region_px"] = result.back_region_px;
  return detail::dump_json(j);
}

TargetLaserResult parse_laser_corners(std::string_view text, const std::string& name) {
  const detail::JsonFileReader r(name);
  const Json doc = r.parse(text, kLaserFormat, kVersion);
  TargetLaserResult out;
  const Eigen::Matrix<double, kTargetCorners, 3> corners =
      r.matrix<kTargetCorners, 3>(r.member(doc, "", "corners_laser"), "corners_laser");
  for (int i = 0; i < kTargetCorners; ++i)
    out.corners_laser[static_cast<std::size_t>(i)] = corners.row(i).transpose();
  if (const Json* v = r.optional_member(doc, "T_laser_target"))
    out.T_laser_target = r.transform(*v, "T_laser_target");
  if (const Json* v = r.optional_member(doc, "covariance"))
    out.covariance = r.covariance(*v, "covariance");
  if (const Json* v = r.optional_member(doc, "plane_points"))
    read_plane_points(r, *v, out.plane_points);
  if (const Json* v = r.optional_member(doc, "rms_m")) out.rms_m = r.number(*v, "rms_m");
  if (const Json* v = r.optional_member(doc, "iterations"))
    out.iterations = static_cast<int>(r.integer(*v, "iterations", 0, 1 << 30));
  out.cropped_points = count(r, doc, "cropped_points");
  out.ransac_planes = count(r, doc, "ransac_planes");
  out.gated_out = count(r, doc, "gated_out");
  out.ok = true;
  return out;
}

TargetImageResult parse_image_corners(std::string_view text, const std::string& name) {
  const detail::JsonFileReader r(name);
  const Json doc = r.parse(text, kImageFormat, kVersion);
  TargetImageResult out;
  const Eigen::Matrix<double, kTargetCorners, 2> corners =
      r.matrix<kTargetCorners, 2>(r.member(doc, "", "corners_px"), "corners_px");
  for (int i = 0; i < kTargetCorners; ++i)
    out.corners_px[static_cast<std::size_t>(i)] = corners.row(i).transpose();
  if (const Json* v = r.optional_member(doc, "line_rms_px")) {
    const Eigen::Matrix<double, kTargetCorners, 1> rms =
        r.vector<kTargetCorners>(*v, "line_rms_px");
    for (int i = 0; i < kTargetCorners; ++i) out.line_rms_px[static_cast<std::size_t>(i)] = rms[i];
  }
  out.front_region_px = count(r, doc, "front_region_px");
  out.back_region_px = count(r, doc, "back_region_px");
  out.ok = true;
  return out;
}

TargetLaserResult read_laser_corners(const std::string& path) {
  return parse_laser_corners(read_text(path), path);
}

TargetImageResult read_image_corners(const std::string& path) {
  return parse_image_corners(read_text(path), path);
}

}  // namespace chronoscan::calib
