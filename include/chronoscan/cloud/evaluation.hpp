// Reconstruction quality against ground truth (thesis ch. 2): simulated multi-view scans of
// a known mesh (the Stanford bunny from CGAL's data), scored for the normals (sec. 2.3.1-
// 2.3.2), their orientation (sec. 2.3.3, eq. 2.3) and the mesh (sec. 2.4-2.5, Fig. 2.11).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"
#include "chronoscan/cloud/normals.hpp"
#include "chronoscan/common/log.hpp"

namespace chronoscan::cloud {

/// The ground truth of the evaluation and the demo: the Stanford bunny, as data/fetch.sh
/// stores it (from Debian's libcgal-demo).
inline constexpr const char* kDefaultTruthMesh = "data/cache/real/bunny00.off";

struct ReconstructionEvalOptions {
  std::vector<double> noise = {0, 0.0025, 0.005};  ///< sigma, fractions of the bbox diagonal
  std::size_t k = 30;                              ///< plane-fit neighbours, points
  bool adaptive = true;                            ///< grow k while the fit is poor (sec. 2.3.2)
  std::size_t k_max = 150;       ///< adaptive: largest neighbourhood, points (at least k is used)
  std::size_t patience = 4;      ///< adaptive: rises of sigma_k tolerated
  double min_sight_cos = -0.5;   ///< neighbourhoods by sight direction; <= -1 = positions only
  std::uint64_t seed = 1;        ///< scan noise; surface samples use seed + 99 and seed + 7
  std::size_t samples = 200000;  ///< surface samples for the Chamfer/Hausdorff distances
  bool honeycomb = true;         ///< also mesh a wide band with the cut-off on and off (Fig. 2.11)
  unsigned threads = 0;          ///< 0 = all cores

  /// The tangent-plane options these give (k_max at least k, min_sight_cos at least -1).
  NormalOptions normal_options() const;
  /// Empty when usable; otherwise a message naming the first bad field.
  std::string validate() const;
};

/// One noise level's scores.
struct ReconstructionEvalRow {
  double noise = 0;  ///< fraction of the diagonal
  std::size_t samples = 0, unseen = 0;
  double normal_error_median_deg = 0;  ///< unsigned angle to the true normal
  double consistent_viewpoint = 0, consistent_mst = 0, consistent_mst_viewpoints = 0;
  /// The same among the normals whose line is within 45 degrees of the truth (where the
  /// estimate leaves the sign well defined): orientation errors without estimation errors.
  double well_estimated = 0;  ///< fraction of normals within 45 degrees (unsigned)
  double consistent_mst_well = 0, consistent_mst_viewpoints_well = 0;
  double chamfer_mean = 0, hausdorff = 0;  ///< mesh vs true surface, in diagonals
  std::size_t mesh_vertices = 0, mesh_triangles = 0, mesh_components = 0;
  std::size_t far_vertices_cutoff = 0;     ///< mesh vertices beyond rho + delta + a cell of
                                           ///< the samples
  std::size_t far_wide_cutoff = 0;         ///< the same, meshing a band 3x as wide (cut-off on)
  std::size_t far_vertices_no_cutoff = 0;  ///< the same, wide band, cut-off off (honeycomb)
  double rho = 0, delta = 0, voxel = 0;
  double seconds = 0;
  TriangleMesh mesh;  ///< the mesh with the cut-off (for the demo)
};

/// Runs every noise level of `options.noise` on `truth` (a mesh with triangles): six axis
/// views, tangent planes, the three orientations, the mesh. `log` gets a line per stage.
/// Throws std::invalid_argument for invalid options or a mesh without triangles.
std::vector<ReconstructionEvalRow> evaluate_reconstruction(const TriangleMesh& truth,
                                                           const ReconstructionEvalOptions& options,
                                                           common::LogSink* log = nullptr);

/// The rows as the table `chronoscan cloud evaluate` prints, with its legend (ends in '\n').
std::string format_eval_table(const std::vector<ReconstructionEvalRow>& rows);

/// The rows as a JSON array (text, indented by 2, no trailing newline).
std::string eval_rows_json(const std::vector<ReconstructionEvalRow>& rows);

}  // namespace chronoscan::cloud
