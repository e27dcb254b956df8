// The greedy interpolators of thesis sec. 5.3.1 built on the Delaunay triangulation of the
// measured pixels (CGAL, exact predicates), and the BILINEAR baseline of sec. 5.8:
// - bilinear: piecewise-linear (barycentric) interpolation on the Delaunay triangles. The
//   thesis gives no detail of its "simple Bilinear Interpolation"; on scattered nodes we read
//   it as the linear interpolant on their Delaunay triangulation.
// - mli: Sibson's natural-neighbour interpolation, eqs. (5.3)-(5.4).
// - lic: natural-neighbour weights times the colour term of eq. (5.5), renormalised, eq. (5.6).
// - plic: as lic, with sigma_c of each natural neighbour from the colour variance of the
//   pixels stolen from it, eq. (5.7).
// Common rules:
// - Measured pixels keep their measured range.
// - Pixels outside the convex hull of the nodes take the range of the nearest node (in pixel
//   distance, as nr); so does every pixel when the nodes are fewer than 3 or all collinear.
// - Nodes whose range is unknown (known_range() false) are left out.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "chronoscan/depth/image.hpp"
#include "chronoscan/depth/sparse_ranges.hpp"

namespace chronoscan::depth {

struct LicOptions {
  double sigma_c = 0.306;  ///< colour scale of eq. (5.5), in units of the image's colour
                           ///< standard deviation, as NrcOptions::sigma_c (Fig. 5.21: 0.306);
                           ///< not the 0-255 grey levels of MrfOptions::sigma_c
};

struct PlicOptions {
  std::size_t min_pixels = 2;  ///< a neighbour with fewer stolen pixels than this has no
                               ///< variance of its own (eq. 5.7 needs n_i >= 2): it uses the
                               ///< variance of the query's whole new Voronoi cell, or, when
                               ///< that too has fewer pixels, the whole image's
  double min_sigma_c = 1.0;    ///< floor on the sigma_c of eq. (5.7), colour units (0-255):
                               ///< a flat stolen area (variance 0) then cuts at any edge
};

/// BILINEAR (sec. 5.8): barycentric interpolation in the Delaunay triangle holding the pixel.
Image bilinear_range(const MeasuredNodes& nodes, unsigned threads = 0);

/// MLI: Sibson natural-neighbour interpolation, eqs. (5.3)-(5.4).
Image natural_neighbour_range(const MeasuredNodes& nodes, unsigned threads = 0);

/// LIC: eq. (5.6), the Sibson weights w_i times exp(-|C_i - C_j|^2 / sigma_c^2) (eq. 5.5),
/// renormalised. Colours are the image's at the node's and at the query's pixel. A non-finite
/// colour distance leaves the colour term out (factor 1) for that neighbour.
Image natural_neighbour_range_colour(const Image& image, const MeasuredNodes& nodes,
                                     const LicOptions& options, unsigned threads = 0);

/// PLIC: eq. (5.6) with sigma_c^2 of neighbour R_i from eq. (5.7): the colour variance of the
/// pixels stolen from R_i, i.e. the pixels closer to the query pixel j than to every node whose
/// nearest node is R_i (ties to the lower node index), counted exactly on the pixel grid.
/// Non-finite colours are left out of the variances. See PlicOptions for small areas.
Image natural_neighbour_range_adaptive(const Image& image, const MeasuredNodes& nodes,
                                       const PlicOptions& options, unsigned threads = 0);

/// One node's share of an interpolated value: `node` indexes MeasuredNodes' arrays.
struct NeighbourWeight {
  std::uint32_t node = 0;
  double weight = 0;
};

/// The Delaunay triangulation of a set of measured nodes, for queries at any (u, v).
/// Read-only queries may run concurrently.
class NaturalNeighbours {
 public:
  explicit NaturalNeighbours(const MeasuredNodes& nodes);
  ~NaturalNeighbours();
  NaturalNeighbours(NaturalNeighbours&&) noexcept;
  NaturalNeighbours& operator=(NaturalNeighbours&&) noexcept;
  NaturalNeighbours(const NaturalNeighbours&) = delete;
  NaturalNeighbours& operator=(const NaturalNeighbours&) = delete;

  /// False when there are fewer than 3 usable nodes or they are all collinear.
  bool two_dimensional() const;
  /// Sibson's weights A_i / A of eq. (5.4) at (u, v), summing to 1; one weight 1 at a node;
  /// on a hull edge the two linear weights of its ends; empty outside the convex hull.
  std::vector<NeighbourWeight> sibson(double u, double v) const;
  /// Barycentric weights of the Delaunay triangle holding (u, v) (two on an edge, one at a
  /// node, zeros dropped); empty outside the convex hull.
  std::vector<NeighbourWeight> barycentric(double u, double v) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chronoscan::depth
