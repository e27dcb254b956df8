// The extrinsics file (docs/calib.md, "The extrinsics file"); see extrinsics_io.hpp.
#include "chronoscan/calib/extrinsics_io.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "calib_file_json.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "pose_covariance.hpp"

namespace chronoscan::calib {
namespace {

constexpr const char* kFormat = "chronoscan-extrinsics";
constexpr int kVersion = 1;
constexpr double kRadToDeg = 180.0 / M_PI;

using detail::Json;

int count_poses(const std::vector<Correspondence>& data) {
  std::set<int> poses;
  for (const Correspondence& c : data) poses.insert(c.pose);
  return static_cast<int>(poses.size());
}

Json set_json(const ExtrinsicsSetErrors& s) {
  Json j = Json::object();
  j["poses"] = s.poses;
  j["correspondences"] = s.correspondences;
  j["rms_px"] = s.rms_px;
  j["mean_px"] = detail::vector_json(s.mean_px);
  return j;
}

ExtrinsicsSetErrors read_set(const detail::JsonFileReader& r, const Json& v) {
  if (!v.is_object()) r.fail("test", "expected an object");
  ExtrinsicsSetErrors s;
  s.poses = static_cast<int>(r.integer(r.member(v, "test.", "poses"), "test.poses", 0, 1 << 20));
  s.correspondences = static_cast<std::size_t>(
      r.integer(r.member(v, "test.", "correspondences"), "test.correspondences", 0, 1 << 30));
  s.rms_px = r.number(r.member(v, "test.", "rms_px"), "test.rms_px");
  s.mean_px = r.vector<2>(r.member(v, "test.", "mean_px"), "test.mean_px");
  return s;
}

}  // namespace

ExtrinsicsFile make_extrinsics_file(const ExtrinsicsResult& result,
                                    const std::vector<Correspondence>& train) {
  ExtrinsicsFile f;
  f.T_camera_laser = result.T_camera_laser;
  f.covariance = result.covariance;
  f.converged = result.converged;
  f.rms_px = result.rms_px;
  f.sigma_px = result.sigma_px;
  f.poses = count_poses(train);
  f.correspondences = train.size();
  return f;
}

ExtrinsicsSigmas extrinsics_sigmas(const Matrix6& covariance) {
  ExtrinsicsSigmas s;
  for (int i = 0; i < 3; ++i) {
    s.rotation_deg[i] = std::sqrt(std::max(0.0, covariance(i, i))) * kRadToDeg;
    s.translation_m[i] = std::sqrt(std::max(0.0, covariance(3 + i, 3 + i)));
  }
  return s;
}

std::string format_extrinsics(const ExtrinsicsFile& file) {
  if (!detail::is_rigid(file.T_camera_laser))
    throw std::invalid_argument("ExtrinsicsFile.T_camera_laser is not a finite rigid transform");
  if (!file.covariance.allFinite())
    throw std::invalid_argument("ExtrinsicsFile.covariance must be finite");
  const ExtrinsicsSigmas s = extrinsics_sigmas(file.covariance);
  Json j = Json::object();
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["T_camera_laser"] = detail::transform_json(file.T_camera_laser);
  j["covariance"] = detail::matrix_json(file.covariance);
  j["sigma_rotation_deg"] = detail::vector_json(s.rotation_deg);
  j["sigma_translation_m"] = detail::vector_json(s.translation_m);
  j["converged"] = file.converged;
  j["rms_px"] = file.rms_px;
  j["sigma_px"] = file.sigma_px;
  j["poses"] = file.poses;
  j["correspondences"] = file.correspondences;
  if (file.test) j["test"] = set_json(*file.test);
  return detail::dump_json(j);
}

ExtrinsicsFile parse_extrinsics(std::string_view text, const std::string& name) {
  const detail::JsonFileReader r(name);
  const Json doc = r.parse(text, kFormat, kVersion);
  ExtrinsicsFile f;
  f.T_camera_laser = r.transform(r.member(doc, "", "T_camera_laser"), "T_camera_laser");
  if (const Json* v = r.optional_member(doc, "covariance"))
    f.covariance = r.covariance(*v, "covariance");
  if (const Json* v = r.optional_member(doc, "converged")) f.converged = r.boolean(*v, "converged");
  if (const Json* v = r.optional_member(doc, "rms_px")) f.rms_px = r.number(*v, "rms_px");
  if (const Json* v = r.optional_member(doc, "sigma_px")) f.sigma_px = r.number(*v, "sigma_px");
  if (const Json* v = r.optional_member(doc, "poses"))
    f.poses = static_cast<int>(r.integer(*v, "poses", 0, 1 << 20));
  if (const Json* v = r.optional_member(doc, "correspondences"))
    f.correspondences = static_cast<std::size_t>(r.integer(*v, "correspondences", 0, 1 << 30));
  if (const Json* v = r.optional_member(doc, "test")) f.test = read_set(r, *v);
  if (f.rms_px < 0) r.fail("rms_px", "must be >= 0");
  if (f.sigma_px < 0) r.fail("sigma_px", "must be >= 0");
  return f;
}

ExtrinsicsFile read_extrinsics(const std::string& path) {
  return parse_extrinsics(common::read_file_as<CalibFileError>(path), path);
}

void write_extrinsics(const std::string& path, const ExtrinsicsFile& file) {
  common::write_file_atomically(path, format_extrinsics(file));
}

}  // namespace chronoscan::calib
