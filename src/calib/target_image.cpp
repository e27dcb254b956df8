// locate_target_in_image (thesis sec. 4.2.4, after Posner et al.): the coloured regions give
// rough quadrilaterals (target_image_regions.cpp); their corners are put in the model's
// order; then, twice, each of the 8 sides is located to sub-pixel accuracy (image_edges.cpp)
// and the corners are the intersections of neighbouring edge lines ("the corners are found at
// the intersection of the edges, also with sub-pixel accuracy").
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "target_image_internal.hpp"

namespace chronoscan::calib {

std::string TargetImageOptions::validate() const {
  if (!(colour_tolerance > 0 && colour_tolerance <= 442))
    return "TargetImageOptions.colour_tolerance must be in (0, 442] grey levels";
  if (!(edge_band_px >= 1 && edge_band_px <= 20))
    return "TargetImageOptions.edge_band_px must be in [1, 20] px";
  if (min_region_px < 1) return "TargetImageOptions.min_region_px must be >= 1";
  if (edge_samples < 4 || edge_samples > 10000)
    return "TargetImageOptions.edge_samples must be in [4, 10000]";
  return "";
}

namespace {

using detail::pixel_text;
using detail::Quad;

constexpr const char* kSideNames[4] = {"top", "right", "bottom", "left"};

Vec2 centroid(const Quad& q) { return 0.25 * (q[0] + q[1] + q[2] + q[3]); }

/// TL, TR, BR, BL as seen from the front: in the image (v down) the corners by increasing
/// angle around the centroid (clockwise on screen), the first one after the left direction,
/// i.e. in the up-left quarter for a target rolled by less than ~35 deg.
Quad model_order(const Quad& q) {
  const Vec2 c = centroid(q);
  std::array<double, 4> key{};
  for (int i = 0; i < 4; ++i) key[i] = std::atan2(q[i].y() - c.y(), q[i].x() - c.x()) + M_PI;
  std::array<int, 4> idx{0, 1, 2, 3};
  std::sort(idx.begin(), idx.end(), [&](int a, int b) { return key[a] < key[b]; });
  return {q[idx[0]], q[idx[1]], q[idx[2]], q[idx[3]]};
}

/// The cyclic shift of `base` (already in model order's direction) whose corner i is nearest
/// to front corner i.
Quad match_to(const Quad& base, const Quad& front) {
  int best = 0;
  double best_cost = HUGE_VAL;
  for (int s = 0; s < 4; ++s) {
    double cost = 0;
    for (int i = 0; i < 4; ++i) cost += (base[(i + s) % 4] - front[i]).squaredNorm();
    if (cost < best_cost) best_cost = cost, best = s;
  }
  Quad out;
  for (int i = 0; i < 4; ++i) out[i] = base[(i + best) % 4];
  return out;
}

bool inside_convex(const Quad& q, const Vec2& p) {
  int sign = 0;
  for (int i = 0; i < 4; ++i) {
    const Vec2 e = q[(i + 1) % 4] - q[i], r = p - q[i];
    const int s = e.x() * r.y() - e.y() * r.x() > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return false;
    sign = s;
  }
  return true;
}

/// One quadrilateral of the target (the front rectangle or the base) being refined.
struct QuadEdges {
  const char* name;                ///< "the front rectangle", "the base"
  Rgb inside, outside;             ///< model colours inside and outside its edges
  Quad corners;                    ///< model order
  std::array<double, 4> rms_px{};  ///< per side
};

/// Locates the 4 edges near the current corners and intersects them; false + message when an
/// edge is not found or the edges do not meet near the rough corners.
bool refine(const depth::Image& im, const TargetImageOptions& options, QuadEdges& q,
            std::string* message) {
  std::array<detail::ImageLine, 4> lines;
  const Vec2 c = centroid(q.corners);
  for (int j = 0; j < 4; ++j) {
    const detail::EdgeSpec spec{q.corners[j], q.corners[(j + 1) % 4], c, q.inside, q.outside};
    const detail::EdgeFit fit = detail::fit_edge(im, spec, options);
    if (!fit.ok) {
      *message = std::string(q.name) + "'s " + kSideNames[j] + " edge: " + fit.problem;
      return false;
    }
    lines[j] = fit.line;
    q.rms_px[j] = fit.rms_px;
  }
  const double max_move_px = 3 * options.edge_band_px + 3;
  for (int j = 0; j < 4; ++j) {
    const std::optional<Vec2> p = detail::intersect(lines[(j + 3) % 4], lines[j]);
    if (!p || (*p - q.corners[j]).norm() > max_move_px) {
      *message = std::string(q.name) + "'s " + kSideNames[(j + 3) % 4] + " and " + kSideNames[j] +
                 " edges do not meet near the corner " + pixel_text(q.corners[j]);
      return false;
    }
    q.corners[j] = *p;
  }
  return true;
}

}  // namespace

TargetImageResult locate_target_in_image(const depth::Image& rectified, const TargetModel& model,
                                         const std::optional<RegionSeeds>& seeds,
                                         const TargetImageOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (const std::string e = model.validate(); !e.empty()) throw std::invalid_argument(e);
  if (const std::string e = rectified.validate(); !e.empty() || rectified.channels != 3)
    throw std::invalid_argument("locate_target_in_image: the image must be RGB (3 channels)" +
                                (e.empty() ? "" : ": " + e));
  TargetImageResult result;
  const detail::TargetRegions regions =
      detail::find_target_regions(rectified, model, seeds, options);
  result.front_region_px = regions.front_px;
  result.back_region_px = regions.back_px;
  if (!regions.ok) {
    result.message = regions.message;
    return result;
  }
  QuadEdges front{"the front rectangle", model.front_rgb, model.side_rgb,
                  model_order(regions.front)};
  QuadEdges base{"the base", model.side_rgb, model.back_rgb,
                 match_to(model_order(regions.base), front.corners)};
  // Twice: the second pass samples across the edges as the first one found them.
  for (int pass = 0; pass < 2; ++pass)
    for (QuadEdges* q : {&front, &base})
      if (!refine(rectified, options, *q, &result.message)) return result;
  for (int i = 0; i < 4; ++i)
    if (!inside_convex(base.corners, front.corners[i])) {
      result.message = "the front rectangle's corner " + pixel_text(front.corners[i]) +
                       " is not inside the base: a side of the target is hidden";
      return result;
    }
  for (int i = 0; i < 4; ++i) {
    result.corners_px[i] = front.corners[i];
    result.corners_px[4 + i] = base.corners[i];
    result.line_rms_px[i] = std::max(front.rms_px[i], front.rms_px[(i + 3) % 4]);
    result.line_rms_px[4 + i] = std::max(base.rms_px[i], base.rms_px[(i + 3) % 4]);
  }
  for (int i = 0; i < kTargetCorners; ++i) {
    const Vec2& p = result.corners_px[i];
    if (!(p.x() >= -0.5 && p.x() < rectified.width - 0.5 && p.y() >= -0.5 &&
          p.y() < rectified.height - 0.5)) {
      result.message =
          "corner " + std::to_string(i) + " " + pixel_text(p) + " is outside the image";
      return result;
    }
  }
  result.ok = true;
  return result;
}

}  // namespace chronoscan::calib
