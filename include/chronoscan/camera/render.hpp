// A camera simulator: images of a scene of flat convex polygons (the calibration target's
// faces, a chessboard, textured boxes and walls) as a real camera would take them --
// supersampled edges, optical blur, vignetting, lens distortion, sensor noise and 8-bit
// quantisation -- with the exact ground truth beside them (the depth of every pixel; corner
// pixels come from camera::project of the scene's vertices).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/camera/camera_model.hpp"
#include "chronoscan/depth/image.hpp"

namespace chronoscan::camera {

/// 0-255 per channel (float, so that shading and blending stay exact).
using Colour = std::array<float, 3>;

/// How a polygon is coloured: one colour, or a checkerboard of two in the polygon's plane
/// (squares of `square_m` along `u_axis` and `v_axis` from `origin`; the square at origin
/// with (i + j) even has colour_a), or fine random texture (value noise of cell `square_m`,
/// between colour_a and colour_b, from `seed`) for backgrounds.
struct Texture {
  enum class Kind { kSolid, kChecker, kNoise } kind = Kind::kSolid;
  Colour colour_a{200, 200, 200};
  Colour colour_b{40, 40, 40};
  Vec3 origin{0, 0, 0};  ///< world frame
  Vec3 u_axis{1, 0, 0};  ///< unit, in the polygon's plane
  Vec3 v_axis{0, 1, 0};  ///< unit, in the polygon's plane
  double square_m = 0.1;
  std::uint64_t seed = 1;
};

/// A planar convex polygon (>= 3 vertices, world frame, either winding).
struct Polygon {
  std::vector<Vec3> vertices;
  Texture texture;
};

struct RenderScene {
  std::vector<Polygon> polygons;
  Colour background{90, 90, 90};  ///< where no polygon is hit
};

struct ImagingOptions {
  int supersample = 4;         ///< samples per pixel along each axis (1 .. 16)
  double blur_sigma_px = 1.0;  ///< Gaussian optical blur, pixels (0 = none)
  double noise_sigma = 2.0;    ///< Gaussian sensor noise, grey levels (0 = none)
  double vignetting = 0.15;    ///< fractional darkening at the image corners (0 .. 0.9)
  bool distort = true;         ///< apply the camera's distortion (false: rectified image)
  bool quantize = true;        ///< round to integers and clamp to 0 .. 255
  std::uint64_t seed = 1;      ///< of the noise
  unsigned threads = 0;        ///< rows rendered in parallel (0 = common::default_threads())

  /// Empty when usable; else a message naming the field ("ImagingOptions.supersample ...").
  std::string validate() const;
};

struct RenderResult {
  depth::Image image;  ///< RGB, 0-255
  depth::Image depth;  ///< one channel: Z in the camera frame of each pixel centre, metres;
                       ///< NaN where no polygon is hit
};

/// The rays of a camera's samples -- the costly part of a render, as camera::pixel_ray inverts
/// the distortion by iteration -- made once per camera and reused for all its images. Holds
/// pixel_ray (as normalised x/z, y/z) at every pixel centre and two pixels beyond the border
/// (the "knots"); a sub-pixel sample's ray is the 4-point Lagrange interpolation of the knots
/// (separable; it departs from pixel_ray by < 1e-5 px even for strong distortion, see
/// tests/camera/test_render.cpp), and each pixel's box bounds its samples' (x, y).
struct SampleRays {
  CameraModel camera;
  int supersample = 0;
  bool distort = true;
  std::vector<double> knots_xy;  ///< (width + 4) x (height + 4) knots, (x, y) each, row-major
  std::vector<double> boxes;     ///< per pixel: x_min, x_max, y_min, y_max of its samples
  std::vector<double> weights;  ///< Lagrange weights of sample offset i over knots -2 .. 2: 5 i + k

  /// True when made for this camera (every parameter equal), supersample and distort flag.
  bool matches(const CameraModel& camera, const ImagingOptions& options) const;
  /// Normalised (x, y) of pixel (u, v)'s samples, row-major (supersample^2 pairs, written to
  /// xy[0 .. 2 supersample^2)).
  void samples(int u, int v, double* xy) const;
  /// Normalised (x, y) of the ray through pixel (u, v)'s centre (exact: a knot).
  const double* centre(int u, int v) const;
};

/// Throws std::invalid_argument for invalid options or camera.
SampleRays make_sample_rays(const CameraModel& camera, const ImagingOptions& options);

/// Renders `scene` seen by `camera` at pose T_camera_world. Each pixel is the mean of its
/// supersample x supersample samples (a sample: the nearest polygon its ray hits, else the
/// background), then blur, vignetting (1 - vignetting (r / r_corner)^2, r_corner the distance
/// from the principal point to the farthest corner pixel centre), noise and quantisation in
/// that order. Throws std::invalid_argument for invalid options, camera or polygons (fewer than
/// 3 vertices, not planar to 1e-6 m, not convex, non-finite, or a checker/noise texture with
/// square_m <= 0). Makes its SampleRays itself: pass them in for repeated renders.
RenderResult render(const RenderScene& scene, const CameraModel& camera,
                    const Isometry3& T_camera_world, const ImagingOptions& options);
/// The same with rays made before (throws std::invalid_argument unless rays.matches()).
RenderResult render(const RenderScene& scene, const CameraModel& camera,
                    const Isometry3& T_camera_world, const ImagingOptions& options,
                    const SampleRays& rays);

}  // namespace chronoscan::camera
