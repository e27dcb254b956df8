// Scenes and options shared by the camera simulator's tests.
#pragma once

#include <cmath>
#include <vector>

#include "chronoscan/camera/render.hpp"

namespace chronoscan::camera::testing {

inline CameraModel test_camera(int width, int height, double f, const Distortion& dist = {}) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = f;
  c.fy = f * 1.01;
  c.cx = 0.5 * (width - 1) + 0.37;
  c.cy = 0.5 * (height - 1) - 0.21;
  c.dist = dist;
  return c;
}

/// A moderately strong distortion (a wide-angle lens: barrel, slight decentring).
inline Distortion barrel() {
  Distortion d;
  d.k1 = -0.28;
  d.k2 = 0.09;
  d.p1 = 8e-4;
  d.p2 = -5e-4;
  d.k3 = -0.01;
  return d;
}

/// Only the sampling: no blur, vignetting, noise or quantisation.
inline ImagingOptions exact_options(int supersample) {
  ImagingOptions o;
  o.supersample = supersample;
  o.blur_sigma_px = 0;
  o.noise_sigma = 0;
  o.vignetting = 0;
  o.quantize = false;
  return o;
}

/// A regular polygon of n vertices and circumradius r about centre, in the plane spanned by
/// the unit vectors a and b.
inline Polygon regular_polygon(const Vec3& centre, const Vec3& a, const Vec3& b, double r, int n,
                               const Colour& colour) {
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * M_PI * i / n;
    p.vertices.push_back(centre + r * (std::cos(phi) * a + std::sin(phi) * b));
  }
  p.texture.colour_a = colour;
  return p;
}

inline double image_mean(const depth::Image& image) {
  double sum = 0;
  for (float v : image.data) sum += v;
  return sum / static_cast<double>(image.data.size());
}

}  // namespace chronoscan::camera::testing
