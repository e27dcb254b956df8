// Marching cubes (thesis appendix D) on a sparse grid around seed points, with linear edge
// interpolation, for Hoppe's signed distance function (sec. 2.4.1) or any scalar field.
//
// The grid's corners are the integer multiples of the voxel edge length (world frame).
// Only cells whose box lies within `band` of a seed are visited; each of their corners is
// evaluated once. A cell with an undefined corner produces no triangles. The zero set is
// extracted with "positive" meaning f >= 0.
//
// Polygons are built face by face: on each cell face the edge intersections are joined by
// segments, an ambiguous face (corners alternating in sign) being decided by the sign of
// the bilinear interpolant at its saddle point (the asymptotic decider), computed from the
// face's four values in a fixed order, so that the two cells sharing a face always agree.
// The segments are chained into closed loops and triangulated without diagonals lying in a
// cell face. The output is an indexed mesh with one vertex per cut grid edge (plus, rarely,
// one inside a cell whose loop cannot be triangulated otherwise), triangles counter-clockwise seen
// from the positive side (outside, for a signed distance that is positive in front of the surface),
// and watertight wherever the field is defined around a closed surface.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/point_cloud.hpp"
#include "chronoscan/cloud/signed_distance.hpp"

namespace chronoscan::cloud {

struct MarchingCubesOptions {
  double voxel = 0;      ///< cell edge length (m); 0 = rho of the SignedDistance (required
                         ///< > 0 for a generic field)
  double band = 0;       ///< visit only cells within this distance (m) of a seed; 0 = rho +
                         ///< delta of the SignedDistance, 2 x voxel for a generic field
  unsigned threads = 0;  ///< 0 = all cores
  /// Empty if voxel and band are finite and >= 0; otherwise a message.
  std::string validate() const;
};

struct MarchingCubesSummary {
  std::size_t cells_visited = 0;       ///< cells within the band of a seed
  std::size_t cells_with_surface = 0;  ///< visited cells, all corners defined, sign change
  std::size_t cells_undefined = 0;     ///< visited cells with an undefined corner
  std::size_t field_evaluations = 0;   ///< grid corners evaluated (each once)
  std::size_t centre_vertices = 0;     ///< extra vertices inside cells (see CellPolygons)
  std::size_t blocks = 0;              ///< 8^3-cell blocks touched
  double voxel = 0;                    ///< as used (m)
  double band = 0;                     ///< as used (m)
  std::string message;                 ///< one line for logs
};

/// A field evaluated in batches: values[j] = f(queries[j]), NaN where undefined. Called
/// concurrently from several threads, once per block of the grid.
using BatchField = std::function<void(const Vec3* queries, std::size_t n, double* values)>;

/// The zero set of `field` near `seeds`. Throws std::invalid_argument for invalid options,
/// voxel == 0, no seeds, a non-finite seed or a grid too fine for the seeds' extent
/// (more than 2^24 cells along an axis).
TriangleMesh marching_cubes_batch(const BatchField& field, const std::vector<Vec3>& seeds,
                                  const MarchingCubesOptions& options,
                                  MarchingCubesSummary* summary = nullptr);

/// The same for a pointwise field (nullopt = undefined).
TriangleMesh marching_cubes(const std::function<std::optional<double>(const Vec3&)>& field,
                            const std::vector<Vec3>& seeds, const MarchingCubesOptions& options,
                            MarchingCubesSummary* summary = nullptr);

/// Hoppe's surface: the zero set of `sdf` around its tangent-plane centres.
TriangleMesh marching_cubes(const SignedDistance& sdf, const MarchingCubesOptions& options,
                            MarchingCubesSummary* summary = nullptr);

namespace mc_detail {

// The cube's conventions, exposed for the table tests.
// Corner c (0..7) is at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) cells.
// Edge e (0..11) runs along axis a = e / 4 from corner edge_corner(e, 0) to
// edge_corner(e, 1), at offsets bu = e & 1, bv = (e >> 1) & 1 along axes u = (a + 1) % 3
// and v = (a + 2) % 3.
// Face f (0..5) is the face of axis f / 2 at side f % 2 (0 = low, 1 = high).
int edge_corner(int edge, int end);
/// The two faces containing `edge`.
std::array<int, 2> edge_faces(int edge);

/// The polygons of one cell: loops of edge indices, each a closed polygon (its last vertex
/// joins its first), counter-clockwise seen from the positive side, and their triangles.
/// Triangle vertex v < 12 is the intersection on edge v; v = 12 + l is an extra vertex
/// inside the cell at the mean of loop l's vertices, used (and listed in centre_loops) only
/// for the few loops that cannot be triangulated without a diagonal lying in a cube face
/// (such a diagonal could coincide with the neighbouring cell's and break manifoldness).
struct CellPolygons {
  std::uint8_t loop_count = 0;
  std::array<std::uint8_t, 4> loop_length{};
  std::array<std::uint8_t, 12> loop_edges{};  ///< the loops, one after the other
  std::uint8_t centre_loops = 0;              ///< bit l: loop l is fanned around its centre
  std::uint8_t triangle_count = 0;
  std::array<std::array<std::uint8_t, 3>, 12> triangles{};
};

/// The polygons for corner signs `signs` (bit c set = corner c positive) with the ambiguous
/// faces decided by `join` (bit f set = the positive corners of face f are joined; ignored
/// for unambiguous faces).
const CellPolygons& cell_polygons(unsigned signs, unsigned join);

/// Whether face f is ambiguous (its corners alternate in sign) for `signs`.
bool face_ambiguous(unsigned signs, int face);

}  // namespace mc_detail

}  // namespace chronoscan::cloud
