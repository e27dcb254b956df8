// The scene text format (docs/laser-formats.md, "Scene files"): parse_scene, read_scene and
// format_scene. Ray casting and the built-in scenes are in scene.cpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/scene.hpp"
#include "text_util.hpp"

namespace chronoscan::laser {
namespace {

using detail::num;
using detail::quote;
using detail::split_ws;
using detail::trim;

constexpr std::size_t kMaxPrimitives = 100000;
constexpr std::size_t kMaxPolygonVertices = 1000;
constexpr const char* kSceneMagic = "chronoscan-scene";

class SceneParser {
 public:
  explicit SceneParser(std::string_view source) : source_(source) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw SceneError(std::string(source_) + ":" + std::to_string(line_) + ": " + what);
  }

  Scene run(std::string_view text) {
    Scene scene;
    bool have_header = false, have_name = false;
    std::size_t pos = 0;
    while (pos <= text.size()) {
      const std::size_t nl = text.find('\n', pos);
      const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
      std::string_view line = text.substr(pos, end - pos);
      ++line_;
      pos = end + 1;
      const std::size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      line = trim(line);
      if (line.empty()) {
        if (nl == std::string_view::npos) break;
        continue;
      }
      const std::vector<std::string_view> tok = split_ws(line);
      if (!have_header) {
        if (tok[0] != kSceneMagic)
          fail("expected the header 'chronoscan-scene 1', found " + quote(line));
        if (tok.size() != 2) fail("expected the header 'chronoscan-scene 1', found " + quote(line));
        if (tok[1] != "1")
          fail("unsupported scene format version " + quote(tok[1]) + " (expected 1)");
        have_header = true;
      } else if (tok[0] == "name") {
        if (have_name) fail("name given twice");
        scene.name = std::string(trim(line.substr(4)));
        have_name = true;
      } else {
        if (scene.primitive_count() >= kMaxPrimitives)
          fail("too many primitives (limit " + std::to_string(kMaxPrimitives) + ")");
        primitive(tok, scene);
      }
      if (nl == std::string_view::npos) break;
    }
    if (!have_header) fail("expected the header 'chronoscan-scene 1', found the end of the file");
    return scene;
  }

 private:
  std::vector<double> numbers(const std::vector<std::string_view>& tok, std::size_t n) const {
    if (tok.size() != n + 1)
      fail(std::string(tok[0]) + " expects " + std::to_string(n) + " numbers, found " +
           std::to_string(tok.size() - 1));
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::string_view t = tok[i + 1];
      const common::NumberStatus status = common::parse_real(t, &v[i]);
      if (status == common::NumberStatus::kOutOfRange)
        fail(std::string(tok[0]) + ": number " + std::to_string(i + 1) + ": " + quote(t) +
             " is out of range");
      if (status == common::NumberStatus::kNotANumber)
        fail(std::string(tok[0]) + ": number " + std::to_string(i + 1) + ": " + quote(t) +
             " is not a number");
      if (status == common::NumberStatus::kNotFinite)
        fail(std::string(tok[0]) + ": number " + std::to_string(i + 1) + ": " + quote(t) +
             " is not finite");
    }
    return v;
  }

  /// The largest component magnitude of `v` (0 for the zero vector).
  static double max_abs(const Vec3& v) { return v.cwiseAbs().maxCoeff(); }

  void primitive(const std::vector<std::string_view>& tok, Scene& scene) const {
    const std::string_view kind = tok[0];
    if (kind == "plane") {
      const auto v = numbers(tok, 4);
      Vec3 n(v[0], v[1], v[2]);
      const double m = max_abs(n);
      if (m == 0) fail("plane: the normal is zero");
      // Scale first so that the norm cannot overflow or underflow.
      n /= m;
      const double len = n.norm();
      Plane p;
      p.normal = n / len;
      p.offset = v[3] / m / len;
      if (!std::isfinite(p.offset))
        fail("plane: the offset overflows once the normal is normalised");
      scene.planes.push_back(p);
    } else if (kind == "rect") {
      const auto v = numbers(tok, 9);
      Rectangle r;
      r.corner = Vec3(v[0], v[1], v[2]);
      r.edge_u = Vec3(v[3], v[4], v[5]);
      r.edge_v = Vec3(v[6], v[7], v[8]);
      const double mu = max_abs(r.edge_u), mv = max_abs(r.edge_v);
      if (mu == 0) fail("rect: edge u is zero");
      if (mv == 0) fail("rect: edge v is zero");
      const Vec3 u = (r.edge_u / mu).normalized(), w = (r.edge_v / mv).normalized();
      if (!(u.cross(w).norm() > 1e-12)) fail("rect: edges u and v are parallel");
      scene.rectangles.push_back(r);
    } else if (kind == "polygon") {
      const std::size_t n = tok.size() - 1;
      if (n < 9 || n % 3 != 0)
        fail("polygon expects x y z for each of at least 3 vertices, found " + std::to_string(n) +
             " numbers");
      if (n / 3 > kMaxPolygonVertices)
        fail("polygon: too many vertices (limit " + std::to_string(kMaxPolygonVertices) + ")");
      const auto v = numbers(tok, n);
      Polygon poly;
      for (std::size_t i = 0; i < n; i += 3) poly.vertices.emplace_back(v[i], v[i + 1], v[i + 2]);
      const std::string problem = polygon_problem(poly);
      if (!problem.empty()) fail("polygon: " + problem);
      scene.polygons.push_back(std::move(poly));
    } else if (kind == "box") {
      const auto v = numbers(tok, 7);
      Box b;
      b.center = Vec3(v[0], v[1], v[2]);
      b.half_size = Vec3(v[3], v[4], v[5]);
      b.yaw_deg = v[6];
      if (!(b.half_size.minCoeff() > 0)) fail("box: half sizes must be > 0");
      scene.boxes.push_back(b);
    } else if (kind == "cylinder") {
      const auto v = numbers(tok, 5);
      Cylinder c;
      c.x = v[0];
      c.y = v[1];
      c.radius = v[2];
      c.z_min = v[3];
      c.z_max = v[4];
      if (!(c.radius > 0)) fail("cylinder: radius must be > 0");
      if (!(c.z_min < c.z_max)) fail("cylinder: z_min must be < z_max");
      scene.cylinders.push_back(c);
    } else {
      fail("unknown primitive " + quote(kind) +
           " (expected name, plane, rect, polygon, box or cylinder)");
    }
  }

  std::string_view source_;
  std::size_t line_ = 0;
};

}  // namespace

Scene parse_scene(std::string_view text, std::string_view source_name) {
  return SceneParser(source_name).run(text);
}

Scene read_scene(const std::string& path) {
  return parse_scene(common::read_file_as<SceneError>(path), path);
}

std::string format_scene(const Scene& scene) {
  std::string out = "chronoscan-scene 1\n";
  // The name is the rest of its line: no line breaks, and '#' would start a comment.
  std::string name = scene.name;
  for (char& c : name)
    if (c == '\n' || c == '#') c = ' ';
  name = std::string(trim(name));
  if (!name.empty()) out += "name " + name + "\n";
  auto vec = [](const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); };
  for (const Plane& p : scene.planes) out += "plane " + vec(p.normal) + " " + num(p.offset) + "\n";
  for (const Rectangle& r : scene.rectangles)
    out += "rect " + vec(r.corner) + " " + vec(r.edge_u) + " " + vec(r.edge_v) + "\n";
  for (const Polygon& p : scene.polygons) {
    out += "polygon";
    for (const Vec3& v : p.vertices) out += " " + vec(v);
    out += "\n";
  }
  for (const Box& b : scene.boxes)
    out += "box " + vec(b.center) + " " + vec(b.half_size) + " " + num(b.yaw_deg) + "\n";
  for (const Cylinder& c : scene.cylinders)
    out += "cylinder " + num(c.x) + " " + num(c.y) + " " + num(c.radius) + " " + num(c.z_min) +
           " " + num(c.z_max) + "\n";
  return out;
}

}  // namespace chronoscan::laser
