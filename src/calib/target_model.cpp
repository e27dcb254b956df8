// The truncated-pyramid calibration target (thesis sec. 4.2.2, fig. 4.10): its corners,
// planes and faces in the target frame, and its JSON model file.
#include "chronoscan/calib/target_model.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "chronoscan/common/atomic_file.hpp"

namespace chronoscan::calib {

namespace {

using Json = nlohmann::json;

struct SizeField {
  const char* name;
  double TargetModel::*member;
};
constexpr SizeField kSizeFields[] = {
    {"front_width_m", &TargetModel::front_width_m},
    {"front_height_m", &TargetModel::front_height_m},
    {"base_width_m", &TargetModel::base_width_m},
    {"base_height_m", &TargetModel::base_height_m},
    {"depth_m", &TargetModel::depth_m},
    {"board_width_m", &TargetModel::board_width_m},
    {"board_height_m", &TargetModel::board_height_m},
};
struct ColourField {
  const char* name;
  Rgb TargetModel::*member;
};
constexpr ColourField kColourFields[] = {
    {"front_rgb", &TargetModel::front_rgb},
    {"back_rgb", &TargetModel::back_rgb},
    {"side_rgb", &TargetModel::side_rgb},
};

std::string ordered(const char* small, double a, const char* big, double b) {
  if (a < b) return {};
  return std::string("TargetModel.") + small + " must be < " + big;
}

[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw CalibFileError(name + ": " + what);
}

double read_size(const Json& value, const std::string& name, const std::string& field) {
  if (!value.is_number()) fail(name, field + " must be a number");
  const double v = value.get<double>();
  if (!std::isfinite(v)) fail(name, field + " must be finite");
  return v;
}

Rgb read_colour(const Json& value, const std::string& name, const std::string& field) {
  if (!value.is_array() || value.size() != 3)
    fail(name, field + " must be an array of 3 integers 0-255");
  Rgb rgb{};
  for (std::size_t i = 0; i < 3; ++i) {
    const Json& c = value[i];
    if (!c.is_number_integer() || c.get<long long>() < 0 || c.get<long long>() > 255)
      fail(name, field + "[" + std::to_string(i) + "] must be an integer 0-255");
    rgb[i] = static_cast<int>(c.get<long long>());
  }
  return rgb;
}

void read_field(const std::string& key, const Json& value, const std::string& name,
                TargetModel& model) {
  const std::string field = "target." + key;
  for (const SizeField& f : kSizeFields)
    if (key == f.name) {
      model.*f.member = read_size(value, name, field);
      return;
    }
  for (const ColourField& f : kColourFields)
    if (key == f.name) {
      model.*f.member = read_colour(value, name, field);
      return;
    }
  fail(name, "unknown key '" + field + "'");
}

}  // namespace

std::string TargetModel::validate() const {
  for (const SizeField& f : kSizeFields) {
    const double v = this->*f.member;
    if (!std::isfinite(v) || !(v > 0))
      return std::string("TargetModel.") + f.name + " must be finite and > 0";
  }
  for (const ColourField& f : kColourFields)
    for (int c : this->*f.member)
      if (c < 0 || c > 255) return std::string("TargetModel.") + f.name + " must be in 0-255";
  for (const std::string& e :
       {ordered("front_width_m", front_width_m, "base_width_m", base_width_m),
        ordered("front_height_m", front_height_m, "base_height_m", base_height_m),
        ordered("base_width_m", base_width_m, "board_width_m", board_width_m),
        ordered("base_height_m", base_height_m, "board_height_m", board_height_m)})
    if (!e.empty()) return e;
  return {};
}

const char* target_plane_name(TargetPlane plane) {
  switch (plane) {
    case TargetPlane::kFront:
      return "front";
    case TargetPlane::kBack:
      return "back";
    case TargetPlane::kTop:
      return "top";
    case TargetPlane::kBottom:
      return "bottom";
    case TargetPlane::kLeft:
      return "left";
    case TargetPlane::kRight:
      return "right";
  }
  return "unknown";
}

std::array<Vec3, kTargetCorners> target_corners(const TargetModel& m) {
  const double fx = 0.5 * m.front_width_m, fy = 0.5 * m.front_height_m;
  const double bx = 0.5 * m.base_width_m, by = 0.5 * m.base_height_m, d = m.depth_m;
  return {Vec3(-fx, fy, d), Vec3(fx, fy, d), Vec3(fx, -fy, d), Vec3(-fx, -fy, d),
          Vec3(-bx, by, 0), Vec3(bx, by, 0), Vec3(bx, -by, 0), Vec3(-bx, -by, 0)};
}

std::array<ModelPlane, kTargetPlanes> target_planes(const TargetModel& m) {
  const auto c = target_corners(m);
  const double d = m.depth_m;
  const double run_x = 0.5 * (m.base_width_m - m.front_width_m);    // inclined sides' run
  const double run_y = 0.5 * (m.base_height_m - m.front_height_m);  // along x and y
  std::array<ModelPlane, kTargetPlanes> p;
  p[static_cast<int>(TargetPlane::kFront)] = {c[0], Vec3::UnitZ()};
  p[static_cast<int>(TargetPlane::kBack)] = {Vec3::Zero(), Vec3::UnitZ()};
  // Each inclined side rises by depth over its run: its normal leans out by the same ratio.
  p[static_cast<int>(TargetPlane::kTop)] = {c[0], Vec3(0, d, run_y).normalized()};
  p[static_cast<int>(TargetPlane::kBottom)] = {c[2], Vec3(0, -d, run_y).normalized()};
  p[static_cast<int>(TargetPlane::kLeft)] = {c[0], Vec3(-d, 0, run_x).normalized()};
  p[static_cast<int>(TargetPlane::kRight)] = {c[2], Vec3(d, 0, run_x).normalized()};
  return p;
}

std::array<std::array<Vec3, 4>, kTargetPlanes> target_faces(const TargetModel& m) {
  const auto c = target_corners(m);
  const double wx = 0.5 * m.board_width_m, wy = 0.5 * m.board_height_m;
  std::array<std::array<Vec3, 4>, kTargetPlanes> f;
  f[static_cast<int>(TargetPlane::kFront)] = {c[0], c[1], c[2], c[3]};
  f[static_cast<int>(TargetPlane::kBack)] = {Vec3(-wx, wy, 0), Vec3(wx, wy, 0), Vec3(wx, -wy, 0),
                                             Vec3(-wx, -wy, 0)};
  f[static_cast<int>(TargetPlane::kTop)] = {c[4], c[5], c[1], c[0]};
  f[static_cast<int>(TargetPlane::kBottom)] = {c[3], c[2], c[6], c[7]};
  f[static_cast<int>(TargetPlane::kLeft)] = {c[4], c[0], c[3], c[7]};
  f[static_cast<int>(TargetPlane::kRight)] = {c[1], c[5], c[6], c[2]};
  return f;
}

TargetModel parse_target_model(std::string_view json_text, const std::string& name) {
  Json doc;
  try {
    doc = Json::parse(json_text.begin(), json_text.end());
  } catch (const Json::exception& e) {
    fail(name, std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(name, "expected a JSON object {\"target\": {...}}");
  TargetModel model;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() != "target") fail(name, "unknown key '" + it.key() + "'");
    if (!it.value().is_object()) fail(name, "target must be an object");
    for (auto f = it.value().begin(); f != it.value().end(); ++f)
      read_field(f.key(), f.value(), name, model);
  }
  const std::string problem = model.validate();
  if (!problem.empty()) fail(name, problem);
  return model;
}

TargetModel read_target_model(const std::string& path) {
  return parse_target_model(common::read_file_as<CalibFileError>(path), path);
}

std::string format_target_model(const TargetModel& model) {
  Json t = Json::object();
  for (const SizeField& f : kSizeFields) t[f.name] = model.*f.member;
  for (const ColourField& f : kColourFields) {
    const Rgb& c = model.*f.member;
    t[f.name] = Json::array({c[0], c[1], c[2]});
  }
  Json doc;
  doc["target"] = t;
  return doc.dump(2) + "\n";
}

}  // namespace chronoscan::calib
