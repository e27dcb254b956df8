#include "chronoscan/cloud/evaluation.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/reconstruction.hpp"
#include "chronoscan/cloud/simulated_scan.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"

namespace chronoscan::cloud {

using nlohmann::json;

NormalOptions ReconstructionEvalOptions::normal_options() const {
  NormalOptions no;
  no.k = k;
  no.adaptive = adaptive;
  no.k_max = std::max(k_max, k);
  no.patience = patience;
  no.threads = threads;
  no.min_sight_cos = std::max(-1.0, min_sight_cos);
  return no;
}

std::string ReconstructionEvalOptions::validate() const {
  if (noise.empty()) return "noise needs at least one level";
  for (double s : noise)
    if (!std::isfinite(s) || s < 0) return "noise levels must be finite and >= 0";
  if (samples == 0) return "samples must be > 0";
  if (std::isnan(min_sight_cos)) return "min_sight_cos must not be NaN";
  return normal_options().validate();
}

namespace {

double consistent_fraction(const std::vector<Vec3>& n, const std::vector<Vec3>& truth,
                           const std::vector<bool>* only = nullptr) {
  std::size_t ok = 0, count = 0;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (only && !(*only)[i]) continue;
    ++count;
    ok += n[i].dot(truth[i]) > 0;
  }
  return count == 0 ? 0.0 : static_cast<double>(ok) / static_cast<double>(count);
}

std::size_t far_vertices(const TriangleMesh& mesh, const KdTree& samples, double limit) {
  std::size_t far = 0;
  for (const auto& v : mesh.vertices) {
    double d2 = 0;
    samples.nearest(v, &d2);
    far += std::sqrt(d2) > limit;
  }
  return far;
}

}  // namespace

std::vector<ReconstructionEvalRow> evaluate_reconstruction(const TriangleMesh& truth,
                                                           const ReconstructionEvalOptions& o,
                                                           common::LogSink* log) {
  if (const auto msg = o.validate(); !msg.empty())
    throw std::invalid_argument("evaluate_reconstruction: " + msg);
  if (truth.triangles.empty())
    throw std::invalid_argument("evaluate_reconstruction: the true mesh has no triangles");
  const auto say = [log](const std::string& s) { common::note(log, s); };
  const double diag = bounding_box(truth.vertices).diagonal();
  const auto views = axis_viewpoints(truth);
  std::vector<Vec3> truth_normals;
  const auto truth_samples = sample_surface(truth, o.samples, o.seed + 99, &truth_normals);
  std::vector<ReconstructionEvalRow> rows;
  for (double noise : o.noise) {
    const auto t0 = std::chrono::steady_clock::now();
    ReconstructionEvalRow row;
    row.noise = noise;
    say(fmt::format("noise {:.2f} % of the diagonal: simulating {} views", 100 * noise,
                    views.size()));
    ScanSimulationOptions so;
    so.noise_sigma = noise * diag;
    so.seed = o.seed;
    const auto scan = simulate_vertex_scan(truth, views, so);
    row.samples = scan.cloud.size();
    row.unseen = scan.unseen;
    // Normals once; each orientation on a copy.
    const NormalOptions no = o.normal_options();
    const KdTree tree(scan.cloud.points);
    say("tangent planes");
    const auto planes =
        estimate_tangent_planes(scan.cloud.points, tree, no,
                                o.min_sight_cos > -1 ? scan.cloud.viewpoints : std::vector<Vec3>{});
    std::vector<double> err;
    std::vector<bool> well(planes.normals.size());
    err.reserve(planes.normals.size());
    for (std::size_t i = 0; i < planes.normals.size(); ++i) {
      const double c = std::min(1.0, std::fabs(planes.normals[i].dot(scan.true_normals[i])));
      err.push_back(std::acos(c) * 180.0 / M_PI);
      well[i] = err.back() < 45.0;
    }
    row.well_estimated = static_cast<double>(std::count(well.begin(), well.end(), true)) /
                         static_cast<double>(std::max<std::size_t>(1, well.size()));
    std::nth_element(err.begin(), err.begin() + static_cast<std::ptrdiff_t>(err.size() / 2),
                     err.end());
    row.normal_error_median_deg = err.empty() ? 0.0 : err[err.size() / 2];
    auto orient = [&](OrientMode mode) {
      auto n = planes.normals;
      OrientOptions oo;
      oo.mode = mode;
      oo.threads = o.threads;
      orient_normals(planes.centres, &n, scan.cloud.viewpoints, oo);
      return n;
    };
    say("orientation: viewpoint, mst, mst+viewpoints");
    row.consistent_viewpoint =
        consistent_fraction(orient(OrientMode::kViewpoint), scan.true_normals);
    const auto mst = orient(OrientMode::kMst);
    row.consistent_mst = consistent_fraction(mst, scan.true_normals);
    row.consistent_mst_well = consistent_fraction(mst, scan.true_normals, &well);
    const auto best = orient(OrientMode::kMstViewpoints);
    row.consistent_mst_viewpoints = consistent_fraction(best, scan.true_normals);
    row.consistent_mst_viewpoints_well = consistent_fraction(best, scan.true_normals, &well);
    // Mesh from the oriented tangent planes.
    say("meshing");
    PointCloud oriented;
    oriented.points = planes.centres;
    oriented.normals = best;
    ReconstructionOptions ro;
    ro.use_input_normals = true;
    ro.marching_cubes.threads = o.threads;
    const KdTree centre_tree(planes.centres);
    const auto dn = estimate_density_noise(planes.centres, best, scan.cloud.points, centre_tree);
    row.rho = dn.rho;
    row.delta = dn.delta;
    ro.sdf.rho = dn.rho;
    ro.sdf.delta = dn.delta;
    // The production setting: cells within rho + delta of a tangent-plane centre.
    auto r = reconstruct_surface(oriented, ro);
    row.voxel = r.marching_cubes.voxel;
    const auto topo = mesh_topology(r.mesh);
    row.mesh_vertices = topo.vertices;
    row.mesh_triangles = topo.triangles;
    row.mesh_components = topo.components;
    // Farther than rho + delta (plus a cell, the marching-cubes resolution) from every sample.
    const double limit = dn.rho + dn.delta + row.voxel;
    row.far_vertices_cutoff = far_vertices(r.mesh, tree, limit);
    if (!r.mesh.triangles.empty()) {
      std::vector<Vec3> mn;
      const auto ms = sample_surface(r.mesh, o.samples, o.seed + 7, &mn);
      const auto cmp = compare_surfaces(ms, mn, truth_samples, truth_normals);
      row.chamfer_mean = cmp.chamfer_mean / diag;
      row.hausdorff = cmp.hausdorff / diag;
    }
    if (o.honeycomb) {
      // Fig. 2.11: a band three times as wide, so that what the field does away from the
      // samples shows, with the cut-off on and off.
      say("meshing in a wide band with and without the rho + delta cut-off");
      ro.marching_cubes.band = 3 * (dn.rho + dn.delta);
      row.far_wide_cutoff = far_vertices(reconstruct_surface(oriented, ro).mesh, tree, limit);
      ro.sdf.cutoff = false;
      row.far_vertices_no_cutoff =
          far_vertices(reconstruct_surface(oriented, ro).mesh, tree, limit);
    }
    row.mesh = std::move(r.mesh);
    row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string eval_rows_json(const std::vector<ReconstructionEvalRow>& rows) {
  json out = json::array();
  for (const auto& r : rows) {
    out.push_back(
        {{"noise_fraction_of_diagonal", r.noise},
         {"samples", r.samples},
         {"unseen_vertices", r.unseen},
         {"normal_error_median_deg", r.normal_error_median_deg},
         {"consistent_viewpoint_only", r.consistent_viewpoint},
         {"consistent_mst", r.consistent_mst},
         {"consistent_mst_viewpoints", r.consistent_mst_viewpoints},
         {"well_estimated_fraction", r.well_estimated},
         {"consistent_mst_among_well_estimated", r.consistent_mst_well},
         {"consistent_mst_viewpoints_among_well_estimated", r.consistent_mst_viewpoints_well},
         {"chamfer_mean_diagonals", r.chamfer_mean},
         {"hausdorff_diagonals", r.hausdorff},
         {"mesh_vertices", r.mesh_vertices},
         {"mesh_triangles", r.mesh_triangles},
         {"mesh_components", r.mesh_components},
         {"vertices_beyond_rho_delta", r.far_vertices_cutoff},
         {"wide_band_vertices_beyond_rho_delta_cutoff_on", r.far_wide_cutoff},
         {"wide_band_vertices_beyond_rho_delta_cutoff_off", r.far_vertices_no_cutoff},
         {"rho", r.rho},
         {"delta", r.delta},
         {"voxel", r.voxel},
         {"seconds", r.seconds}});
  }
  return out.dump(2);
}

std::string format_eval_table(const std::vector<ReconstructionEvalRow>& rows) {
  std::string out;
  out += fmt::format(
      "{:>6} {:>7} {:>8} {:>9} {:>7} {:>9} {:>7} {:>7} {:>7} {:>10} {:>11} {:>5} {:>5} {:>7} "
      "{:>8}\n",
      "noise%", "samples", "normal°", "view-only", "mst", "mst+views", "<45°", "mst<45", "m+v<45",
      "chamfer/d", "hausdorff/d", "comps", "far", "wide:on", "wide:off");
  for (const auto& r : rows) {
    out += fmt::format(
        "{:>6.2f} {:>7} {:>8.2f} {:>9.4f} {:>7.4f} {:>9.4f} {:>7.4f} {:>7.4f} {:>7.4f} "
        "{:>10.2e} {:>11.2e} {:>5} {:>5} {:>7} {:>8}\n",
        100 * r.noise, r.samples, r.normal_error_median_deg, r.consistent_viewpoint,
        r.consistent_mst, r.consistent_mst_viewpoints, r.well_estimated, r.consistent_mst_well,
        r.consistent_mst_viewpoints_well, r.chamfer_mean, r.hausdorff, r.mesh_components,
        r.far_vertices_cutoff, r.far_wide_cutoff, r.far_vertices_no_cutoff);
  }
  out += fmt::format(
      "(normal° = median unsigned angle to the true normal; view-only / mst / mst+views = "
      "fraction oriented like the true outward normal; <45° = fraction of normals within 45° of "
      "the true line, mst<45 and m+v<45 = consistency among those; distances in bbox diagonals; "
      "far = mesh vertices farther than rho + delta + one cell from every sample; wide = the same "
      "meshing a band 3x as wide, cut-off on / off, as in Fig. 2.11)\n");
  return out;
}

}  // namespace chronoscan::cloud
