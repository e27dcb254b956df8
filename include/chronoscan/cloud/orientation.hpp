// Consistent normal orientation (thesis sec. 2.3.3, app. C): flipping normals towards the
// sensor (eq. 2.2), Hoppe's propagation along a minimum spanning tree of the Riemannian
// graph, and the thesis' extension with viewpoint pseudo-nodes (eq. 2.3).
//
// Minimum spanning forest: Kruskal on the edge list (costs radix-sorted as 32-bit floats,
// union-find), then a breadth-first walk of each tree from its seed. Orientation along a
// tree does not depend on the order the tree is walked, so this equals Prim's propagation
// on the same tree; O(E log V) at worst, flat arrays, no per-node allocation.
//
// Viewpoint pseudo-nodes: every viewpoint is correctly oriented by definition, so all of
// them are joined to one virtual root by zero-cost edges; an MST of that graph is an MST of
// the thesis graph. Each point has one edge to the root, of cost
//   viewpoint_weight * (1 - |(v_i - o_i) / |v_i - o_i| . n_i|)   (eq. 2.3),
// so a point reached by it is oriented towards v_i (eq. 2.2) and a point reached from
// another point consistently with it. A viewpoint that is not finite or coincides with the
// point means "not seen": no edge. Trees without the root fall back to Hoppe's seed: the
// point with the largest z, its normal turned to +z (right for a closed surface seen
// from outside, whose topmost point faces up).
//
// Improvements over the thesis, both as extra terms of the point-to-point edge cost (an MST
// is still computed exactly, of the modified graph; both weights 0 give Hoppe's cost):
//  - cross_edge_weight: Hoppe's cost 1 - |n_i . n_j| is zero between the two sides of a thin
//    part (antiparallel normals), so the tree crosses freely from one side to the other and
//    the propagation flips one side. Added: cross_edge_weight * |n_i . d| * |n_j . d| with
//    d = (o_j - o_i) / |o_j - o_i|: ~0 for neighbours along a surface (d in both tangent
//    planes; at a crease in at least one), ~cross_edge_weight for a neighbour straight across
//    a thin part. Helps without viewpoints (a closed thin part is then oriented round its rim),
//    but it also taxes edges at creases where a box stands on a floor: on a 200 k-point room
//    scene it lowered consistency from 0.914 to 0.861 (bench/peers), so it is off by default.
//  - conflict_weight (kMstViewpoints): when both ends have viewpoints, with
//    c_i = n_i . (v_i - o_i) / |v_i - o_i|, an edge with (n_i . n_j) c_i c_j < 0 would carry
//    an orientation that contradicts what both viewpoints say (eq. 2.2). Added:
//    conflict_weight * |c_i| |c_j|, i.e. in proportion to how reliable (how head-on) both
//    views are. This is what separates two sides of a part thinner than the plane-fit
//    neighbourhood, whose tangent planes (and centres) coincide so that no geometric cue is
//    left: the thesis' pseudo-nodes alone do not, because the cross edges cost ~0 and are
//    taken before the viewpoint edges. Grazing, unreliable views (Fig. 2.4) add little.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/point_cloud.hpp"

namespace chronoscan::cloud {

enum class OrientMode {
  kNone,          ///< leave the normals as they are
  kViewpoint,     ///< flip n_i where n_i . (v_i - o_i) < 0, eq. (2.2)
  kMst,           ///< Hoppe: propagate along an MST of the Riemannian graph
  kMstViewpoints  ///< the thesis: MST with viewpoint pseudo-nodes, eq. (2.3)
};

/// The name table: "none", "viewpoint", "mst", "mst+viewpoints" (the CLI's --orient).
const char* orient_mode_name(OrientMode mode);
/// nullopt for an unknown name.
std::optional<OrientMode> parse_orient_mode(std::string_view name);

struct OrientOptions {
  OrientMode mode = OrientMode::kMstViewpoints;
  std::size_t k = 12;              ///< Riemannian graph: symmetrised k-nearest-neighbour graph
  double viewpoint_weight = 1.0;   ///< factor on the viewpoint edge cost (eq. 2.3), >= 0;
                                   ///< larger trusts the viewpoints less
  double cross_edge_weight = 0.0;  ///< penalty on edges across a thin part (see above), >= 0;
                                   ///< 0 (with conflict_weight 0) = Hoppe's cost
  double conflict_weight = 1.0;    ///< kMstViewpoints: penalty on edges contradicting both
                                   ///< viewpoints (see above), >= 0
  unsigned threads = 0;            ///< 0 = all cores
  std::string validate() const;
};

struct OrientSummary {
  std::size_t flipped = 0;              ///< normals whose sign changed
  std::size_t components = 0;           ///< trees of the spanning forest (the one holding the
                                        ///< viewpoint root counts once)
  std::size_t seeded_by_viewpoint = 0;  ///< points oriented by their viewpoint edge / eq. 2.2
  std::size_t seeded_arbitrarily = 0;   ///< trees seeded by Hoppe's +z rule
  double tree_cost = 0;                 ///< total cost of the spanning forest
  std::string message;                  ///< empty, or a note (e.g. a fallback taken)
};

/// Orients `normals` (unit, one per centre) in place. `viewpoints` is empty, one sensor
/// position for every point, or one per point (v_i; non-finite = unknown). kMstViewpoints
/// without viewpoints does kMst and says so in message. Builds a kd-tree over the centres
/// and its k-NN graph. Throws std::invalid_argument for bad options or sizes, or kViewpoint
/// without viewpoints.
OrientSummary orient_normals(const std::vector<Vec3>& centres, std::vector<Vec3>* normals,
                             const std::vector<Vec3>& viewpoints, const OrientOptions& options);

/// The same on a given neighbour graph over the centres (graph->size() == centres.size();
/// its own k is used, options.k is ignored); it is symmetrised here.
OrientSummary orient_normals(const std::vector<Vec3>& centres, std::vector<Vec3>* normals,
                             const std::vector<Vec3>& viewpoints, const OrientOptions& options,
                             const NeighbourGraph* graph);

/// Cost of the Riemannian graph edge between points i and j as used by the MST:
/// 1 - |n_i . n_j| + the cross-edge term + the conflict term when vi and vj are given (null
/// or non-finite = no viewpoint). Exposed for tests.
double riemannian_edge_cost(const Vec3& oi, const Vec3& ni, const Vec3& oj, const Vec3& nj,
                            const OrientOptions& options, const Vec3* vi = nullptr,
                            const Vec3* vj = nullptr);
/// Cost of the edge from a point to its viewpoint, viewpoint_weight * eq. (2.3); negative
/// when there is no edge (viewpoint unknown or at the point).
double viewpoint_edge_cost(const Vec3& oi, const Vec3& ni, const Vec3& v, double viewpoint_weight);

}  // namespace chronoscan::cloud
