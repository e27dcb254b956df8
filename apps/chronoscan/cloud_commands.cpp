// `chronoscan cloud ...`: point clouds and surface reconstruction (thesis ch. 2).
#include "cloud_commands.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <tuple>

#include "chronoscan/cloud/describe.hpp"
#include "chronoscan/cloud/evaluation.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/reconstruction.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/plot/mesh_render.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cc = chronoscan::cloud;
using nlohmann::json;

namespace {

cc::PointCloud load_cloud(const std::string& path) {
  auto c = cc::read_point_cloud(path);
  if (auto m = c.validate(); !m.empty()) throw Error(path + ": " + m);
  if (c.empty()) throw Error(path + ": no points");
  return c;
}

// The file's mesh, if it is a mesh file with triangles.
std::optional<cc::TriangleMesh> read_mesh_if_any(const std::string& path) {
  try {
    if (auto mesh = cc::read_mesh(path); mesh.triangle_count() > 0) return mesh;
  } catch (const cc::CloudIoError&) {  // a point-only format, or no face element
  }
  return std::nullopt;
}

void write_json(const std::string& path, const json& j) {
  if (!path.empty()) common::write_file_atomically(path, j.dump(2) + "\n");
}

// The flags of normals and mesh, bound into the pipeline's options.
struct PipelineArgs {
  std::string input, output, json_path;
  cc::ReconstructionOptions o;
  std::string orient = "auto";
  std::vector<std::string> viewpoints;

  void add(CLI::App* c) {
    auto& n = o.normals;
    c->add_option("--k", n.k, "neighbourhood size for the plane fit, points (sec. 2.3.1)");
    c->add_flag("--adaptive", n.adaptive,
                "grow k while the surface variation is poor (sec. 2.3.2)");
    c->add_option("--k-max", n.k_max, "adaptive: largest neighbourhood, points");
    c->add_option("--max-variation", n.max_variation,
                  "adaptive: target surface variation (eq. 2.1)");
    c->add_option("--patience", n.patience,
                  "adaptive: stop after the variation rose this many steps running (1 = the "
                  "thesis' rule)");
    c->add_option("--min-sight-cos", n.min_sight_cos,
                  "with viewpoints: fit each plane only to neighbours seen from directions "
                  "with at least this cosine to its own (-1 = positions only)");
    c->add_flag("--drop-outliers", n.drop_outliers,
                "drop points needing more than --k-max or far from their centroid (sec. 2.5.1)");
    c->add_option("--orient", orient,
                  "none, viewpoint, mst or mst+viewpoints (default: mst+viewpoints when the "
                  "cloud or --viewpoint gives viewpoints, else mst)");
    c->add_option("--orient-k", o.orientation.k,
                  "Riemannian graph neighbours for the MST (sec. 2.3.3)");
    c->add_option("--viewpoint", viewpoints,
                  "sensor position X,Y,Z for every point (repeatable: the nearest is used); "
                  "overrides per-point vx,vy,vz");
    c->add_option("--threads", n.threads, "threads (0 = all cores)");
  }

  // The input with its viewpoints, and the options completed from it.
  cc::PointCloud load() {
    auto cloud = load_cloud(input);
    o.normals.k_max = std::max(o.normals.k_max, o.normals.k);
    o.orientation.threads = o.marching_cubes.threads = o.normals.threads;
    std::vector<cc::Vec3> vs;
    for (const auto& v : viewpoints) {
      const auto x = parse_number_list(v, "--viewpoint");
      if (x.size() != 3) throw Error(fmt::format("--viewpoint needs X,Y,Z, got '{}'", v));
      vs.emplace_back(x[0], x[1], x[2]);
    }
    if (!vs.empty()) cloud.viewpoints.assign(cloud.size(), vs[0]);
    for (std::size_t i = 0; i < cloud.size() && vs.size() > 1; ++i) {  // the nearest
      double best = (cloud.points[i] - vs[0]).squaredNorm();
      for (const auto& v : vs)
        if (const double d = (cloud.points[i] - v).squaredNorm(); d < best) {
          best = d;
          cloud.viewpoints[i] = v;
        }
    }
    const auto mode =
        orient == "auto"
            ? std::optional<cc::OrientMode>(cloud.has_viewpoints() ? cc::OrientMode::kMstViewpoints
                                                                   : cc::OrientMode::kMst)
            : cc::parse_orient_mode(orient);
    if (!mode)
      throw Error("--orient must be none, viewpoint, mst or mst+viewpoints, not '" + orient + "'");
    o.orientation.mode = *mode;
    if ((*mode == cc::OrientMode::kViewpoint || *mode == cc::OrientMode::kMstViewpoints) &&
        !cloud.has_viewpoints())
      throw Error("--orient " + orient +
                  " needs viewpoints: per-point vx,vy,vz in the input or --viewpoint X,Y,Z");
    if (auto msg = o.validate(); !msg.empty()) throw std::invalid_argument(msg);
    return cloud;
  }
};

void run_info(const std::string& input, bool json_out) {
  const auto cloud = cc::read_point_cloud(input);
  if (auto m = cloud.validate(); !m.empty()) throw Error(input + ": " + m);
  const auto mesh = read_mesh_if_any(input);
  const auto d = cc::describe_cloud(input, cloud, mesh ? &*mesh : nullptr);
  fmt::print("{}", json_out ? d.json + "\n" : d.text);
}

void run_normals(PipelineArgs& a) {
  auto cloud = a.load();
  const auto t0 = std::chrono::steady_clock::now();
  note(fmt::format("{}: tangent planes of {} points (k = {}{})", a.input, cloud.size(),
                   a.o.normals.k,
                   a.o.normals.adaptive ? fmt::format(", adaptive to {}", a.o.normals.k_max) : ""));
  auto planes = cc::estimate_tangent_planes(cloud.points, cc::KdTree(cloud.points), a.o.normals,
                                            cloud.viewpoints);
  const auto t1 = std::chrono::steady_clock::now();
  cc::OrientSummary os;
  if (a.o.orientation.mode != cc::OrientMode::kNone) {
    note("orienting normals");
    os = cc::orient_normals(planes.centres, &planes.normals, cloud.viewpoints, a.o.orientation);
  }
  const double s1 = std::chrono::duration<double>(t1 - t0).count();
  const double s2 = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  cloud.normals = planes.normals;
  const cc::PointCloud out = planes.dropped > 0 ? cloud.select(cc::keep_mask(planes)) : cloud;
  cc::write_point_cloud(a.output, out);
  fmt::print(
      "{} -> {}: {} points with normals ({} dropped); planes {:.3f} s, orientation {:.3f} s "
      "({} flipped, {} components)\n",
      a.input, a.output, out.size(), planes.dropped, s1, s2, os.flipped, os.components);
  write_json(a.json_path, {{"input", a.input},
                           {"output", a.output},
                           {"points", out.size()},
                           {"dropped", planes.dropped},
                           {"seconds_planes", s1},
                           {"seconds_orientation", s2},
                           {"flipped", os.flipped},
                           {"components", os.components},
                           {"tree_cost", os.tree_cost},
                           {"seeded_by_viewpoint", os.seeded_by_viewpoint}});
}

void run_mesh(PipelineArgs& a, const std::string& png) {
  const auto cloud = a.load();
  if (a.o.use_input_normals && !cloud.has_normals())
    throw Error(a.input + ": --use-normals, but no normals");
  const auto r = cc::reconstruct_surface(
      cloud, a.o, [&](const std::string& s) { note(fmt::format("{}: {}", a.input, s)); });
  if (r.mesh.triangles.empty()) throw Error(a.input + ": no surface was extracted");
  cc::write_mesh_ply(a.output, r.mesh);
  const auto topo = cc::mesh_topology(r.mesh);
  fmt::print(
      "{} -> {}: {} vertices, {} triangles, {} components, {} boundary edges; "
      "rho {:.4g}, delta {:.4g}, voxel {:.4g}; {:.2f} s normals, {:.2f} s orientation, "
      "{:.2f} s meshing\n",
      a.input, a.output, topo.vertices, topo.triangles, topo.components, topo.boundary_edges,
      r.density_noise.rho, r.density_noise.delta, r.marching_cubes.voxel, r.seconds_normals,
      r.seconds_orientation, r.seconds_mesh);
  if (!png.empty()) {
    common::write_file_atomically(png, plot::render_mesh_png(r.mesh));
    fmt::print("picture -> {}\n", png);
  }
  write_json(a.json_path, {{"input", a.input},
                           {"output", a.output},
                           {"vertices", topo.vertices},
                           {"triangles", topo.triangles},
                           {"components", topo.components},
                           {"boundary_edges", topo.boundary_edges},
                           {"non_manifold_edges", topo.non_manifold_edges},
                           {"rho", r.density_noise.rho},
                           {"delta", r.density_noise.delta},
                           {"voxel", r.marching_cubes.voxel},
                           {"cells_visited", r.marching_cubes.cells_visited},
                           {"seconds_normals", r.seconds_normals},
                           {"seconds_orientation", r.seconds_orientation},
                           {"seconds_mesh", r.seconds_mesh}});
}

struct CompareArgs {
  std::string input, reference, json_path;
  std::size_t samples = 200000;
  std::uint64_t seed = 1;
};

// A mesh is sampled on its surface; a cloud is taken as it is.
bool surface_points(const std::string& path, std::size_t samples, std::uint64_t seed,
                    std::vector<cc::Vec3>* pts, std::vector<cc::Vec3>* normals) {
  const auto mesh = read_mesh_if_any(path);
  if (mesh) *pts = cc::sample_surface(*mesh, samples, seed, normals);
  if (!mesh) {
    auto c = cc::read_point_cloud(path);
    if (auto m = c.validate(); !m.empty()) throw Error(path + ": " + m);
    *pts = std::move(c.points);
    *normals = std::move(c.normals);
  }
  if (pts->empty()) throw Error(path + ": no points to compare");
  return mesh.has_value();
}

void run_compare(const CompareArgs& a) {
  std::vector<cc::Vec3> pa, na, pb, nb;
  const bool ma = surface_points(a.input, a.samples, a.seed, &pa, &na);
  const bool mb = surface_points(a.reference, a.samples, a.seed + 1, &pb, &nb);
  const auto c = cc::compare_surfaces(pa, na, pb, nb);
  const auto& nerr = c.normal_error_median_deg;
  write_json(a.json_path, {{"input", a.input},
                           {"reference", a.reference},
                           {"input_is_mesh", ma},
                           {"reference_is_mesh", mb},
                           {"samples_input", c.samples_a},
                           {"samples_reference", c.samples_b},
                           {"chamfer_mean", c.chamfer_mean},
                           {"hausdorff", c.hausdorff},
                           {"input_to_reference_mean", c.a_to_b_mean},
                           {"reference_to_input_mean", c.b_to_a_mean},
                           {"input_to_reference_max", c.a_to_b_max},
                           {"reference_to_input_max", c.b_to_a_max},
                           {"input_to_reference_p95", c.a_to_b_p95},
                           {"normal_error_median_deg", nerr ? json(*nerr) : json(nullptr)}});
  fmt::print("{} vs {}: Chamfer mean {:.6g}, Hausdorff {:.6g}{}\n", a.input, a.reference,
             c.chamfer_mean, c.hausdorff,
             nerr ? fmt::format(", median normal error {:.3f} deg", *nerr) : "");
}

void run_evaluate(const std::string& mesh, const cc::ReconstructionEvalOptions& o,
                  const std::string& json_path) {
  cc::TriangleMesh truth;
  try {
    truth = cc::read_mesh(mesh);
  } catch (const cc::CloudIoError& e) {
    throw Error(std::string(e.what()) + " (run data/fetch.sh to get the real data)");
  }
  if (truth.triangles.empty()) throw Error(mesh + ": no triangles");
  StderrLog log;
  const auto rows = cc::evaluate_reconstruction(truth, o, &log);
  fmt::print("{}", cc::format_eval_table(rows));
  if (!json_path.empty()) common::write_file_atomically(json_path, cc::eval_rows_json(rows) + "\n");
}

}  // namespace

void add_cloud_commands(CLI::App& app) {
  auto* cloud =
      app.add_subcommand("cloud", "Point clouds and surface reconstruction (thesis ch. 2)");
  cloud->require_subcommand(1);
  const auto input = [](CLI::App* c, std::string& to) {
    c->add_option("input", to, "PLY, PCD, XYZ, PWN or OFF file")->required();
  };
  auto* c =
      cloud->add_subcommand("info", "Counts, attributes, extent and spacing of a cloud or mesh");
  auto info = std::make_shared<std::pair<std::string, bool>>();
  input(c, info->first);
  c->add_flag("--json", info->second, "one JSON object");
  c->footer("Example:\n  chronoscan cloud info table_scene_lms400.pcd --json");
  c->callback([info] { run_info(info->first, info->second); });

  c = cloud->add_subcommand("normals", "Tangent planes and consistently oriented normals");
  auto n = std::make_shared<PipelineArgs>();
  input(c, n->input);
  c->add_option("-o,--out", n->output, "output cloud with normals (.ply, .pcd, .xyz, .pwn)")
      ->required();
  n->add(c);
  c->add_option("--json", n->json_path, "also write a summary as JSON");
  c->footer(
      "Examples:\n"
      "  chronoscan cloud normals scan.ply -o scan_normals.ply --k 30\n"
      "  chronoscan cloud normals scan.pcd -o n.ply --adaptive --k-max 80 --orient mst+viewpoints "
      "--viewpoint 0,0,1.5\n"
      "Per-point sensor positions (PLY vertex properties vx,vy,vz) seed and steer the "
      "orientation as viewpoint pseudo-nodes (eq. 2.3).");
  c->callback([n] { run_normals(*n); });

  c = cloud->add_subcommand("mesh", "Surface reconstruction: signed distance + marching cubes");
  auto m = std::make_shared<PipelineArgs>();
  auto png = std::make_shared<std::string>();
  input(c, m->input);
  c->add_option("-o,--out", m->output, "output mesh (PLY)")->required();
  m->add(c);
  c->add_option("--voxel", m->o.marching_cubes.voxel, "marching-cubes cell size (0 = rho)");
  c->add_option("--rho", m->o.sdf.rho, "sampling density rho (0 = estimate, sec. 2.5)");
  c->add_option("--delta", m->o.sdf.delta, "noise delta (0 = estimate, sec. 2.5)");
  c->add_flag_callback(
      "--no-cutoff", [m] { m->o.sdf.cutoff = false; },
      "keep the signed distance defined beyond rho + delta (shows Fig. 2.11's honeycomb)");
  c->add_flag("--use-normals", m->o.use_input_normals,
              "use the input's (oriented) normals as they are");
  c->add_option("--png", *png, "also render a picture of the mesh (PNG)");
  c->add_option("--json", m->json_path, "also write a summary as JSON");
  c->footer(
      "Examples:\n"
      "  chronoscan cloud mesh bunny.ply -o bunny_mesh.ply --png bunny.png\n"
      "  chronoscan cloud mesh kitten.xyz -o kitten.ply --use-normals --voxel 0.5");
  c->callback([m, png] { run_mesh(*m, *png); });

  c = cloud->add_subcommand(
      "compare", "Chamfer and Hausdorff distances (and normal error) against a reference");
  auto k = std::make_shared<CompareArgs>();
  c->add_option("input", k->input, "mesh or cloud to score")->required();
  c->add_option("--reference", k->reference, "ground-truth mesh or cloud")->required();
  c->add_option("--json", k->json_path, "write the results as JSON");
  c->add_option("--samples", k->samples, "points sampled on each mesh surface");
  c->add_option("--seed", k->seed, "sampling seed");
  c->footer(
      "Example:\n  chronoscan cloud compare mesh.ply --reference bunny00.off --json cmp.json");
  c->callback([k] { run_compare(*k); });

  c = cloud->add_subcommand(
      "evaluate", "Reconstruction against ground truth: simulated 6-view scans of a known mesh");
  auto e = std::make_shared<std::tuple<std::string, cc::ReconstructionEvalOptions, std::string>>(
      cc::kDefaultTruthMesh, cc::ReconstructionEvalOptions{}, "");
  auto& eo = std::get<1>(*e);
  c->add_option("--mesh", std::get<0>(*e), "ground-truth mesh (OFF or PLY)");
  c->add_option("--noise", eo.noise, "noise levels, fractions of the bbox diagonal")
      ->delimiter(',');
  c->add_option("--k", eo.k, "plane-fit neighbours");
  c->add_flag("--adaptive", eo.adaptive,
              "adaptive neighbourhoods from --k to --k-max (sec. 2.3.2; the default)");
  c->add_flag_callback(
      "--fixed-k", [&eo] { eo.adaptive = false; },
      "plane fits to exactly --k neighbours, as Hoppe");
  c->add_option("--k-max", eo.k_max, "adaptive: largest neighbourhood");
  c->add_option("--patience", eo.patience,
                "adaptive: stop after the surface variation rose this many steps running");
  c->add_option("--min-sight-cos", eo.min_sight_cos,
                "neighbourhoods: leave out neighbours seen from a direction with a cosine "
                "below this (-1 = positions only, as the thesis)");
  c->add_option("--seed", eo.seed, "noise seed");
  c->add_option("--samples", eo.samples, "surface samples for the distances");
  c->add_option("--threads", eo.threads, "threads (0 = all cores)");
  c->add_option("--json", std::get<2>(*e), "write the results as JSON");
  c->footer(
      "Example (after data/fetch.sh):\n"
      "  chronoscan cloud evaluate --mesh data/cache/real/bunny00.off --json bunny_eval.json");
  c->callback([e] { run_evaluate(std::get<0>(*e), std::get<1>(*e), std::get<2>(*e)); });
}

}  // namespace chronoscan::cli
