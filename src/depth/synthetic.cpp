#include "chronoscan/depth/synthetic.hpp"

#include <cmath>
#include <stdexcept>

namespace chronoscan::depth {

namespace {

void check(const SyntheticOptions& o) {
  if (o.width < 8 || o.height < 8 || o.stripe_spacing < 1 || o.stripe_step < 1)
    throw std::invalid_argument("synthetic scene: size >= 8x8 and positive stripe spacing/step");
}

PinholeCamera default_camera(const SyntheticOptions& o) {
  return PinholeCamera{static_cast<double>(o.width), static_cast<double>(o.width),
                       0.5 * (o.width - 1), 0.5 * (o.height - 1)};
}

void paint(Image* img, int x, int y, const float (&c)[3]) {
  for (int k = 0; k < 3; ++k) img->at(x, y, k) = c[k];
}

// Laser stripes: rows stripe_spacing/2, +stripe_spacing, ...; a measurement every
// stripe_step columns.
MeasuredNodes stripes(const Image& truth, const SyntheticOptions& o) {
  MeasuredNodes m;
  m.width = truth.width;
  m.height = truth.height;
  for (int y = o.stripe_spacing / 2; y < truth.height; y += o.stripe_spacing)
    for (int x = o.stripe_step / 2; x < truth.width; x += o.stripe_step) {
      m.pixel.push_back(static_cast<std::uint32_t>(truth.index(x, y)));
      m.range.push_back(truth.at(x, y));
      m.confidence.push_back(1.0);
    }
  return m;
}

constexpr float kRed[3] = {200, 60, 60}, kGreen[3] = {60, 200, 60}, kBlue[3] = {60, 60, 200};

}  // namespace

SyntheticScene three_planes(const SyntheticOptions& o) {
  check(o);
  SyntheticScene s;
  s.image = Image(o.width, o.height, 3);
  s.truth = Image(o.width, o.height, 1);
  s.has_camera = o.projective;
  s.camera = default_camera(o);
  const int a = o.width / 3, b = 2 * o.width / 3;
  // The inclined plane's depth runs from 6 m (top row) to 10 m (bottom row): affine in the
  // row for the affine model; a true 3-D plane z = z0 + k Y for the projective one.
  const double top = 6.0, bottom = 10.0;
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      double z;
      if (x < a) {
        z = 8.0;
        paint(&s.image, x, y, kRed);
      } else if (x < b) {
        paint(&s.image, x, y, kGreen);
        if (!o.projective) {
          z = top + (bottom - top) * y / (o.height - 1.0);
        } else {
          // z = z0 + k Y with Y = z t, t = (v - cy) / fy: z = z0 / (1 - k t); fit both ends.
          const double t0 = (0 - s.camera.cy) / s.camera.fy;
          const double t1 = (o.height - 1 - s.camera.cy) / s.camera.fy;
          // top = z0 / (1 - k t0), bottom = z0 / (1 - k t1)
          const double k = (bottom - top) / (bottom * t1 - top * t0);
          const double z0 = top * (1 - k * t0);
          const double t = (y - s.camera.cy) / s.camera.fy;
          z = z0 / (1 - k * t);
        }
      } else {
        z = 5.0;
        paint(&s.image, x, y, kBlue);
      }
      s.truth.at(x, y) = static_cast<float>(o.projective ? s.camera.range_from_depth(x, y, z) : z);
    }
  s.nodes = stripes(s.truth, o);
  return s;
}

SyntheticScene dome(const SyntheticOptions& o) {
  check(o);
  SyntheticScene s;
  s.image = Image(o.width, o.height, 3);
  s.truth = Image(o.width, o.height, 1);
  s.has_camera = o.projective;
  s.camera = default_camera(o);
  const double base = 10.0, height = 3.0;
  const double cx = 0.5 * (o.width - 1), cy = 0.5 * (o.height - 1);
  const double radius = 0.4 * std::min(o.width, o.height);  // pixels (affine)
  for (int y = 0; y < o.height; ++y)
    for (int x = 0; x < o.width; ++x) {
      double r;
      bool cap = false;
      if (!o.projective) {
        const double d = std::hypot(x - cx, y - cy) / radius;
        cap = d < 1;
        r = cap ? base - height * std::sqrt(1 - d * d) : base;
      } else {
        // A sphere cap of height `height` over a disc of the base plane z = base whose
        // radius subtends `radius` pixels at the image centre.
        const double R = radius / s.camera.fx * base;                 // disc radius, m
        const double rho = (R * R + height * height) / (2 * height);  // sphere radius
        const Eigen::Vector3d c(0, 0, base - height + rho);
        const Eigen::Vector3d n = s.camera.ray(x, y);
        const double bq = n.dot(c), cq = c.squaredNorm() - rho * rho;
        const double disc = bq * bq - cq;
        r = base / n.z();
        if (disc >= 0) {
          const double t = bq - std::sqrt(disc);
          if (t > 0 && t * n.z() < base) {
            r = t;
            cap = true;
          }
        }
      }
      paint(&s.image, x, y, cap ? kGreen : kRed);
      s.truth.at(x, y) = static_cast<float>(r);
    }
  s.nodes = stripes(s.truth, o);
  return s;
}

}  // namespace chronoscan::depth
