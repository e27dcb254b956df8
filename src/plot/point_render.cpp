#include "chronoscan/plot/point_render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "chronoscan/plot/mesh_render.hpp"

namespace chronoscan::plot {

namespace {
// A perceptually ordered colour ramp (dark blue - teal - yellow) for height.
void ramp(double t, std::uint8_t* rgb) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = 0.27 + t * (0.72 - 0.27 * (1 - t)), g = 0.0 + 0.9 * std::sqrt(t),
               b = 0.33 + 0.35 * std::sin(M_PI * t) - 0.25 * t;
  rgb[0] = static_cast<std::uint8_t>(std::clamp(r, 0.0, 1.0) * 255);
  rgb[1] = static_cast<std::uint8_t>(std::clamp(g, 0.0, 1.0) * 255);
  rgb[2] = static_cast<std::uint8_t>(std::clamp(b, 0.0, 1.0) * 255);
}
}  // namespace

std::string render_points_png(const std::vector<cloud::Vec3>& pts, const PointRenderOptions& o) {
  if (pts.empty()) throw std::invalid_argument("render_points_png: no points");
  if (o.width <= 0 || o.height <= 0) throw std::invalid_argument("render_points_png: bad size");
  const cloud::Vec3 d = o.view_dir.normalized();
  const cloud::Vec3 right = d.cross(o.up).normalized();
  const cloud::Vec3 up = right.cross(d).normalized();
  double u0 = o.u_min, u1 = o.u_max, v0 = o.v_min, v1 = o.v_max;
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (const auto& p : pts) {
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  if (u0 == 0 && u1 == 0 && v0 == 0 && v1 == 0) {
    u0 = v0 = std::numeric_limits<double>::infinity();
    u1 = v1 = -u0;
    for (const auto& p : pts) {
      const double u = p.dot(right), v = p.dot(up);
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
    }
  }
  const double su = (u1 - u0) > 0 ? (u1 - u0) : 1, sv = (v1 - v0) > 0 ? (v1 - v0) : 1;
  const double scale = o.fill * std::min(o.width / su, o.height / sv);
  const double cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
  const std::size_t W = static_cast<std::size_t>(o.width), H = static_cast<std::size_t>(o.height);
  std::vector<std::uint8_t> rgb(W * H * 3, 255);
  std::vector<float> depth(W * H, std::numeric_limits<float>::infinity());
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
  for (const auto& p : pts) {
    dmin = std::min(dmin, p.dot(d));
    dmax = std::max(dmax, p.dot(d));
  }
  const double zr = zmax > zmin ? zmax - zmin : 1, dr = dmax > dmin ? dmax - dmin : 1;
  for (const auto& p : pts) {
    const double px = 0.5 * o.width + (p.dot(right) - cu) * scale;
    const double py = 0.5 * o.height - (p.dot(up) - cv) * scale;
    const long x = std::lround(px), y = std::lround(py);
    const float z = static_cast<float>(p.dot(d));
    std::uint8_t c[3];
    ramp((p.z() - zmin) / zr, c);
    const double shade = 1.0 - 0.45 * (z - dmin) / dr;  // nearer is brighter
    for (long yy = y - o.splat; yy <= y + o.splat; ++yy) {
      if (yy < 0 || yy >= o.height) continue;
      for (long xx = x - o.splat; xx <= x + o.splat; ++xx) {
        if (xx < 0 || xx >= o.width) continue;
        const std::size_t i = static_cast<std::size_t>(yy) * W + static_cast<std::size_t>(xx);
        if (z >= depth[i]) continue;
        depth[i] = z;
        for (int k = 0; k < 3; ++k)
          rgb[i * 3 + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(c[k] * shade);
      }
    }
  }
  return encode_rgb_png(o.width, o.height, rgb);
}

}  // namespace chronoscan::plot
