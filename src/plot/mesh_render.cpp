#include "chronoscan/plot/mesh_render.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

namespace chronoscan::plot {

namespace {

void append_png(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), n);
}

}  // namespace

std::string encode_rgb_png(int w, int h, const std::vector<std::uint8_t>& rgb) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!png) throw std::runtime_error("png: cannot create writer");
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("png: encoding failed");
  }
  png_set_write_fn(png, &out, append_png, nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w), static_cast<png_uint_32>(h), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < h; ++y) {
    png_write_row(png, const_cast<png_bytep>(rgb.data() + static_cast<std::size_t>(y) * w * 3));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

std::string render_mesh_png(const cloud::TriangleMesh& mesh, const RenderOptions& o) {
  using cloud::Vec3;
  if (mesh.triangles.empty()) throw std::invalid_argument("render: the mesh has no triangles");
  if (o.width <= 0 || o.height <= 0) throw std::invalid_argument("render: bad picture size");
  // Camera frame: forward f, right r, up u.
  const Vec3 f = o.view_dir.normalized();
  const Vec3 r = f.cross(o.up).normalized();
  const Vec3 u = r.cross(f);
  const Vec3 light = o.light_dir.normalized();
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& v : mesh.vertices) {
    x0 = std::min(x0, v.dot(r));
    x1 = std::max(x1, v.dot(r));
    y0 = std::min(y0, v.dot(u));
    y1 = std::max(y1, v.dot(u));
  }
  const double span = std::max({x1 - x0, y1 - y0, 1e-12});
  const double scale = o.fill * std::min(o.width, o.height) / span;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  auto project = [&](const Vec3& v, double* px, double* py, double* depth) {
    *px = 0.5 * o.width + (v.dot(r) - cx) * scale;
    *py = 0.5 * o.height - (v.dot(u) - cy) * scale;
    *depth = v.dot(f);
  };
  const std::size_t npx = static_cast<std::size_t>(o.width) * o.height;
  std::vector<double> zbuf(npx, std::numeric_limits<double>::infinity());
  std::vector<std::uint8_t> rgb(npx * 3);
  for (std::size_t i = 0; i < npx; ++i) {  // vertical grey gradient background
    const auto g = static_cast<std::uint8_t>(235 - 40 * (i / o.width) / o.height);
    rgb[3 * i] = rgb[3 * i + 1] = g;
    rgb[3 * i + 2] = static_cast<std::uint8_t>(std::min(255, g + 10));
  }
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3& b = mesh.vertices[t[1]];
    const Vec3& c = mesh.vertices[t[2]];
    Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (!(len > 0)) continue;
    n /= len;
    const bool front = n.dot(f) < 0;  // faces the camera
    const Vec3 shade_n = front ? n : Vec3(-n);
    const double lambert = std::max(0.0, -shade_n.dot(light));
    const double k = 0.25 + 0.75 * lambert;
    // Front faces a warm clay colour; back faces blue, so flipped patches show.
    const double base[3] = {front ? 0.86 : 0.35, front ? 0.74 : 0.45, front ? 0.62 : 0.85};
    double px[3], py[3], pz[3];
    project(a, &px[0], &py[0], &pz[0]);
    project(b, &px[1], &py[1], &pz[1]);
    project(c, &px[2], &py[2], &pz[2]);
    const int minx = std::max(0, static_cast<int>(std::floor(std::min({px[0], px[1], px[2]}))));
    const int maxx =
        std::min(o.width - 1, static_cast<int>(std::ceil(std::max({px[0], px[1], px[2]}))));
    const int miny = std::max(0, static_cast<int>(std::floor(std::min({py[0], py[1], py[2]}))));
    const int maxy =
        std::min(o.height - 1, static_cast<int>(std::ceil(std::max({py[0], py[1], py[2]}))));
    const double area = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
    if (std::fabs(area) < 1e-12) continue;
    for (int y = miny; y <= maxy; ++y) {
      for (int x = minx; x <= maxx; ++x) {
        const double sx = x + 0.5, sy = y + 0.5;
        const double w0 = ((px[1] - sx) * (py[2] - sy) - (px[2] - sx) * (py[1] - sy)) / area;
        const double w1 = ((px[2] - sx) * (py[0] - sy) - (px[0] - sx) * (py[2] - sy)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * pz[0] + w1 * pz[1] + w2 * pz[2];
        const std::size_t i = static_cast<std::size_t>(y) * o.width + x;
        if (z >= zbuf[i]) continue;
        zbuf[i] = z;
        for (int ch = 0; ch < 3; ++ch)
          rgb[3 * i + ch] =
              static_cast<std::uint8_t>(std::lround(255 * std::min(1.0, base[ch] * k)));
      }
    }
  }
  return encode_rgb_png(o.width, o.height, rgb);
}

}  // namespace chronoscan::plot
