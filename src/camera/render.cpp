// The camera simulator (see render.hpp). Every pixel is classified against every polygon by
// its box of sample rays: a polygon whose edge functions are >= 0 on the whole box covers
// all of its samples, one with an edge function < 0 on the whole box none. A pixel covered by
// one frontmost polygon whose texture is constant over the box (solid, or one checker
// square: texture coordinates are linear-fractional in (x, y), so their extremes over a box
// are at its corners) is that colour -- the mean of its samples exactly; every other pixel
// (edges, noise textures, intersecting polygons) averages its samples one by one.
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/common/parallel.hpp"
#include "render_internal.hpp"

namespace chronoscan::camera {

using detail::ScenePolygon;

std::string ImagingOptions::validate() const {
  if (supersample < 1 || supersample > 16) return "ImagingOptions.supersample must be in 1 .. 16";
  if (!(std::isfinite(blur_sigma_px) && blur_sigma_px >= 0))
    return "ImagingOptions.blur_sigma_px must be finite and >= 0";
  if (!(std::isfinite(noise_sigma) && noise_sigma >= 0))
    return "ImagingOptions.noise_sigma must be finite and >= 0";
  if (!(vignetting >= 0 && vignetting <= 0.9))
    return "ImagingOptions.vignetting must be in [0, 0.9]";
  return "";
}

namespace {

/// A polygon that may cover part of the pixel being rendered.
struct Candidate {
  const ScenePolygon* polygon;
  bool full;  ///< covers every sample of the pixel
};

/// Min and max of a x + b y + c over the box (x_min, x_max, y_min, y_max).
void linear_range(double a, double b, double c, const double* box, double& lo, double& hi) {
  lo = c + a * (a > 0 ? box[0] : box[1]) + b * (b > 0 ? box[2] : box[3]);
  hi = c + a * (a > 0 ? box[1] : box[0]) + b * (b > 0 ? box[3] : box[2]);
}

/// The state of one thread's rows: the scene, the rays and scratch for one pixel.
struct PixelRenderer {
  const std::vector<ScenePolygon>& polygons;
  const SampleRays& rays;
  Colour background;
  std::vector<Candidate> candidates;
  std::vector<double> sample_xy;
  detail::NoiseCell noise_cell;

  PixelRenderer(const std::vector<ScenePolygon>& p, const SampleRays& r, const Colour& bg)
      : polygons(p), rays(r), background(bg) {
    sample_xy.resize(2 * static_cast<std::size_t>(r.supersample) * r.supersample);
  }

  void classify(const double* box) {
    candidates.clear();
    for (const ScenePolygon& p : polygons) {
      if (p.has_bbox &&
          (p.bbox[1] < box[0] || p.bbox[0] > box[1] || p.bbox[3] < box[2] || p.bbox[2] > box[3]))
        continue;
      bool full = true, outside = false;
      for (const auto& e : p.edges) {
        double lo, hi;
        linear_range(e[0], e[1], e[2], box, lo, hi);
        if (hi < 0) {
          outside = true;
          break;
        }
        full = full && lo >= 0;
      }
      if (!outside) candidates.push_back({&p, full});
    }
  }

  /// The nearest candidate hit by the ray (x, y) and its inverse depth; nullptr if none.
  const ScenePolygon* nearest(double x, double y, double& w_best) const {
    const ScenePolygon* best = nullptr;
    w_best = 0;
    for (const Candidate& c : candidates) {
      if (!c.full && !c.polygon->contains(x, y)) continue;
      const double w = c.polygon->inverse_depth(x, y);
      if (best == nullptr || w > w_best) {
        best = c.polygon;
        w_best = w;
      }
    }
    return best;
  }

  /// A full candidate in front of every other candidate over the whole box, if there is one
  /// and no candidate covers the box only partly.
  const ScenePolygon* sole_front(const double* box) const {
    const ScenePolygon* front = nullptr;
    for (const Candidate& c : candidates) {
      if (!c.full) return nullptr;
      if (front == nullptr) {
        front = c.polygon;
        continue;
      }
      double lo, hi;  // of w_front - w_c
      linear_range(front->wa - c.polygon->wa, front->wb - c.polygon->wb, front->wc - c.polygon->wc,
                   box, lo, hi);
      if (lo >= 0) continue;
      if (hi > 0) return nullptr;  // their planes cross inside the box
      front = c.polygon;           // c is in front everywhere
    }
    return front;
  }

  /// True when the polygon's texture takes one value over the box (it covers all of it): the
  /// same checker square at the four corners.
  static bool uniform_texture(const ScenePolygon& p, const double* box) {
    if (p.kind == Texture::Kind::kSolid) return true;
    if (p.kind == Texture::Kind::kNoise) return false;
    double s0, t0;
    p.texture_coords(box[0], box[2], s0, t0);
    const double corners[3][2] = {{box[1], box[2]}, {box[0], box[3]}, {box[1], box[3]}};
    for (const auto& c : corners) {
      double s, t;
      p.texture_coords(c[0], c[1], s, t);
      if (std::floor(s) != std::floor(s0) || std::floor(t) != std::floor(t0)) return false;
    }
    return true;
  }

  void render(int u, int v, float* rgb, float* depth) {
    const double* box = &rays.boxes[4 * (static_cast<std::size_t>(v) * rays.camera.width + u)];
    classify(box);
    const double* centre = rays.centre(u, v);
    double w_centre;
    *depth = nearest(centre[0], centre[1], w_centre) != nullptr
                 ? static_cast<float>(1.0 / w_centre)
                 : std::numeric_limits<float>::quiet_NaN();
    if (candidates.empty()) return set(rgb, background);
    const ScenePolygon* front = sole_front(box);
    if (front != nullptr && uniform_texture(*front, box))
      return set(rgb, detail::texture_colour(*front, centre[0], centre[1], noise_cell));
    rays.samples(u, v, sample_xy.data());
    const int n = rays.supersample * rays.supersample;
    double sum[3] = {0, 0, 0};
    for (int s = 0; s < n; ++s) {
      const double x = sample_xy[2 * s], y = sample_xy[2 * s + 1];
      double w;
      const ScenePolygon* hit = front != nullptr ? front : nearest(x, y, w);
      const Colour c = hit != nullptr ? detail::texture_colour(*hit, x, y, noise_cell) : background;
      for (int k = 0; k < 3; ++k) sum[k] += c[k];
    }
    for (int k = 0; k < 3; ++k) rgb[k] = static_cast<float>(sum[k] / n);
  }

  static void set(float* rgb, const Colour& c) {
    for (int k = 0; k < 3; ++k) rgb[k] = c[k];
  }
};

}  // namespace

RenderResult render(const RenderScene& scene, const CameraModel& camera,
                    const Isometry3& T_camera_world, const ImagingOptions& options) {
  if (const std::string why = options.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  detail::prepare_scene(scene, T_camera_world);  // bad polygons throw before the rays' cost
  return render(scene, camera, T_camera_world, options, make_sample_rays(camera, options));
}

RenderResult render(const RenderScene& scene, const CameraModel& camera,
                    const Isometry3& T_camera_world, const ImagingOptions& options,
                    const SampleRays& rays) {
  if (const std::string why = options.validate(); !why.empty()) throw std::invalid_argument(why);
  if (const std::string why = camera.validate(); !why.empty()) throw std::invalid_argument(why);
  if (!rays.matches(camera, options))
    throw std::invalid_argument(
        "SampleRays were made for another camera, supersample or distort flag");
  const std::vector<ScenePolygon> polygons = detail::prepare_scene(scene, T_camera_world);
  RenderResult result;
  result.image = depth::Image(camera.width, camera.height, 3);
  result.depth = depth::Image(camera.width, camera.height, 1);
  common::parallel_for(
      static_cast<std::size_t>(camera.height),
      [&](std::size_t begin, std::size_t end) {
        PixelRenderer pixel(polygons, rays, scene.background);
        for (std::size_t v = begin; v < end; ++v)
          for (int u = 0; u < camera.width; ++u)
            pixel.render(u, static_cast<int>(v), &result.image.at(u, static_cast<int>(v), 0),
                         &result.depth.at(u, static_cast<int>(v), 0));
      },
      options.threads, 4);
  detail::gaussian_blur(result.image, options.blur_sigma_px, options.threads);
  detail::apply_vignetting(result.image, camera, options.vignetting);
  detail::add_noise(result.image, options.noise_sigma, options.seed, options.threads);
  if (options.quantize) detail::quantize(result.image);
  return result;
}

}  // namespace chronoscan::camera
