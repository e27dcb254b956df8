// Internals of locate_target_in_image (thesis sec. 4.2.4), shared by target_image.cpp (the
// stages and the corner order), target_image_regions.cpp (the coloured regions and their
// rough quadrilaterals, with OpenCV) and image_edges.cpp (the sub-pixel edges).
#pragma once

#include <array>
#include <optional>
#include <string>

#include "chronoscan/calib/target_image.hpp"

namespace chronoscan::calib::detail {

using Quad = std::array<Vec2, 4>;  ///< corners in cyclic order (either direction)

/// The coloured regions of the target and their rough outlines (pixel accuracy).
struct TargetRegions {
  bool ok = false;
  std::string message;  ///< why not, when !ok
  Quad front{};         ///< the front region's rough quadrilateral
  Quad base{};          ///< the back region's hole around the front: the base
  Vec2 front_centroid{0, 0};
  std::size_t front_px = 0, back_px = 0;
};

/// The front region (seeded, or the largest of the front colour with a back region around
/// it) and the hole of the back region that contains it, each reduced to 4 rough corners.
TargetRegions find_target_regions(const depth::Image& rectified, const TargetModel& model,
                                  const std::optional<RegionSeeds>& seeds,
                                  const TargetImageOptions& options);

/// A line of the image: the points x with normal . x = offset; `normal` is a unit vector
/// pointing from the region inside the edge to the region outside it.
struct ImageLine {
  Vec2 normal{0, 1};
  double offset = 0;
};

/// The straight edge between two colours near the rough side p0 -> p1.
struct EdgeFit {
  bool ok = false;
  std::string problem;  ///< why not, when !ok
  ImageLine line;
  double rms_px = 0;        ///< of the inlier edge points about the line
  std::size_t points = 0;   ///< sub-pixel edge points found
  std::size_t inliers = 0;  ///< of them, kept by the robust fit
};

struct EdgeSpec {
  Vec2 p0{0, 0}, p1{0, 0};  ///< the rough side, within ~edge_band_px of the edge
  Vec2 inside_point{0, 0};  ///< any point on the inside of the edge (the region's centroid)
  Rgb inside_rgb{0, 0, 0};  ///< model colour inside the edge
  Rgb outside_rgb{0, 0, 0};
};

/// Samples `options.edge_samples` positions along the side (away from its ends), finds the
/// edge across it at each to sub-pixel accuracy (a blurred-step model fitted to the pixels of
/// a short strip, on the projection of the colour onto the difference of the two model
/// colours), then fits a line robustly to those points.
EdgeFit fit_edge(const depth::Image& rectified, const EdgeSpec& spec,
                 const TargetImageOptions& options);

/// "(u, v)" with one decimal, for messages.
std::string pixel_text(const Vec2& p);

/// The intersection of two lines; nullopt when (nearly) parallel.
std::optional<Vec2> intersect(const ImageLine& a, const ImageLine& b);

}  // namespace chronoscan::calib::detail
