#include "depth_commands.hpp"

#include <fmt/core.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/resource.hpp"
#include "chronoscan/common/text.hpp"
#include "chronoscan/depth/back_projection.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/depth/inputs.hpp"
#include "chronoscan/depth/metrics.hpp"
#include "chronoscan/depth/middlebury.hpp"
#include "chronoscan/depth/params.hpp"
#include "chronoscan/depth/synthetic.hpp"
#include "chronoscan/depth/tune.hpp"
#include "cli_params.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cd = chronoscan::depth;
using common::ends_with_ci;
using nlohmann::json;

namespace {

// Parameters of every method, flags generated from depth::param_table() and bound straight
// into DensifyParams; a --params file (written by depth tune) fills in what no flag gave.
struct MethodArgs {
  cd::DensifyParams p;
  std::string params_file, solver = cd::solver_name(p.mrf2.solver);
  ParamFlags flags;
  void add(CLI::App* c) {
    c->add_option("--params", params_file,
                  "parameters tuned by 'depth tune' (JSON); flags below override it");
    flags.bind(c, p, cd::param_table());
    c->add_option("--solver", solver,
                  "mrf: auto, cholesky, cg (Jacobi), mg (stencil multigrid CG) or mg-cg (the "
                  "older algebraic-product multigrid CG)")
        ->capture_default_str();
    c->add_option("--threads", p.threads, "threads (0 = all cores)")->capture_default_str();
  }
  // Applies the file by the one rule (depth::apply_params); returns the peers' (cv-*) table.
  common::ParamTable finish() {
    p.mrf2.solver = cd::parse_solver(solver);
    common::ParamTable peers;
    const auto table =
        params_file.empty() ? common::ParamTable{} : common::read_param_file(params_file);
    cd::apply_params(p, table, params_file, flags.is_given(), &peers);
    return peers;
  }
};

cd::Method method_of(const std::string& name) {
  const auto m = cd::parse_method(name);
  if (!m) {
    std::string all;
    for (auto x : cd::all_methods()) all += (all.empty() ? "" : ", ") + cd::method_name(x);
    throw Error("unknown method '" + name + "' (implemented: " + all + ")");
  }
  return *m;
}

json summary_json(const cd::MrfSummary& s) {
  return {{"solver", s.solver},
          {"converged", s.converged},
          {"unknowns", s.unknowns},
          {"nonzeros", s.nonzeros},
          {"memory_bytes", s.memory_bytes},
          {"linear_solves", s.linear_solves},
          {"cg_iterations", s.cg_iterations},
          {"multigrid_levels", s.multigrid_levels},
          {"relative_residual", s.residual},
          {"projective_change", s.projective_change},
          {"seconds_assemble", s.seconds_assemble},
          {"seconds_factor", s.seconds_factor},
          {"seconds_solve", s.seconds_solve},
          {"message", s.message}};
}

void write_range(const std::string& path, const cd::Image& range, double png_scale) {
  if (ends_with_ci(path, ".pfm"))
    cd::write_pfm(path, range);
  else if (ends_with_ci(path, ".png"))
    cd::write_range_png(path, range, png_scale);
  else
    throw Error(path + ": output must be .pfm or .png");
}

// ---- depth synth ----
struct SynthArgs {
  std::string scene = "three-planes", out;
  cd::SyntheticOptions o;
};

void run_synth(const SynthArgs& a) {
  if (a.scene != "three-planes" && a.scene != "dome")
    throw Error("--scene must be three-planes or dome, not '" + a.scene + "'");
  const auto s = a.scene == "dome" ? cd::dome(a.o) : cd::three_planes(a.o);
  common::StagedDirectory dir(a.out);
  cd::write_scene(s, dir);
  dir.commit();
  fmt::print("{}: {} {}x{}, {} measurements{}\n", a.out, a.scene, s.image.width, s.image.height,
             s.nodes.size(), s.has_camera ? ", pinhole camera" : ", affine");
}

// ---- depth densify ----
struct DensifyArgs {
  std::string image, sparse, method = "mrf2", output, cloud, intrinsics, json_path, peers;
  double sparse_scale = 0.001, png_scale = 0.001;
  MethodArgs m;
};

cd::MeasuredNodes load_sparse(const std::string& path, const cd::Image& image, double scale) {
  cd::SnapSummary s;
  auto nodes = cd::read_measurements(path, image, scale, &s);
  if (s.outside + s.invalid > 0)
    note(fmt::format("{}: {} measurements off the image and {} invalid were dropped", path,
                     s.outside, s.invalid));
  return nodes;
}

void run_densify(DensifyArgs& a) {
  if (!cd::is_peer(a.method)) method_of(a.method);  // an unknown name fails before any work
  auto peers = a.m.finish();
  const cd::Image image = cd::read_image(a.image);
  const auto nodes = load_sparse(a.sparse, image, a.sparse_scale);
  if (nodes.empty()) throw Error(a.sparse + ": no measurement falls on the image");
  std::optional<cd::PinholeCamera> camera;
  if (!a.intrinsics.empty()) camera = cd::read_intrinsics(a.intrinsics);
  if (!a.cloud.empty() && !camera) throw Error("--cloud needs --intrinsics");
  note(fmt::format("{}: {}x{}, {} measured pixels ({:.4f} per pixel); {}{}", a.image, image.width,
                   image.height, nodes.size(), static_cast<double>(nodes.size()) / image.pixels(),
                   a.method, camera ? " (projective)" : ""));
  cd::MethodRunner runner(a.m.p, std::move(peers),
                          cd::is_peer(a.method) ? cd::find_peer_executable(a.peers) : "");
  runner.set_inputs(image, nodes, camera ? &*camera : nullptr);
  const auto r = runner.run(a.method);
  if (r.solver && !r.solver->converged)
    throw Error("the solve did not converge: " + r.solver->message);
  write_range(a.output, r.range, a.png_scale);
  if (!a.cloud.empty())
    cloud::write_point_cloud(a.cloud, cd::range_to_cloud(r.range, image, *camera));
  json j = {{"method", a.method},
            {"seconds", r.seconds},
            {"memory_bytes", r.memory_bytes},
            {"params", r.params},
            {"measured_pixels", nodes.size()},
            {"width", image.width},
            {"height", image.height}};
  if (r.solver) j["solver"] = summary_json(*r.solver);
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, j.dump(2) + "\n");
  fmt::print("{}: {} in {:.3f} s{}\n", a.output, a.method, r.seconds,
             r.solver ? fmt::format(" ({}, {} unknowns, {:.1f} MB)", r.solver->solver,
                                    r.solver->unknowns, r.solver->memory_bytes / 1e6)
                      : "");
}

// ---- depth eval and depth tune: shared inputs ----
struct TruthArgs {
  std::string image, truth, intrinsics, gt = "range", methods = "all", peers, json_path;
  bool no_peers = false;
  std::uint64_t seed = 1;
  MethodArgs m;
  void add(CLI::App* c) {
    c->add_option("--image", image, "camera image (.png, .jpg or .pfm)")->required();
    c->add_option("--depth-gt", truth, "ground truth (.pfm; NaN, inf or <= 0 = unknown)")
        ->required();
    c->add_option("--gt", gt, "the truth holds range (default) or depth (needs --intrinsics)");
    c->add_option("--intrinsics", intrinsics, "camera: the MRFs use the projective model");
    c->add_option("--methods", methods,
                  "all (the thesis's eight, and the OpenCV peers when built), thesis, peers, "
                  "or a comma-separated list");
    c->add_option("--peers", peers,
                  "the peer executable (default: chronoscan-depth-peers "
                  "next to this one, if built)");
    c->add_flag("--no-peers", no_peers, "leave the OpenCV peers out of 'all'");
    c->add_option("--seed", seed, "sampling seed");
    c->add_option("--json", json_path, "write the results as JSON");
    m.add(c);
  }
};

struct TruthInputs {
  cd::Image image, truth;
  std::optional<cd::PinholeCamera> camera;
  std::vector<std::string> methods;
  std::string peer_exe;
};

TruthInputs load_truth_inputs(const TruthArgs& a) {
  TruthInputs in;
  in.image = cd::read_image(a.image);
  if (!a.intrinsics.empty()) in.camera = cd::read_intrinsics(a.intrinsics);
  if (a.gt != "range" && a.gt != "depth") throw Error("--gt must be range or depth");
  if (a.gt == "depth" && !in.camera)
    throw Error("--gt depth needs --intrinsics to turn depth into range");
  in.truth = cd::read_truth(a.truth, in.image, a.gt == "depth" ? &*in.camera : nullptr);
  if (!a.no_peers) in.peer_exe = cd::find_peer_executable(a.peers);
  std::vector<std::string> thesis;
  for (auto x : cd::all_methods()) thesis.push_back(cd::method_name(x));
  if (a.methods == "all" || a.methods == "thesis" || a.methods == "peers") {
    if (a.methods != "peers") in.methods = thesis;
    if (a.methods != "thesis") {
      if (in.peer_exe.empty()) {
        if (a.methods == "peers") throw Error("--methods peers: chronoscan-depth-peers not built");
        if (!a.no_peers) note("the OpenCV peers are not built (libopencv-contrib-dev): left out");
      } else {
        for (const auto& n : cd::peer_names()) in.methods.push_back(n);
      }
    }
  } else {
    for (const auto& n : split_list(a.methods, "--methods")) {
      if (!cd::is_peer(n)) method_of(n);
      in.methods.push_back(n);
    }
  }
  return in;
}

json run_json(const std::string& method, double density, const cd::MethodRun& r,
              const cd::RangeErrors& e, std::size_t nodes) {
  json row = {{"method", method},
              {"density", density},
              {"mse", e.mse},
              {"rmse", e.rmse},
              {"median_abs", e.median_abs},
              {"variance", e.variance},
              {"seconds", r.seconds},
              {"memory_bytes", r.memory_bytes},
              {"measured_pixels", nodes},
              {"scored_pixels", e.pixels},
              {"missing_pixels", e.missing},
              {"params", r.params}};
  if (r.solver) row["solver"] = summary_json(*r.solver);
  return row;
}

// ---- depth eval ----
struct EvalArgs : TruthArgs {
  std::string densities = "0.04,0.01,0.004", sparse;
  double sparse_scale = 0.001;
};

void run_eval(EvalArgs& a) {
  auto peers = a.m.finish();
  const auto densities = parse_number_list(a.densities, "--densities");
  for (double d : densities)
    if (!(d > 0 && d <= 1)) throw Error("--densities must be in (0, 1]");
  const TruthInputs in = load_truth_inputs(a);
  cd::MethodRunner runner(a.m.p, std::move(peers), in.peer_exe);
  json results = json::array();
  fmt::print("{:>8} {:>9} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8}\n", "density", "method", "rmse m",
             "mse m2", "median m", "var m2", "seconds", "MB");
  // Either samples of the truth at each density (sec. 5.8), or the given measurements.
  std::vector<std::pair<double, cd::MeasuredNodes>> sets;
  if (!a.sparse.empty()) {
    auto nodes = load_sparse(a.sparse, in.image, a.sparse_scale);
    if (nodes.empty()) throw Error(a.sparse + ": no measurement falls on the image");
    const double d = static_cast<double>(nodes.size()) / in.image.pixels();
    sets.emplace_back(d, std::move(nodes));
  } else {
    for (double d : densities) {
      auto nodes = cd::sample_measurements(in.truth, d, a.seed);
      if (nodes.empty()) throw Error(a.truth + ": no known ground-truth pixel to sample");
      sets.emplace_back(d, std::move(nodes));
    }
  }
  for (const auto& [d, nodes] : sets) {
    runner.set_inputs(in.image, nodes, in.camera ? &*in.camera : nullptr);
    for (const auto& m : in.methods) {
      note(fmt::format("density {} ({} nodes): {}", d, nodes.size(), m));
      const auto r = runner.run(m);
      const auto e = cd::range_errors(r.range, in.truth);
      results.push_back(run_json(m, d, r, e, nodes.size()));
      fmt::print("{:>8} {:>9} {:>10.4f} {:>10.5f} {:>10.4f} {:>10.5f} {:>8.3f} {:>8.1f}\n", d, m,
                 e.rmse, e.mse, e.median_abs, e.variance, r.seconds, r.memory_bytes / 1e6);
      std::fflush(stdout);
    }
  }
  if (!a.json_path.empty())
    common::write_file_atomically(a.json_path, json{{"image", a.image},
                                                    {"truth", a.truth},
                                                    {"seed", a.seed},
                                                    {"params_file", a.m.params_file},
                                                    {"peak_rss_bytes", common::peak_rss_bytes()},
                                                    {"results", results}}
                                                       .dump(2) +
                                                   "\n");
}

// ---- depth tune ----
struct TuneArgs : TruthArgs {
  double density = 0.01;
  std::string params_out;
  std::vector<std::string> grid_specs;  // "mrf2.lambda_2nd=5,15,45"
};

std::string describe(const std::map<std::string, double>& params) {
  std::string desc;
  for (const auto& [n, v] : params) desc += fmt::format("{}{}={}", desc.empty() ? "" : " ", n, v);
  return desc;
}

void run_tune(TuneArgs& a) {
  auto peers = a.m.finish();
  if (!(a.density > 0 && a.density <= 1)) throw Error("--density must be in (0, 1]");
  if (a.params_out.empty() && a.json_path.empty()) throw Error("give --params-out or --json");
  auto grids = cd::default_tune_grids();
  for (const auto& spec : a.grid_specs) cd::set_grid_axis(grids, spec);
  const TruthInputs in = load_truth_inputs(a);
  cd::MethodRunner runner(a.m.p, std::move(peers), in.peer_exe);
  const auto nodes = cd::sample_measurements(in.truth, a.density, a.seed);
  if (nodes.empty()) throw Error(a.truth + ": no known ground-truth pixel to sample");
  runner.set_inputs(in.image, nodes, in.camera ? &*in.camera : nullptr);
  note(fmt::format("{}: {}x{}, density {} ({} nodes), seed {}", a.image, in.image.width,
                   in.image.height, a.density, nodes.size(), a.seed));
  StderrLog log;
  common::ParamTable best_table;
  json methods_json = json::array();
  fmt::print("{:>9} {:>10} {:>10} {:>6}  {}\n", "method", "best mse", "rmse m", "runs",
             "parameters");
  for (const auto& m : in.methods) {
    const auto it = grids.find(m);
    const auto t =
        cd::tune_method(runner, m, it == grids.end() ? cd::TuneGrid{} : it->second, in.truth, &log);
    json runs = json::array();
    for (const auto& r : t.runs)
      runs.push_back(r.error.empty() ? json{{"params", r.params},
                                            {"mse", r.mse},
                                            {"rmse", r.rmse},
                                            {"seconds", r.seconds},
                                            {"converged", r.converged}}
                                     : json{{"params", r.params}, {"error", r.error}});
    if (!t.best_params.empty()) best_table[m] = t.best_params;
    const std::string desc = describe(t.best_params);
    fmt::print("{:>9} {:>10.5f} {:>10.4f} {:>6}  {}\n", m, t.best_mse, std::sqrt(t.best_mse),
               t.runs.size(), desc.empty() ? "-" : desc);
    std::fflush(stdout);
    methods_json.push_back(
        {{"method", m}, {"best_mse", t.best_mse}, {"best_params", t.best_params}, {"runs", runs}});
  }
  const json params = json::parse(common::param_file_json(best_table));
  json doc = {{"image", a.image},   {"truth", a.truth}, {"density", a.density},   {"seed", a.seed},
              {"objective", "mse"}, {"params", params}, {"methods", methods_json}};
  if (!a.params_out.empty())
    common::write_file_atomically(
        a.params_out,
        json{{"tuned_on", a.image}, {"density", a.density}, {"seed", a.seed}, {"params", params}}
                .dump(2) +
            "\n");
  if (!a.json_path.empty()) common::write_file_atomically(a.json_path, doc.dump(2) + "\n");
}

// ---- depth middlebury ----
void run_middlebury(const cd::MiddleburyOptions& o) {
  const cd::MiddleburyScene m = cd::load_middlebury(o);
  const auto& cam = m.camera;
  common::StagedDirectory dir(m.options.out);
  cd::write_png(dir.path("image.png"), m.image);
  cd::write_pfm(dir.path("depth.pfm"), m.depth);
  cd::write_pfm(dir.path("range.pfm"), m.range);
  common::write_file_atomically(dir.path("intrinsics.txt"),
                                fmt::format("{} {} {} {}\n", cam.fx, cam.fy, cam.cx, cam.cy));
  dir.commit();
  fmt::print("{}: {}x{}, {} pixels with ground truth ({:.1f} %)\n", m.options.out, m.range.width,
             m.range.height, m.known, 100.0 * m.known / m.range.pixels());
}

}  // namespace

void add_depth_commands(CLI::App& app) {
  auto* depth = app.add_subcommand(
      "depth", "Dense range from sparse laser and a camera image (thesis ch. 5)");
  depth->require_subcommand(1);
  depth->footer(
      "Examples:\n"
      "  chronoscan depth synth --scene three-planes --out tp\n"
      "  chronoscan depth densify --image tp/image.png --sparse tp/sparse.csv --method mrf2 "
      "-o dense.pfm\n"
      "  chronoscan depth eval --image tp/image.png --depth-gt tp/truth.pfm --json eval.json");

  auto sa = std::make_shared<SynthArgs>();
  auto* s = depth->add_subcommand("synth", "Write the thesis's synthetic scenes (Fig. 5.4)");
  s->add_option("--scene", sa->scene, "three-planes or dome");
  s->add_option("--out", sa->out, "output directory")->required();
  s->add_option("--width", sa->o.width, "pixels");
  s->add_option("--height", sa->o.height, "pixels");
  s->add_option("--stripe-spacing", sa->o.stripe_spacing, "rows between laser stripes");
  s->add_option("--stripe-step", sa->o.stripe_step, "columns between measurements on a stripe");
  s->add_flag("--projective", sa->o.projective, "render through a pinhole camera");
  s->callback([sa] { run_synth(*sa); });

  auto ma = std::make_shared<cd::MiddleburyOptions>();
  auto* mb = depth->add_subcommand(
      "middlebury", "Middlebury disparity (.npy/.npz) to range ground truth and intrinsics");
  mb->add_option("--disparity", ma->disparity,
                 "disparity, pixels (.npy or .npz; inf/NaN = unknown)")
      ->required();
  mb->add_option("--image", ma->image, "the left image")->required();
  mb->add_option("--out", ma->out, "output directory: image.png range.pfm depth.pfm intrinsics.txt")
      ->required();
  mb->add_option("--f", ma->f, "focal length, pixels");
  mb->add_option("--baseline", ma->baseline, "baseline, metres");
  mb->add_option("--doffs", ma->doffs, "disparity offset, pixels");
  mb->add_option("--cx", ma->cx, "principal point x, pixels (nan = the image centre)");
  mb->add_option("--cy", ma->cy, "principal point y, pixels (nan = the image centre)");
  mb->add_option("--disp-scale", ma->disp_scale, "PNG disparity: pixels per stored unit");
  mb->add_option("--downsample", ma->downsample,
                 "average N x N blocks (disparity only where a block agrees to 1 px)");
  mb->footer(
      "Examples (after data/fetch.sh; the defaults are Motorcycle's, quarter size):\n"
      "  chronoscan depth middlebury --disparity data/cache/real/motorcycle_disp.npz "
      "--image data/cache/real/motorcycle_left.png --out moto\n"
      "  # the training image of depth tune (fetch.sh --training), Middlebury 2006 Aloe:\n"
      "  chronoscan depth middlebury --disparity data/cache/real/aloe_disp.png "
      "--image data/cache/real/aloe_left.jpg --f 3740 --baseline 0.16 --doffs 270 "
      "--cx nan --cy nan --downsample 2 --out aloe");
  mb->callback([ma] { run_middlebury(*ma); });

  auto da = std::make_shared<DensifyArgs>();
  auto* d = depth->add_subcommand("densify", "A dense range image from an image and sparse ranges");
  d->add_option("--image", da->image, "camera image (.png, .jpg, grey or colour; or .pfm)")
      ->required();
  d->add_option("--sparse", da->sparse,
                "measurements: u,v,range[,confidence] (.csv) or a sparse range image (.pfm, "
                "16-bit .png with --sparse-scale)")
      ->required();
  d->add_option("--sparse-scale", da->sparse_scale, "metres per unit of a 16-bit range PNG");
  d->add_option("--method", da->method,
                "bilinear, nr, nrc, mli, lic, plic, mrf1, mrf2, or an OpenCV peer: cv-guided, "
                "cv-jbf, cv-fgs, cv-fbs");
  d->add_option("--peers", da->peers,
                "the peer executable (default: chronoscan-depth-peers "
                "next to this one)");
  d->add_option("-o,--output", da->output, "dense range: .pfm, or 16-bit .png (--png-scale)")
      ->required();
  d->add_option("--png-scale", da->png_scale, "metres per unit of the output PNG");
  d->add_option("--intrinsics", da->intrinsics,
                "camera \"fx fy cx cy\" (or Middlebury calib.txt): the projective model");
  d->add_option("--cloud", da->cloud,
                "also write a coloured point cloud (.ply), needs --intrinsics");
  d->add_option("--json", da->json_path, "write the run's summary as JSON");
  da->m.add(d);
  d->footer(
      "Example:\n  chronoscan depth densify --image img.png --sparse laser.csv --method mrf2 "
      "--intrinsics K.txt -o dense.pfm --cloud dense.ply");
  d->callback([da] { run_densify(*da); });

  auto ea = std::make_shared<EvalArgs>();
  auto* e = depth->add_subcommand(
      "eval", "Sec. 5.8's protocol: sample the truth, run every method, score them");
  ea->add(e);
  e->add_option("--densities", ea->densities, "measurements per pixel, comma-separated");
  e->add_option("--sparse", ea->sparse,
                "score these measurements (.csv, .pfm, 16-bit .png) instead of sampling the "
                "truth; the density column is then their measured fraction");
  e->add_option("--sparse-scale", ea->sparse_scale, "metres per unit of a 16-bit range PNG");
  e->footer(
      "Tables 5.1-5.3 on Motorcycle with the parameters tuned on Aloe (after data/fetch.sh and "
      "depth middlebury):\n"
      "  chronoscan depth eval --image moto/image.png --depth-gt moto/range.pfm "
      "--densities 0.04,0.01,0.004 --params data/depth/tuned_aloe.json --json eval.json");
  e->callback([ea] { run_eval(*ea); });

  auto ta = std::make_shared<TuneArgs>();
  auto* t = depth->add_subcommand(
      "tune", "Sec. 5.8's training: grid search of each method's parameters on one image");
  ta->add(t);
  t->add_option("--density", ta->density, "measurements per pixel");
  t->add_option("--params-out", ta->params_out, "write the winners as a parameter file");
  t->add_option("--grid", ta->grid_specs,
                "replace or add a grid axis: method.param=v1,v2,... (repeatable)");
  t->footer(
      "Example (the training image is Middlebury 2006 Aloe: data/fetch.sh --training):\n"
      "  chronoscan depth middlebury --disparity data/cache/real/aloe_disp.png --image "
      "data/cache/real/aloe_left.jpg --f 3740 --baseline 0.16 --doffs 270 --cx nan --cy nan "
      "--downsample 2 --out aloe\n"
      "  chronoscan depth tune --image aloe/image.png --depth-gt aloe/range.pfm --density 0.01 "
      "--params-out tuned.json --json tune.json");
  t->callback([ta] { run_tune(*ta); });
}

}  // namespace chronoscan::cli
