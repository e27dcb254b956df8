#include "calib_file_json.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "chronoscan/calib/session.hpp"
#include "pose_covariance.hpp"

namespace chronoscan::calib::detail {
namespace {

/// Deeper nesting than this is refused before the JSON parser sees it (these files nest
/// three levels).
constexpr int kMaxDepth = 32;

int nesting_depth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escape = false;
  for (char c : text) {
    if (in_string) {
      if (escape)
        escape = false;
      else if (c == '\\')
        escape = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

void JsonFileReader::fail(const std::string& field, const std::string& what) const {
  throw CalibFileError(name_ + ": " + (field.empty() ? "" : field + ": ") + what);
}

Json JsonFileReader::parse(std::string_view text, const char* format, int version) const {
  if (nesting_depth(text) > kMaxDepth)
    fail("", "nested deeper than " + std::to_string(kMaxDepth) + " levels");
  Json doc;
  try {
    doc = Json::parse(text.begin(), text.end());
  } catch (const Json::exception& e) {
    fail("", std::string("invalid JSON: ") + e.what());
  }
  if (!doc.is_object()) fail("", "expected a JSON object at the top level");
  const Json& f = member(doc, "", "format");
  if (!f.is_string() || f.get<std::string>() != format)
    fail("format", std::string("expected \"") + format + "\"");
  const std::int64_t v = integer(member(doc, "", "version"), "version", 0, 1 << 30);
  if (v != version)
    fail("version", "unsupported version " + std::to_string(v) + " (expected " +
                        std::to_string(version) + ")");
  return doc;
}

const Json& JsonFileReader::member(const Json& obj, const std::string& prefix,
                                   const char* key) const {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(prefix + key, "missing");
  return *it;
}

const Json* JsonFileReader::optional_member(const Json& obj, const char* key) const {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

double JsonFileReader::number(const Json& v, const std::string& field) const {
  if (!v.is_number()) fail(field, "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(field, "expected a finite number");
  return d;
}

std::int64_t JsonFileReader::integer(const Json& v, const std::string& field, std::int64_t lo,
                                     std::int64_t hi) const {
  std::int64_t i = 0;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(hi)) fail(field, "out of range");
    i = static_cast<std::int64_t>(u);
  } else if (v.is_number_integer()) {
    i = v.get<std::int64_t>();
  } else {
    fail(field, "expected an integer");
  }
  if (i < lo || i > hi)
    fail(field, std::to_string(i) + " out of range [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
  return i;
}

bool JsonFileReader::boolean(const Json& v, const std::string& field) const {
  if (!v.is_boolean()) fail(field, "expected true or false");
  return v.get<bool>();
}

std::string JsonFileReader::string(const Json& v, const std::string& field) const {
  if (!v.is_string()) fail(field, "expected a string");
  return v.get<std::string>();
}

Eigen::Matrix<double, 6, 6> JsonFileReader::covariance(const Json& v,
                                                       const std::string& field) const {
  const Eigen::Matrix<double, 6, 6> c = matrix<6, 6>(v, field);
  const double scale = std::max(c.cwiseAbs().maxCoeff(), 1e-300);
  for (int r = 0; r < 6; ++r) {
    if (c(r, r) < 0)
      fail(field, "diagonal entry " + std::to_string(r) + " is negative (not a covariance)");
    for (int k = r + 1; k < 6; ++k)
      if (std::abs(c(r, k) - c(k, r)) > 1e-9 * scale)
        fail(field, "not symmetric (entries [" + std::to_string(r) + "][" + std::to_string(k) +
                        "] and [" + std::to_string(k) + "][" + std::to_string(r) + "] differ)");
  }
  return c;
}

Isometry3 JsonFileReader::transform(const Json& v, const std::string& field) const {
  if (!v.is_object())
    fail(field, "expected an object with \"matrix\" or \"xyz_m\" and \"rpy_deg\"");
  const Json* m = optional_member(v, "matrix");
  const Json* xyz = optional_member(v, "xyz_m");
  const Json* rpy = optional_member(v, "rpy_deg");
  if (!m && (xyz != nullptr) != (rpy != nullptr))
    fail(field + (xyz ? ".rpy_deg" : ".xyz_m"), "missing");
  if (!m && !xyz) fail(field, "needs \"matrix\", or both \"xyz_m\" and \"rpy_deg\"");
  std::optional<Isometry3> from_rpy;
  if (xyz && rpy) {
    PoseXyzRpy p;
    p.xyz_m = vector<3>(*xyz, field + ".xyz_m");
    p.rpy_deg = vector<3>(*rpy, field + ".rpy_deg");
    from_rpy = to_isometry(p);
  }
  if (!m) return *from_rpy;
  const Eigen::Matrix4d M = matrix<4, 4>(*m, field + ".matrix");
  if (M.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    fail(field + ".matrix", "last row must be [0, 0, 0, 1]");
  Isometry3 T = Isometry3::Identity();
  T.matrix() = M;
  if (!is_rigid(T))
    fail(field + ".matrix", "the rotation part is not a rotation (orthonormal, det +1)");
  if (from_rpy && (T.matrix() - from_rpy->matrix()).cwiseAbs().maxCoeff() > 1e-6)
    fail(field, "xyz_m and rpy_deg disagree with matrix (edit one, delete the other)");
  return T;
}

Json transform_json(const Isometry3& T) {
  const PoseXyzRpy p = to_xyz_rpy(T);
  Json j = Json::object();
  j["matrix"] = matrix_json(T.matrix());
  j["xyz_m"] = vector_json(p.xyz_m);
  j["rpy_deg"] = vector_json(p.rpy_deg);
  return j;
}

namespace {

bool all_scalars(const Json& a) {
  return std::none_of(a.begin(), a.end(),
                      [](const Json& v) { return v.is_array() || v.is_object(); });
}

// Two-space indentation like Json::dump(2), but a list of scalars on one line, so that a
// matrix reads as one row per line.
void dump_into(const Json& j, int indent, std::string& out) {
  const std::string pad(static_cast<std::size_t>(indent + 2), ' ');
  if (j.is_object() && !j.empty()) {
    out += "{\n";
    bool first = true;
    for (const auto& item : j.items()) {
      out += (first ? "" : ",\n") + pad + Json(item.key()).dump() + ": ";
      dump_into(item.value(), indent + 2, out);
      first = false;
    }
    out += "\n" + std::string(static_cast<std::size_t>(indent), ' ') + "}";
  } else if (j.is_array() && !j.empty() && !all_scalars(j)) {
    out += "[\n";
    for (std::size_t i = 0; i < j.size(); ++i) {
      out += (i ? ",\n" : "") + pad;
      dump_into(j[i], indent + 2, out);
    }
    out += "\n" + std::string(static_cast<std::size_t>(indent), ' ') + "]";
  } else if (j.is_array()) {
    out += "[";
    for (std::size_t i = 0; i < j.size(); ++i) out += (i ? ", " : "") + j[i].dump();
    out += "]";
  } else {
    out += j.dump();
  }
}

}  // namespace

std::string dump_json(const Json& j) {
  std::string out;
  dump_into(j, 0, out);
  return out + "\n";
}

}  // namespace chronoscan::calib::detail
