// Intrinsics files (camera_yaml.hpp): the camera from the YAML tree of yaml_subset, checked
// key by key; and the two formats written back.
#include "chronoscan/camera/camera_yaml.hpp"

#include <cctype>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/text.hpp"
#include "yaml_subset.hpp"

namespace chronoscan::camera {

namespace {

using yaml::Node;

constexpr std::int64_t kMaxImageSide = 1 << 16;  ///< pixels
constexpr std::int64_t kMaxMatrixSide = 1000;

struct Matrix {
  int rows = 0, cols = 0;
  std::vector<double> data;  ///< row-major
  int line = 0;
};

/// Reads the camera out of the tree; every failure names the file, the line and the key.
struct CameraReader {
  const std::string& name;
  const Node& root;
  YamlFormat format = YamlFormat::kOpenCv;

  [[noreturn]] void fail(int line, const std::string& key, const std::string& what) const {
    throw CameraYamlError(name + ":" + std::to_string(line) + ": " + key + ": " + what);
  }

  /// The first of `keys` present; fails naming them all when none is.
  std::pair<std::string, const Node*> require(std::initializer_list<const char*> keys) const {
    for (const char* k : keys)
      if (const Node* n = root.find(k)) return {k, n};
    std::string names;
    for (const char* k : keys) names += (names.empty() ? "'" : ", '") + std::string(k) + "'";
    throw CameraYamlError(name + ": missing key " + names);
  }

  const Node& scalar(const Node& n, const std::string& key) const {
    if (n.kind != Node::Kind::kScalar) fail(n.line, key, "expected a single value");
    return n;
  }

  double real(const Node& n, const std::string& key) const {
    double v = 0;
    switch (common::parse_real(scalar(n, key).scalar, &v)) {
      case common::NumberStatus::kOk:
        return v;
      case common::NumberStatus::kNotFinite:
        fail(n.line, key, common::quote(n.scalar) + " is not finite");
      case common::NumberStatus::kOutOfRange:
        fail(n.line, key, common::quote(n.scalar) + " is out of range");
      default:
        fail(n.line, key, common::quote(n.scalar) + " is not a number");
    }
  }

  std::int64_t integer(const Node& n, const std::string& key, std::int64_t lo,
                       std::int64_t hi) const {
    std::int64_t v = 0;
    if (common::parse_integer(scalar(n, key).scalar, &v) != common::NumberStatus::kOk)
      fail(n.line, key, common::quote(n.scalar) + " is not an integer");
    if (v < lo || v > hi)
      fail(n.line, key,
           std::to_string(v) + " is out of range [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
    return v;
  }

  Matrix matrix(const std::string& key, const Node& n) const {
    if (n.kind != Node::Kind::kMapping) fail(n.line, key, "expected a matrix (rows, cols, data)");
    if (!n.tag.empty() && n.tag != "!!opencv-matrix")
      fail(n.line, key, "unsupported tag " + common::quote(n.tag));
    for (const char* k : {"rows", "cols", "data"})
      if (!n.find(k)) fail(n.line, key, std::string("missing key '") + k + "'");
    if (const Node* dt = n.find("dt")) {
      const std::string& t = scalar(*dt, key + ".dt").scalar;
      if (t.size() != 1 || std::string_view("ucwsifd").find(t[0]) == std::string_view::npos)
        fail(dt->line, key + ".dt", common::quote(t) + " is not a one-channel type (d, f, i, ...)");
    }
    Matrix m;
    m.line = n.line;
    m.rows = static_cast<int>(integer(*n.find("rows"), key + ".rows", 0, kMaxMatrixSide));
    m.cols = static_cast<int>(integer(*n.find("cols"), key + ".cols", 0, kMaxMatrixSide));
    const Node& data = *n.find("data");
    if (data.kind != Node::Kind::kSequence) fail(data.line, key + ".data", "expected [ ... ]");
    const std::size_t expected = static_cast<std::size_t>(m.rows) * m.cols;
    if (data.items.size() != expected)
      fail(data.line, key + ".data",
           std::to_string(data.items.size()) +
               " elements, but rows x cols = " + std::to_string(m.rows) + " x " +
               std::to_string(m.cols) + " needs " + std::to_string(expected));
    for (std::size_t i = 0; i < expected; ++i)
      m.data.push_back(real(data.items[i], key + ".data[" + std::to_string(i) + "]"));
    return m;
  }

  void read_size(CameraModel* c) const {
    const auto [wk, w] = require({"image_width"});
    const auto [hk, h] = require({"image_height"});
    c->width = static_cast<int>(integer(*w, wk, 1, kMaxImageSide));
    c->height = static_cast<int>(integer(*h, hk, 1, kMaxImageSide));
  }

  /// K must be [fx 0 cx; 0 fy cy; 0 0 1]: the model has no skew.
  void read_K(CameraModel* c) const {
    const auto [key, node] = require({"camera_matrix", "cameraMatrix", "K", "M1"});
    const Matrix m = matrix(key, *node);
    if (m.rows != 3 || m.cols != 3)
      fail(m.line, key,
           "is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + ", not 3x3");
    const std::vector<double>& k = m.data;
    c->fx = k[0], c->cx = k[2], c->fy = k[4], c->cy = k[5];
    if (std::abs(k[1]) > 1e-9 * std::abs(k[0]) || k[3] != 0 || k[6] != 0 || k[7] != 0 ||
        std::abs(k[8] - 1) > 1e-12)
      fail(m.line, key, "is not of the form [fx 0 cx; 0 fy cy; 0 0 1] (skew is not supported)");
    if (!(c->fx > 0) || !(c->fy > 0)) fail(m.line, key, "fx and fy must be > 0");
  }

  void read_distortion(CameraModel* c) const {
    const auto [key, node] = require({"distortion_coefficients", "distCoeffs", "D", "D1"});
    const Matrix m = matrix(key, *node);
    const std::size_t n = m.data.size();
    if (m.rows > 1 && m.cols > 1) fail(m.line, key, "must be a row or a column vector");
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      fail(m.line, key, std::to_string(n) + " coefficients; expected 4, 5, 8, 12 or 14");
    for (std::size_t i = 5; i < n; ++i)
      if (m.data[i] != 0)
        fail(m.line, key,
             "coefficient " + std::to_string(i) + " is " + common::round_trip(m.data[i]) +
                 ": only k1 k2 p1 p2 k3 are supported (rational, thin-prism and tilt terms "
                 "must be 0)");
    std::vector<double> d = m.data;
    d.resize(5, 0.0);
    c->dist = {d[0], d[1], d[2], d[3], d[4]};
  }

  void read_ros_extras(std::string* camera_name) const {
    if (const Node* n = root.find("camera_name")) *camera_name = scalar(*n, "camera_name").scalar;
    if (const Node* n = root.find("distortion_model")) {
      const std::string& model = scalar(*n, "distortion_model").scalar;
      if (model != "plumb_bob" && model != "rational_polynomial")
        fail(n->line, "distortion_model",
             common::quote(model) + " is not supported (plumb_bob, rational_polynomial)");
    }
    for (const auto& [key, rows, cols] :
         {std::tuple{"rectification_matrix", 3, 3}, std::tuple{"projection_matrix", 3, 4}}) {
      const Node* n = root.find(key);
      if (!n) continue;
      const Matrix m = matrix(key, *n);
      if (m.rows != rows || m.cols != cols)
        fail(m.line, key,
             "is " + std::to_string(m.rows) + "x" + std::to_string(m.cols) + ", not " +
                 std::to_string(rows) + "x" + std::to_string(cols));
    }
  }

  CameraYamlDocument read() const {
    CameraYamlDocument out;
    out.format = format;
    read_size(&out.camera);
    read_K(&out.camera);
    read_distortion(&out.camera);
    if (format == YamlFormat::kRosCameraInfo) read_ros_extras(&out.camera_name);
    if (auto m = out.camera.validate(); !m.empty()) throw CameraYamlError(name + ": " + m);
    return out;
  }
};

bool has_opencv_tag(const Node& root) {
  for (const auto& [k, v] : root.entries)
    if (v.tag == "!!opencv-matrix") return true;
  return false;
}

std::string list(std::initializer_list<double> values) {
  std::string s = "[ ";
  for (const double v : values) s += (s.size() > 2 ? ", " : "") + common::round_trip(v);
  return s + " ]";
}

/// camera_name as a YAML scalar: plain when it is an identifier, else double-quoted.
std::string yaml_name(const std::string& name) {
  bool plain =
      !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
  std::string quoted = "\"";
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f)
      throw std::invalid_argument("camera_name must not contain control characters");
    if (!std::isalnum(u) && c != '_' && c != '-' && c != '.' && c != '/') plain = false;
    if (c == '"' || c == '\\') quoted += '\\';
    quoted += c;
  }
  return plain ? name : quoted + "\"";
}

std::string opencv_text(const CameraModel& c) {
  const Distortion& d = c.dist;
  return "%YAML:1.0\n---\nimage_width: " + std::to_string(c.width) +
         "\nimage_height: " + std::to_string(c.height) +
         "\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: " +
         list({c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}) +
         "\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
         "   data: " +
         list({d.k1, d.k2, d.p1, d.p2, d.k3}) + "\n";
}

std::string ros_text(const CameraModel& c, const std::string& camera_name) {
  const Distortion& d = c.dist;
  return "image_width: " + std::to_string(c.width) + "\nimage_height: " + std::to_string(c.height) +
         "\ncamera_name: " + yaml_name(camera_name) +
         "\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: " +
         list({c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}) +
         "\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
         "  data: " +
         list({d.k1, d.k2, d.p1, d.p2, d.k3}) +
         "\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: " +
         list({1, 0, 0, 0, 1, 0, 0, 0, 1}) +
         "\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: " +
         list({c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0}) + "\n";
}

}  // namespace

std::string format_name(YamlFormat format) {
  return format == YamlFormat::kOpenCv ? "opencv" : "ros";
}

std::optional<YamlFormat> parse_yaml_format(std::string_view name) {
  if (name == "opencv") return YamlFormat::kOpenCv;
  if (name == "ros") return YamlFormat::kRosCameraInfo;
  return std::nullopt;
}

YamlFormat format_from_name(std::string_view name) {
  if (auto f = parse_yaml_format(name)) return *f;
  throw std::invalid_argument("unknown camera file format " + common::quote(name) +
                              " (known: opencv, ros)");
}

CameraYamlDocument parse_camera_yaml_document(std::string_view text, const std::string& name) {
  const yaml::Document doc = yaml::parse(text, name);
  if (doc.root.kind != Node::Kind::kMapping)
    throw CameraYamlError(name + ":" + std::to_string(doc.root.line) +
                          ": expected 'key: value' lines (a YAML mapping)");
  if (doc.root.entries.empty()) throw CameraYamlError(name + ": empty file");
  const bool opencv = doc.directive.rfind("%YAML:", 0) == 0 || has_opencv_tag(doc.root);
  CameraReader reader{name, doc.root, opencv ? YamlFormat::kOpenCv : YamlFormat::kRosCameraInfo};
  return reader.read();
}

CameraModel parse_camera_yaml(std::string_view text, const std::string& name) {
  return parse_camera_yaml_document(text, name).camera;
}

CameraModel read_camera_yaml(const std::string& path) {
  return parse_camera_yaml(common::read_file(path), path);
}

std::string format_camera_yaml(const CameraModel& camera, YamlFormat format,
                               const std::string& camera_name) {
  if (auto m = camera.validate(); !m.empty()) throw std::invalid_argument(m);
  return format == YamlFormat::kOpenCv ? opencv_text(camera) : ros_text(camera, camera_name);
}

void write_camera_yaml(const std::string& path, const CameraModel& camera, YamlFormat format,
                       const std::string& camera_name) {
  common::write_file_atomically(path, format_camera_yaml(camera, format, camera_name));
}

}  // namespace chronoscan::camera
