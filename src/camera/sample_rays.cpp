// The rays of a camera's sub-pixel samples (see render.hpp): camera::pixel_ray at the pixel
// centres and two pixels beyond the border, and 4-point Lagrange interpolation between them.
// Interpolating keeps the costly part (pixel_ray inverts the distortion by Newton iteration)
// at one call per pixel instead of supersample^2.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/camera/render.hpp"
#include "chronoscan/common/parallel.hpp"

namespace chronoscan::camera {

namespace {

constexpr int kBorder = 2;  ///< knots beyond the image on each side
constexpr int kTaps = 5;    ///< knots at offsets -2 .. 2 from the pixel centre

/// Offset of sample i of n from the pixel centre, pixels: (i + 0.5) / n - 0.5, in (-0.5, 0.5).
double sample_offset(int i, int n) { return (i + 0.5) / n - 0.5; }

/// Lagrange weights over the knots at -2 .. 2 for the offset t: the four knots -2 .. 1 when
/// t < 0 and -1 .. 2 otherwise (two knots on each side of t), zero for the fifth.
std::array<double, kTaps> lagrange_weights(double t) {
  const int first = t < 0 ? -2 : -1;
  std::array<double, kTaps> w{};
  for (int k = first; k < first + 4; ++k) {
    double l = 1;
    for (int m = first; m < first + 4; ++m)
      if (m != k) l *= (t - m) / (k - m);
    w[k + 2] = l;
  }
  return w;
}

Vec2 normalised_ray(const CameraModel& camera, bool distort, double u, double v) {
  if (!distort || camera.dist.is_zero())
    return {(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy};
  const Vec3 r = pixel_ray(camera, Vec2(u, v));
  if (!(r.z() > 0)) throw std::invalid_argument("CameraModel: a pixel's ray points backwards");
  return {r.x() / r.z(), r.y() / r.z()};
}

}  // namespace

bool SampleRays::matches(const CameraModel& c, const ImagingOptions& options) const {
  const Distortion& a = camera.dist;
  const Distortion& b = c.dist;
  return supersample == options.supersample && distort == options.distort &&
         camera.width == c.width && camera.height == c.height && camera.fx == c.fx &&
         camera.fy == c.fy && camera.cx == c.cx && camera.cy == c.cy && a.k1 == b.k1 &&
         a.k2 == b.k2 && a.p1 == b.p1 && a.p2 == b.p2 && a.k3 == b.k3;
}

const double* SampleRays::centre(int u, int v) const {
  const int stride = camera.width + 2 * kBorder;
  return &knots_xy[2 * (static_cast<std::size_t>(v + kBorder) * stride + (u + kBorder))];
}

void SampleRays::samples(int u, int v, double* xy) const {
  const int n = supersample;
  const int stride = camera.width + 2 * kBorder;
  // rows[l][i]: knot row v + l - 2 interpolated along x at sample column i.
  double rows[kTaps][16][2];
  for (int l = 0; l < kTaps; ++l) {
    const double* knot = &knots_xy[2 * (static_cast<std::size_t>(v + l) * stride + u)];
    for (int i = 0; i < n; ++i) {
      const double* w = &weights[kTaps * i];
      double x = 0, y = 0;
      for (int k = 0; k < kTaps; ++k) {
        x += w[k] * knot[2 * k];
        y += w[k] * knot[2 * k + 1];
      }
      rows[l][i][0] = x;
      rows[l][i][1] = y;
    }
  }
  for (int j = 0; j < n; ++j) {
    const double* w = &weights[kTaps * j];
    for (int i = 0; i < n; ++i) {
      double x = 0, y = 0;
      for (int l = 0; l < kTaps; ++l) {
        x += w[l] * rows[l][i][0];
        y += w[l] * rows[l][i][1];
      }
      xy[2 * (j * n + i)] = x;
      xy[2 * (j * n + i) + 1] = y;
    }
  }
}

SampleRays make_sample_rays(const CameraModel& camera, const ImagingOptions& options) {
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = options.validate(); !why.empty()) throw std::invalid_argument(why);
  SampleRays rays;
  rays.camera = camera;
  rays.supersample = options.supersample;
  rays.distort = options.distort;
  for (int i = 0; i < options.supersample; ++i) {
    const auto w = lagrange_weights(sample_offset(i, options.supersample));
    rays.weights.insert(rays.weights.end(), w.begin(), w.end());
  }
  const int kw = camera.width + 2 * kBorder;
  const int kh = camera.height + 2 * kBorder;
  rays.knots_xy.resize(2 * static_cast<std::size_t>(kw) * kh);
  common::parallel_for(
      static_cast<std::size_t>(kh),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t row = begin; row < end; ++row)
          for (int col = 0; col < kw; ++col) {
            const Vec2 xy = normalised_ray(camera, options.distort, col - kBorder,
                                           static_cast<double>(row) - kBorder);
            double* out = &rays.knots_xy[2 * (row * kw + col)];
            out[0] = xy.x();
            out[1] = xy.y();
          }
      },
      options.threads, 4);
  // Each pixel's box of its samples (and its centre, which depth uses).
  rays.boxes.resize(4 * static_cast<std::size_t>(camera.width) * camera.height);
  const int n2 = options.supersample * options.supersample;
  common::parallel_for(
      static_cast<std::size_t>(camera.height),
      [&](std::size_t begin, std::size_t end) {
        std::vector<double> xy(2 * n2);
        for (std::size_t v = begin; v < end; ++v)
          for (int u = 0; u < camera.width; ++u) {
            rays.samples(u, static_cast<int>(v), xy.data());
            const double* c = rays.centre(u, static_cast<int>(v));
            double box[4] = {c[0], c[0], c[1], c[1]};
            for (int s = 0; s < n2; ++s) {
              box[0] = std::min(box[0], xy[2 * s]);
              box[1] = std::max(box[1], xy[2 * s]);
              box[2] = std::min(box[2], xy[2 * s + 1]);
              box[3] = std::max(box[3], xy[2 * s + 1]);
            }
            std::copy(box, box + 4, &rays.boxes[4 * (v * camera.width + u)]);
          }
      },
      options.threads, 4);
  return rays;
}

}  // namespace chronoscan::camera
