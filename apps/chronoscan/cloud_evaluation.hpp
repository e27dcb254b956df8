// Reconstruction quality against ground truth: simulated multi-view scans of a known mesh
// (the Stanford bunny from CGAL's data), scored for normals, orientation and the mesh.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chronoscan/cloud/mesh.hpp"

namespace chronoscan::cli {

struct CloudEvalOptions {
  std::vector<double> noise = {0, 0.0025, 0.005};  ///< sigma, fractions of the bbox diagonal
  std::size_t k = 30;                              ///< plane-fit neighbours
  bool adaptive = true;                            ///< grow k while the fit is poor (sec. 2.3.2)
  std::size_t k_max = 150;                         ///< adaptive: largest neighbourhood
  std::size_t patience = 4;                        ///< adaptive: rises of sigma_k tolerated
  double min_sight_cos = -0.5;  ///< neighbourhoods by sight direction; -1 = positions only
  std::uint64_t seed = 1;
  std::size_t samples = 200000;  ///< surface samples for the Chamfer/Hausdorff distances
  bool honeycomb = true;         ///< also mesh with the cut-off off (Fig. 2.11)
  unsigned threads = 0;
};

struct CloudEvalRow {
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
  std::size_t far_vertices_cutoff =
      0;                            ///< mesh vertices beyond rho + delta + a cell of the samples
  std::size_t far_wide_cutoff = 0;  ///< the same, meshing a band 3x as wide (cut-off on)
  std::size_t far_vertices_no_cutoff = 0;  ///< the same, wide band, cut-off off (honeycomb)
  double rho = 0, delta = 0, voxel = 0;
  double seconds = 0;
  cloud::TriangleMesh mesh;  ///< the mesh with the cut-off (for the demo)
};

/// Runs every noise level. `progress` gets a line per stage.
std::vector<CloudEvalRow> evaluate_reconstruction(
    const cloud::TriangleMesh& truth, const CloudEvalOptions& options,
    const std::function<void(const std::string&)>& progress = {});

nlohmann::json eval_rows_json(const std::vector<CloudEvalRow>& rows);
void print_eval_rows(const std::vector<CloudEvalRow>& rows);

/// `chronoscan cloud evaluate`.
void add_cloud_evaluate_command(CLI::App& cloud);

}  // namespace chronoscan::cli
