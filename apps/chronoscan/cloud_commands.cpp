// `chronoscan cloud ...`: point clouds and surface reconstruction (thesis ch. 2).
#include "cloud_commands.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/kdtree.hpp"
#include "chronoscan/cloud/reconstruction.hpp"
#include "chronoscan/cloud/surface_metrics.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "cli_util.hpp"
#include "cloud_evaluation.hpp"
#include "mesh_render.hpp"

namespace chronoscan::cli {

namespace cc = chronoscan::cloud;
using nlohmann::json;

namespace {

void note(const std::string& s) { std::fprintf(stderr, "chronoscan: %s\n", s.c_str()); }

cc::PointCloud load_cloud(const std::string& path) {
  try {
    cc::ReadStats stats;
    auto c = cc::read_point_cloud(path, &stats);
    if (auto m = c.validate(); !m.empty()) throw Error(path + ": " + m);
    return c;
  } catch (const cc::CloudIoError& e) {
    throw Error(e.what());
  }
}

// The file's mesh, if it is a mesh file with triangles (read once, for callers that take
// either a mesh or a cloud).
std::optional<cc::TriangleMesh> read_mesh_if_any(const std::string& path) {
  try {
    auto mesh = cc::read_mesh(path);
    if (mesh.triangle_count() > 0) return mesh;
  } catch (const cc::CloudIoError&) {
    // a point-only format, or no face element
  }
  return std::nullopt;
}

cc::Vec3 parse_vec3(const std::string& text, const char* what) {
  const auto v = parse_number_list(text, what);
  if (v.size() != 3) throw Error(fmt::format("{} needs X,Y,Z, got '{}'", what, text));
  return cc::Vec3(v[0], v[1], v[2]);
}

cc::OrientMode parse_orient(const std::string& s) {
  if (s == "none") return cc::OrientMode::kNone;
  if (s == "viewpoint") return cc::OrientMode::kViewpoint;
  if (s == "mst") return cc::OrientMode::kMst;
  if (s == "mst+viewpoints") return cc::OrientMode::kMstViewpoints;
  throw Error("--orient must be none, viewpoint, mst or mst+viewpoints, not '" + s + "'");
}

// Options shared by normals and mesh.
struct NormalArgs {
  std::size_t k = 30;
  bool adaptive = false;
  std::size_t k_max = 60;
  double max_variation = 0.05;
  std::size_t patience = cc::NormalOptions{}.patience;
  double min_sight_cos = cc::NormalOptions{}.min_sight_cos;
  bool drop_outliers = false;
  std::string orient = "auto";
  std::size_t orient_k = 12;
  std::vector<std::string> viewpoints;
  unsigned threads = 0;

  void add(CLI::App* c) {
    c->add_option("--k", k, "neighbourhood size for the plane fit, points (sec. 2.3.1)");
    c->add_flag("--adaptive", adaptive, "grow k while the surface variation is poor (sec. 2.3.2)");
    c->add_option("--k-max", k_max, "adaptive: largest neighbourhood, points");
    c->add_option("--max-variation", max_variation, "adaptive: target surface variation (eq. 2.1)");
    c->add_option("--patience", patience,
                  "adaptive: stop after the variation rose this many steps running (1 = the "
                  "thesis' rule)");
    c->add_option("--min-sight-cos", min_sight_cos,
                  "with viewpoints: fit each plane only to neighbours seen from directions "
                  "with at least this cosine to its own (-1 = positions only)");
    c->add_flag("--drop-outliers", drop_outliers,
                "drop points needing more than --k-max or far from their centroid (sec. 2.5.1)");
    c->add_option("--orient", orient,
                  "none, viewpoint, mst or mst+viewpoints (default: mst+viewpoints when the "
                  "cloud or --viewpoint gives viewpoints, else mst)");
    c->add_option("--orient-k", orient_k, "Riemannian graph neighbours for the MST (sec. 2.3.3)");
    c->add_option("--viewpoint", viewpoints,
                  "sensor position X,Y,Z for every point (repeatable: the nearest is used); "
                  "overrides per-point vx,vy,vz");
    c->add_option("--threads", threads, "threads (0 = all cores)");
  }

  // Fills options and the cloud's viewpoints from the arguments.
  void apply(cc::PointCloud* cloud, cc::ReconstructionOptions* o) const {
    o->normals.k = k;
    o->normals.adaptive = adaptive;
    o->normals.k_max = std::max(k_max, k);
    o->normals.max_variation = max_variation;
    o->normals.patience = patience;
    o->normals.min_sight_cos = min_sight_cos;
    o->normals.drop_outliers = drop_outliers;
    o->normals.threads = threads;
    o->orientation.k = orient_k;
    o->orientation.threads = threads;
    if (!viewpoints.empty()) {
      std::vector<cc::Vec3> vs;
      for (const auto& v : viewpoints) vs.push_back(parse_vec3(v, "--viewpoint"));
      cloud->viewpoints.assign(cloud->size(), vs[0]);
      for (std::size_t i = 0; i < cloud->size() && vs.size() > 1; ++i) {
        double best = (cloud->points[i] - vs[0]).squaredNorm();
        for (const auto& v : vs) {
          const double d = (cloud->points[i] - v).squaredNorm();
          if (d < best) {
            best = d;
            cloud->viewpoints[i] = v;
          }
        }
      }
    }
    if (orient == "auto") {
      o->orientation.mode =
          cloud->has_viewpoints() ? cc::OrientMode::kMstViewpoints : cc::OrientMode::kMst;
    } else {
      o->orientation.mode = parse_orient(orient);
    }
    if ((o->orientation.mode == cc::OrientMode::kViewpoint ||
         o->orientation.mode == cc::OrientMode::kMstViewpoints) &&
        !cloud->has_viewpoints()) {
      throw Error("--orient " + orient +
                  " needs viewpoints: per-point vx,vy,vz in the input or --viewpoint X,Y,Z");
    }
  }
};

// ---- info ---------------------------------------------------------------------------

struct InfoArgs {
  std::string input;
  bool json_out = false;
};

void run_info(const InfoArgs& a) {
  const auto cloud = load_cloud(a.input);
  json j;
  j["file"] = a.input;
  j["points"] = cloud.size();
  j["normals"] = cloud.has_normals();
  j["colors"] = cloud.has_colors();
  j["viewpoints"] = cloud.has_viewpoints();
  j["times"] = cloud.has_times();
  json extra = json::array();
  for (const auto& e : cloud.extra) extra.push_back({{"name", e.name}, {"type", e.type}});
  j["extra_properties"] = extra;
  const auto box = cc::bounding_box(cloud.points);
  if (!box.empty()) {
    j["bbox_min"] = {box.min.x(), box.min.y(), box.min.z()};
    j["bbox_max"] = {box.max.x(), box.max.y(), box.max.z()};
    j["diagonal"] = box.diagonal();
  }
  if (cloud.size() >= 2) {
    const cc::KdTree tree(cloud.points);
    const auto g = tree.knn_graph(1);
    std::vector<double> d;
    d.reserve(g.size());
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g.count[i]) d.push_back(std::sqrt(g.distances(i)[0]));
    std::sort(d.begin(), d.end());
    if (!d.empty()) {
      j["spacing_median"] = d[d.size() / 2];
      j["spacing_p95"] = d[std::min(d.size() - 1, d.size() * 95 / 100)];
    }
  }
  if (const auto mesh = read_mesh_if_any(a.input)) {
    const auto t = cc::mesh_topology(*mesh);
    j["triangles"] = t.triangles;
    j["boundary_edges"] = t.boundary_edges;
    j["non_manifold_edges"] = t.non_manifold_edges;
    j["components"] = t.components;
    j["watertight"] = t.watertight();
  }
  if (a.json_out) {
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("{}: {} points", a.input, cloud.size());
  std::string attrs;
  if (cloud.has_normals()) attrs += " normals";
  if (cloud.has_colors()) attrs += " colours";
  if (cloud.has_viewpoints()) attrs += " viewpoints";
  if (cloud.has_times()) attrs += " times";
  for (const auto& e : cloud.extra) attrs += " " + e.name + "(" + e.type + ")";
  fmt::print("{}\n", attrs.empty() ? "" : ";" + attrs);
  if (!box.empty()) {
    fmt::print("  bbox [{:.6g} {:.6g} {:.6g}] .. [{:.6g} {:.6g} {:.6g}], diagonal {:.6g}\n",
               box.min.x(), box.min.y(), box.min.z(), box.max.x(), box.max.y(), box.max.z(),
               box.diagonal());
  }
  if (j.contains("spacing_median"))
    fmt::print("  nearest-neighbour spacing: median {:.6g}, 95 % {:.6g}\n",
               j["spacing_median"].get<double>(), j["spacing_p95"].get<double>());
  if (j.contains("triangles"))
    fmt::print("  mesh: {} triangles, {} boundary edges, {} non-manifold edges, {} components{}\n",
               j["triangles"].get<std::size_t>(), j["boundary_edges"].get<std::size_t>(),
               j["non_manifold_edges"].get<std::size_t>(), j["components"].get<std::size_t>(),
               j["watertight"].get<bool>() ? ", watertight" : "");
}

// ---- normals ------------------------------------------------------------------------

struct NormalsArgs {
  std::string input, output, json_path;
  NormalArgs n;
};

void run_normals(const NormalsArgs& a) {
  auto cloud = load_cloud(a.input);
  if (cloud.empty()) throw Error(a.input + ": no points");
  cc::ReconstructionOptions o;
  a.n.apply(&cloud, &o);
  if (auto m = o.normals.validate(); !m.empty()) throw Error(m);
  if (auto m = o.orientation.validate(); !m.empty()) throw Error(m);
  const auto t0 = std::chrono::steady_clock::now();
  note(fmt::format("{}: tangent planes of {} points (k = {}{})", a.input, cloud.size(), a.n.k,
                   a.n.adaptive ? fmt::format(", adaptive to {}", o.normals.k_max) : ""));
  const cc::KdTree tree(cloud.points);
  auto planes = cc::estimate_tangent_planes(cloud.points, tree, o.normals, cloud.viewpoints);
  const auto t1 = std::chrono::steady_clock::now();
  cc::OrientSummary os;
  if (o.orientation.mode != cc::OrientMode::kNone) {
    note("orienting normals");
    os = cc::orient_normals(planes.centres, &planes.normals, cloud.viewpoints, o.orientation);
  }
  const auto t2 = std::chrono::steady_clock::now();
  cloud.normals = planes.normals;
  cc::PointCloud out = planes.dropped > 0 ? cloud.select(cc::keep_mask(planes)) : cloud;
  try {
    cc::write_point_cloud(a.output, out);
  } catch (const cc::CloudIoError& e) {
    throw Error(e.what());
  }
  const double s1 = std::chrono::duration<double>(t1 - t0).count();
  const double s2 = std::chrono::duration<double>(t2 - t1).count();
  fmt::print(
      "{} -> {}: {} points with normals ({} dropped); planes {:.3f} s, orientation {:.3f} s "
      "({} flipped, {} components)\n",
      a.input, a.output, out.size(), planes.dropped, s1, s2, os.flipped, os.components);
  if (!a.json_path.empty()) {
    json j = {{"input", a.input},          {"output", a.output},
              {"points", out.size()},      {"dropped", planes.dropped},
              {"seconds_planes", s1},      {"seconds_orientation", s2},
              {"flipped", os.flipped},     {"components", os.components},
              {"tree_cost", os.tree_cost}, {"seeded_by_viewpoint", os.seeded_by_viewpoint}};
    common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  }
}

// ---- mesh ---------------------------------------------------------------------------

struct MeshArgs {
  std::string input, output, json_path, png;
  NormalArgs n;
  double voxel = 0, rho = 0, delta = 0;
  bool no_cutoff = false, use_normals = false;
};

void run_mesh(const MeshArgs& a) {
  auto cloud = load_cloud(a.input);
  if (cloud.empty()) throw Error(a.input + ": no points");
  cc::ReconstructionOptions o;
  a.n.apply(&cloud, &o);
  o.use_input_normals = a.use_normals;
  if (a.use_normals && !cloud.has_normals())
    throw Error(a.input + ": --use-normals, but no normals");
  o.sdf.rho = a.rho;
  o.sdf.delta = a.delta;
  o.sdf.cutoff = !a.no_cutoff;
  o.marching_cubes.voxel = a.voxel;
  o.marching_cubes.threads = a.n.threads;
  if (auto m = o.validate(); !m.empty()) throw Error(m);
  const auto r = cc::reconstruct_surface(
      cloud, o, [&](const std::string& s) { note(fmt::format("{}: {}", a.input, s)); });
  if (r.mesh.triangles.empty()) throw Error(a.input + ": no surface was extracted");
  try {
    cc::write_mesh_ply(a.output, r.mesh);
  } catch (const cc::CloudIoError& e) {
    throw Error(e.what());
  }
  const auto topo = cc::mesh_topology(r.mesh);
  fmt::print(
      "{} -> {}: {} vertices, {} triangles, {} components, {} boundary edges; "
      "rho {:.4g}, delta {:.4g}, voxel {:.4g}; {:.2f} s normals, {:.2f} s orientation, "
      "{:.2f} s meshing\n",
      a.input, a.output, topo.vertices, topo.triangles, topo.components, topo.boundary_edges,
      r.density_noise.rho, r.density_noise.delta, r.marching_cubes.voxel, r.seconds_normals,
      r.seconds_orientation, r.seconds_mesh);
  if (!a.png.empty()) {
    common::write_file_atomically(a.png, render_mesh_png(r.mesh));
    fmt::print("picture -> {}\n", a.png);
  }
  if (!a.json_path.empty()) {
    json j = {{"input", a.input},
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
              {"seconds_mesh", r.seconds_mesh}};
    common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  }
}

// ---- compare ------------------------------------------------------------------------

struct CompareArgs {
  std::string input, reference, json_path;
  std::size_t samples = 200000;
  std::uint64_t seed = 1;
};

// A mesh is sampled on its surface; a cloud is taken as it is.
void surface_points(const std::string& path, std::size_t samples, std::uint64_t seed,
                    std::vector<cc::Vec3>* pts, std::vector<cc::Vec3>* normals, bool* is_mesh) {
  const auto mesh = read_mesh_if_any(path);
  *is_mesh = mesh.has_value();
  if (mesh) {
    *pts = cc::sample_surface(*mesh, samples, seed, normals);
  } else {
    auto c = load_cloud(path);
    *pts = std::move(c.points);
    *normals = std::move(c.normals);
  }
  if (pts->empty()) throw Error(path + ": no points to compare");
}

void run_compare(const CompareArgs& a) {
  std::vector<cc::Vec3> pa, na, pb, nb;
  bool ma = false, mb = false;
  surface_points(a.input, a.samples, a.seed, &pa, &na, &ma);
  surface_points(a.reference, a.samples, a.seed + 1, &pb, &nb, &mb);
  const auto c = cc::compare_surfaces(pa, na, pb, nb);
  json j = {{"input", a.input},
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
            {"input_to_reference_p95", c.a_to_b_p95}};
  j["normal_error_median_deg"] =
      c.normal_error_median_deg ? json(*c.normal_error_median_deg) : json(nullptr);
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  fmt::print("{} vs {}: Chamfer mean {:.6g}, Hausdorff {:.6g}{}\n", a.input, a.reference,
             c.chamfer_mean, c.hausdorff,
             c.normal_error_median_deg
                 ? fmt::format(", median normal error {:.3f} deg", *c.normal_error_median_deg)
                 : "");
}

}  // namespace

void add_cloud_commands(CLI::App& app) {
  auto* cloud =
      app.add_subcommand("cloud", "Point clouds and surface reconstruction (thesis ch. 2)");
  cloud->require_subcommand(1);
  {
    auto a = std::make_shared<InfoArgs>();
    auto* c =
        cloud->add_subcommand("info", "Counts, attributes, extent and spacing of a cloud or mesh");
    c->add_option("input", a->input, "PLY, PCD, XYZ, PWN or OFF file")->required();
    c->add_flag("--json", a->json_out, "one JSON object");
    c->footer("Example:\n  chronoscan cloud info table_scene_lms400.pcd --json");
    c->callback([a] { run_info(*a); });
  }
  {
    auto a = std::make_shared<NormalsArgs>();
    auto* c = cloud->add_subcommand("normals", "Tangent planes and consistently oriented normals");
    c->add_option("input", a->input, "PLY, PCD, XYZ, PWN or OFF file")->required();
    c->add_option("-o,--out", a->output, "output cloud with normals (.ply, .pcd, .xyz, .pwn)")
        ->required();
    a->n.add(c);
    c->add_option("--json", a->json_path, "also write a summary as JSON");
    c->footer(
        "Examples:\n"
        "  chronoscan cloud normals scan.ply -o scan_normals.ply --k 30\n"
        "  chronoscan cloud normals scan.pcd -o n.ply --adaptive --k-max 80 --orient "
        "mst+viewpoints "
        "--viewpoint 0,0,1.5\n"
        "Per-point sensor positions (PLY vertex properties vx,vy,vz) seed and steer the "
        "orientation as viewpoint pseudo-nodes (eq. 2.3).");
    c->callback([a] { run_normals(*a); });
  }
  {
    auto a = std::make_shared<MeshArgs>();
    auto* c =
        cloud->add_subcommand("mesh", "Surface reconstruction: signed distance + marching cubes");
    c->add_option("input", a->input, "PLY, PCD, XYZ, PWN or OFF file")->required();
    c->add_option("-o,--out", a->output, "output mesh (PLY)")->required();
    a->n.add(c);
    c->add_option("--voxel", a->voxel, "marching-cubes cell size (0 = rho)");
    c->add_option("--rho", a->rho, "sampling density rho (0 = estimate, sec. 2.5)");
    c->add_option("--delta", a->delta, "noise delta (0 = estimate, sec. 2.5)");
    c->add_flag(
        "--no-cutoff", a->no_cutoff,
        "keep the signed distance defined beyond rho + delta (shows Fig. 2.11's honeycomb)");
    c->add_flag("--use-normals", a->use_normals, "use the input's (oriented) normals as they are");
    c->add_option("--png", a->png, "also render a picture of the mesh (PNG)");
    c->add_option("--json", a->json_path, "also write a summary as JSON");
    c->footer(
        "Examples:\n"
        "  chronoscan cloud mesh bunny.ply -o bunny_mesh.ply --png bunny.png\n"
        "  chronoscan cloud mesh kitten.xyz -o kitten.ply --use-normals --voxel 0.5");
    c->callback([a] { run_mesh(*a); });
  }
  {
    auto a = std::make_shared<CompareArgs>();
    auto* c = cloud->add_subcommand(
        "compare", "Chamfer and Hausdorff distances (and normal error) against a reference");
    c->add_option("input", a->input, "mesh or cloud to score")->required();
    c->add_option("--reference", a->reference, "ground-truth mesh or cloud")->required();
    c->add_option("--json", a->json_path, "write the results as JSON");
    c->add_option("--samples", a->samples, "points sampled on each mesh surface");
    c->add_option("--seed", a->seed, "sampling seed");
    c->footer(
        "Example:\n  chronoscan cloud compare mesh.ply --reference bunny00.off --json cmp.json");
    c->callback([a] { run_compare(*a); });
  }
  add_cloud_evaluate_command(*cloud);
}

}  // namespace chronoscan::cli
