#include "chronoscan/depth/edges.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::depth {

namespace {

// Separable Gaussian blur with clamped borders.
std::vector<float> blur(const std::vector<float>& in, int w, int h, double sigma) {
  if (sigma <= 0) return in;
  const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<float> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i)
    sum += k[i + r] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (auto& v : k) v = static_cast<float>(v / sum);
  std::vector<float> tmp(in.size()), out(in.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[i + r] * in[static_cast<std::size_t>(y) * w + std::clamp(x + i, 0, w - 1)];
      tmp[static_cast<std::size_t>(y) * w + x] = static_cast<float>(s);
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[i + r] * tmp[static_cast<std::size_t>(std::clamp(y + i, 0, h - 1)) * w + x];
      out[static_cast<std::size_t>(y) * w + x] = static_cast<float>(s);
    }
  return out;
}

// 1-D squared Euclidean distance transform (Felzenszwalb and Huttenlocher 2012) of f in place.
void dt1(std::vector<double>& f, std::vector<double>& d, std::vector<int>& v,
         std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  const double inf = std::numeric_limits<double>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == inf) continue;
    while (k >= 0) {
      const double s =
          ((f[q] + q * static_cast<double>(q)) - (f[v[k]] + v[k] * static_cast<double>(v[k]))) /
          (2.0 * q - 2.0 * v[k]);
      if (s <= z[k]) {
        --k;
      } else {
        break;
      }
    }
    ++k;
    v[k] = q;
    z[k] = k == 0 ? -inf
                  : ((f[q] + q * static_cast<double>(q)) -
                     (f[v[k - 1]] + v[k - 1] * static_cast<double>(v[k - 1]))) /
                        (2.0 * q - 2.0 * v[k - 1]);
    z[k + 1] = inf;
  }
  if (k < 0) {
    std::fill(d.begin(), d.end(), inf);
  } else {
    int j = 0;
    for (int q = 0; q < n; ++q) {
      while (z[j + 1] < q) ++j;
      d[q] = (q - v[j]) * static_cast<double>(q - v[j]) + f[v[j]];
    }
  }
  f = d;
}

}  // namespace

std::vector<std::uint8_t> detect_edges(const Image& image, const EdgeOptions& o) {
  if (auto m = image.validate(); !m.empty()) throw std::invalid_argument("detect_edges: " + m);
  if (!(o.low >= 0 && o.low <= o.high && o.high <= 1))
    throw std::invalid_argument("detect_edges: thresholds must satisfy 0 <= low <= high <= 1");
  const int w = image.width, h = image.height;
  const std::size_t n = image.pixels();
  std::vector<std::uint8_t> edges(n, 0);
  if (n == 0) return edges;
  const Image grey = to_grey(image);
  const auto g = blur(grey.data, w, h, o.blur_sigma);
  auto at = [&](int x, int y) {
    return g[static_cast<std::size_t>(std::clamp(y, 0, h - 1)) * w + std::clamp(x, 0, w - 1)];
  };
  std::vector<float> mag(n), gx(n), gy(n);
  float top = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float sx = (at(x + 1, y - 1) + 2 * at(x + 1, y) + at(x + 1, y + 1)) -
                       (at(x - 1, y - 1) + 2 * at(x - 1, y) + at(x - 1, y + 1));
      const float sy = (at(x - 1, y + 1) + 2 * at(x, y + 1) + at(x + 1, y + 1)) -
                       (at(x - 1, y - 1) + 2 * at(x, y - 1) + at(x + 1, y - 1));
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      gx[i] = sx;
      gy[i] = sy;
      mag[i] = std::sqrt(sx * sx + sy * sy);
      top = std::max(top, mag[i]);
    }
  if (!(top > 0)) return edges;
  // Non-maximum suppression along the gradient, quantised to 4 directions.
  std::vector<float> thin(n, 0.0f);
  auto m_at = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return 0.0f;
    return mag[static_cast<std::size_t>(y) * w + x];
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const float m = mag[i];
      if (m == 0) continue;
      const double a = std::atan2(gy[i], gx[i]);  // [-pi, pi]
      double deg = a * 180.0 / M_PI;
      if (deg < 0) deg += 180;
      int dx, dy;
      if (deg < 22.5 || deg >= 157.5) {
        dx = 1, dy = 0;
      } else if (deg < 67.5) {
        dx = 1, dy = 1;
      } else if (deg < 112.5) {
        dx = 0, dy = 1;
      } else {
        dx = -1, dy = 1;
      }
      if (m >= m_at(x + dx, y + dy) && m > m_at(x - dx, y - dy)) thin[i] = m;
    }
  // Hysteresis: strong pixels and whatever weak pixels connect to them (8-connected).
  const float hi = static_cast<float>(o.high * top), lo = static_cast<float>(o.low * top);
  std::vector<std::uint32_t> stack;
  for (std::size_t i = 0; i < n; ++i)
    if (thin[i] >= hi && thin[i] > 0) {
      edges[i] = 1;
      stack.push_back(static_cast<std::uint32_t>(i));
    }
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    const int x = static_cast<int>(i % w), y = static_cast<int>(i / w);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
        const std::size_t j = static_cast<std::size_t>(yy) * w + xx;
        if (!edges[j] && thin[j] >= lo && thin[j] > 0) {
          edges[j] = 1;
          stack.push_back(static_cast<std::uint32_t>(j));
        }
      }
  }
  return edges;
}

std::vector<float> distance_to_edges(const std::vector<std::uint8_t>& edges, int width,
                                     int height) {
  const std::size_t n = static_cast<std::size_t>(width) * height;
  if (edges.size() != n) throw std::invalid_argument("distance_to_edges: size mismatch");
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> grid(n);
  for (std::size_t i = 0; i < n; ++i) grid[i] = edges[i] ? 0.0 : inf;
  const int m = std::max(width, height);
  std::vector<double> f, d;
  std::vector<int> v(m);
  std::vector<double> z(m + 1);
  for (int x = 0; x < width; ++x) {  // columns
    f.resize(height);
    d.resize(height);
    for (int y = 0; y < height; ++y) f[y] = grid[static_cast<std::size_t>(y) * width + x];
    dt1(f, d, v, z);
    for (int y = 0; y < height; ++y) grid[static_cast<std::size_t>(y) * width + x] = f[y];
  }
  for (int y = 0; y < height; ++y) {  // rows
    f.assign(grid.begin() + static_cast<std::ptrdiff_t>(y) * width,
             grid.begin() + static_cast<std::ptrdiff_t>(y + 1) * width);
    d.resize(width);
    dt1(f, d, v, z);
    std::copy(f.begin(), f.end(), grid.begin() + static_cast<std::ptrdiff_t>(y) * width);
  }
  std::vector<float> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(std::sqrt(grid[i]));
  return out;
}

}  // namespace chronoscan::depth
