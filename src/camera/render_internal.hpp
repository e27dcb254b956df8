// The camera simulator's stages, shared by its source files (not installed): the scene in the
// camera frame as linear functions of the normalised image coordinates, the texture lookup and
// the image effects applied after sampling.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "chronoscan/camera/render.hpp"

namespace chronoscan::camera::detail {

/// A polygon in the camera frame, as functions of a ray's normalised (x, y) (direction
/// (x, y, 1)): the ray hits the polygon iff every edge function a x + b y + c is >= 0 (the
/// half-spaces of the planes through the camera centre and each edge), and then its inverse
/// depth 1 / Z is w(x, y) = wa x + wb y + wc (linear, so the nearest hit is the largest w).
struct ScenePolygon {
  std::vector<std::array<double, 3>> edges;  ///< a, b, c per edge
  double wa = 0, wb = 0, wc = 0;
  bool has_bbox = false;  ///< all vertices in front of the camera: then bbox bounds the hits
  double bbox[4] = {0, 0, 0, 0};  ///< x_min, x_max, y_min, y_max (normalised)
  // Texture in the camera frame: texture coordinates s = (u . X - u . o) / square for the
  // hit point X = (x, y, 1) / w, and t likewise with v.
  Texture::Kind kind = Texture::Kind::kSolid;
  Colour colour_a{}, colour_b{};
  std::array<double, 3> u_axis{}, v_axis{};
  double u_origin = 0, v_origin = 0;  ///< u . o, v . o (metres)
  double inv_square = 1;              ///< 1 / square_m
  std::uint64_t seed = 1;

  double inverse_depth(double x, double y) const { return wa * x + wb * y + wc; }
  /// Texture coordinates (in squares) of the ray (x, y)'s hit on the polygon's plane.
  void texture_coords(double x, double y, double& s, double& t) const {
    const double z = 1.0 / inverse_depth(x, y);  // the hit point is (x, y, 1) z
    s = ((u_axis[0] * x + u_axis[1] * y + u_axis[2]) * z - u_origin) * inv_square;
    t = ((v_axis[0] * x + v_axis[1] * y + v_axis[2]) * z - v_origin) * inv_square;
  }
  bool contains(double x, double y) const {
    for (const auto& e : edges)
      if (e[0] * x + e[1] * y + e[2] < 0) return false;
    return true;
  }
};

/// Checks the polygons (throws std::invalid_argument naming the polygon) and moves the
/// visible ones into the camera frame. A polygon whose plane passes through the camera centre
/// is seen edge-on and dropped.
std::vector<ScenePolygon> prepare_scene(const RenderScene& scene, const Isometry3& T_camera_world);

/// The lattice values of value noise's last cell (neighbouring samples mostly share a cell).
struct NoiseCell {
  const ScenePolygon* polygon = nullptr;
  std::int64_t i = 0, j = 0;
  double value[4] = {0, 0, 0, 0};  ///< at (i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)
};

/// The polygon's colour at the ray (x, y) of one of its hits.
Colour texture_colour(const ScenePolygon& polygon, double x, double y, NoiseCell& cell);

/// Value noise in [0, 1): a hashed lattice value at integer (s, t), smoothstep-interpolated.
double value_noise(const ScenePolygon& polygon, double s, double t, NoiseCell& cell);

/// The image effects, in render()'s order, in place on an RGB image.
void gaussian_blur(depth::Image& image, double sigma_px, unsigned threads);
void apply_vignetting(depth::Image& image, const CameraModel& camera, double vignetting);
void add_noise(depth::Image& image, double sigma, std::uint64_t seed, unsigned threads);
void quantize(depth::Image& image);

}  // namespace chronoscan::camera::detail
