#include "depth_commands.hpp"

#include <fmt/core.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/depth/back_projection.hpp"
#include "chronoscan/depth/densify.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/depth/metrics.hpp"
#include "chronoscan/depth/npy.hpp"
#include "chronoscan/depth/synthetic.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cd = chronoscan::depth;
using nlohmann::json;

namespace {

void note(const std::string& s) { std::fprintf(stderr, "chronoscan: %s\n", s.c_str()); }

bool ends_with(const std::string& s, const std::string& e) {
  if (s.size() < e.size()) return false;
  std::string t = s.substr(s.size() - e.size());
  for (auto& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return t == e;
}

// Parameters of every method, as options shared by densify and eval.
struct MethodArgs {
  cd::DensifyParams p;
  std::string solver = "auto";
  void add(CLI::App* c) {
    c->add_option("--lambda-data", p.mrf2.lambda_data, "mrf2: data weight l_dat (eq. 5.8)");
    c->add_option("--lambda-1st", p.mrf2.lambda_1st, "mrf2: first-order weight (eq. 5.9)");
    c->add_option("--lambda-2nd", p.mrf2.lambda_2nd, "mrf2: second-order weight (eq. 5.13)");
    c->add_option("--sigma-c", p.mrf2.sigma_c, "mrf1/mrf2: colour scale (eq. 5.10), 0-255 units");
    c->add_option("--mrf1-lambda-data", p.mrf1.lambda_data, "mrf1: data weight");
    c->add_option("--mrf1-lambda-1st", p.mrf1.lambda_1st, "mrf1: first-order weight");
    c->add_option("--eta", p.mrf2.eta,
                  "laser sensor model (eq. 5.44): down-weighting at image edges, 0 = off");
    c->add_option("--sigma-l", p.mrf2.sigma_l, "laser sensor model: radius, pixels");
    c->add_option("--nrc-sigma-d", p.nrc.sigma_d, "nrc: distance scale, node spacings (eq. 5.2)");
    c->add_option("--nrc-sigma-c", p.nrc.sigma_c, "nrc: colour scale, colour std devs (eq. 5.2)");
    c->add_option("--anchor", p.mrf2.anchor_weight,
                  "mrf: pull towards the nearest measurement, fraction of lambda_data");
    c->add_option("--solver", solver,
                  "mrf: auto, cholesky, cg or mg-cg (multigrid-preconditioned)");
    c->add_option("--cg-tolerance", p.mrf2.cg_tolerance, "mrf: relative residual to stop CG at");
    c->add_option("--threads", p.threads, "threads (0 = all cores)");
  }
  cd::DensifyParams finish() const {
    cd::DensifyParams q = p;
    q.mrf1.sigma_c = p.mrf2.sigma_c;
    q.mrf1.eta = p.mrf2.eta;
    q.mrf1.sigma_l = p.mrf2.sigma_l;
    cd::MrfSolver s;
    if (solver == "auto")
      s = cd::MrfSolver::kAuto;
    else if (solver == "cholesky")
      s = cd::MrfSolver::kCholesky;
    else if (solver == "cg")
      s = cd::MrfSolver::kCg;
    else if (solver == "mg-cg")
      s = cd::MrfSolver::kMgCg;
    else
      throw Error("--solver must be auto, cholesky, cg or mg-cg, not '" + solver + "'");
    q.mrf1.solver = q.mrf2.solver = s;
    q.mrf1.cg_tolerance = p.mrf2.cg_tolerance;
    q.mrf1.anchor_weight = p.mrf2.anchor_weight;
    for (const auto* o : {&q.mrf1, &q.mrf2})
      if (auto m = o->validate(); !m.empty()) throw Error(m);
    return q;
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
  if (ends_with(path, ".pfm"))
    cd::write_pfm(path, range);
  else if (ends_with(path, ".png"))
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
  cd::write_png(dir.path("image.png"), s.image);
  cd::write_pfm(dir.path("truth.pfm"), s.truth);
  std::string csv = "u,v,range\n";
  for (std::size_t k = 0; k < s.nodes.size(); ++k)
    csv += fmt::format("{},{},{:.9g}\n", s.nodes.pixel[k] % s.nodes.width,
                       s.nodes.pixel[k] / s.nodes.width, s.nodes.range[k]);
  common::write_file_atomically(dir.path("sparse.csv"), csv);
  if (s.has_camera)
    common::write_file_atomically(
        dir.path("intrinsics.txt"),
        fmt::format("{} {} {} {}\n", s.camera.fx, s.camera.fy, s.camera.cx, s.camera.cy));
  dir.commit();
  fmt::print("{}: {} {}x{}, {} measurements{}\n", a.out, a.scene, s.image.width, s.image.height,
             s.nodes.size(), s.has_camera ? ", pinhole camera" : ", affine");
}

// ---- depth densify ----
struct DensifyArgs {
  std::string image, sparse, method = "mrf2", output, cloud, intrinsics, json_path;
  double sparse_scale = 0.001, png_scale = 0.001;
  MethodArgs m;
};

cd::MeasuredNodes load_sparse(const std::string& path, const cd::Image& image, double scale) {
  if (ends_with(path, ".csv") || ends_with(path, ".txt")) {
    cd::SnapSummary s;
    auto nodes = cd::snap_to_pixels(cd::read_range_csv(path), image.width, image.height, &s);
    if (s.outside + s.invalid > 0)
      note(fmt::format("{}: {} measurements off the image and {} invalid were dropped", path,
                       s.outside, s.invalid));
    return nodes;
  }
  cd::Image r;
  if (ends_with(path, ".pfm"))
    r = cd::read_pfm(path);
  else if (ends_with(path, ".png"))
    r = cd::read_range_png(path, scale);
  else
    throw Error(path + ": sparse input must be .csv, .pfm or a 16-bit .png");
  if (r.channels != 1) throw Error(path + ": a sparse range image must have one channel");
  if (r.width != image.width || r.height != image.height)
    throw Error(fmt::format("{} is {}x{} but the image is {}x{}", path, r.width, r.height,
                            image.width, image.height));
  return cd::measured_from_range_image(r);
}

void run_densify(const DensifyArgs& a) {
  const auto method = method_of(a.method);
  const auto params = a.m.finish();
  const cd::Image image = cd::read_image(a.image);
  const auto nodes = load_sparse(a.sparse, image, a.sparse_scale);
  if (nodes.empty()) throw Error(a.sparse + ": no measurement falls on the image");
  std::optional<cd::PinholeCamera> camera;
  if (!a.intrinsics.empty()) camera = cd::read_intrinsics(a.intrinsics);
  if (!a.cloud.empty() && !camera) throw Error("--cloud needs --intrinsics");
  note(fmt::format("{}: {}x{}, {} measured pixels ({:.4f} per pixel); {}{}", a.image, image.width,
                   image.height, nodes.size(), static_cast<double>(nodes.size()) / image.pixels(),
                   a.method, camera ? " (projective)" : ""));
  const auto r = cd::densify(method, image, nodes, params, camera ? &*camera : nullptr);
  if (r.solver && !r.solver->converged)
    throw Error("the solve did not converge: " + r.solver->message);
  write_range(a.output, r.range, a.png_scale);
  if (!a.cloud.empty())
    cloud::write_point_cloud(a.cloud, cd::range_to_cloud(r.range, image, *camera));
  json j = {{"method", a.method},
            {"seconds", r.seconds},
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

// ---- depth eval ----
struct EvalArgs {
  std::string image, truth, densities = "0.04,0.01,0.004", methods = "all", json_path, intrinsics,
                            gt = "range";
  std::uint64_t seed = 1;
  MethodArgs m;
};

void run_eval(const EvalArgs& a) {
  const auto params = a.m.finish();
  std::vector<cd::Method> methods;
  if (a.methods == "all")
    methods = cd::all_methods();
  else
    for (const auto& n : split_list(a.methods, "--methods")) methods.push_back(method_of(n));
  const auto densities = parse_number_list(a.densities, "--densities");
  for (double d : densities)
    if (!(d > 0 && d <= 1)) throw Error("--densities must be in (0, 1]");
  const cd::Image image = cd::read_image(a.image);
  cd::Image truth = cd::read_image(a.truth);
  if (truth.channels != 1) throw Error(a.truth + ": ground truth must have one channel");
  if (truth.width != image.width || truth.height != image.height)
    throw Error(fmt::format("{} is {}x{} but the image is {}x{}", a.truth, truth.width,
                            truth.height, image.width, image.height));
  std::optional<cd::PinholeCamera> camera;
  if (!a.intrinsics.empty()) camera = cd::read_intrinsics(a.intrinsics);
  if (a.gt == "depth") {
    if (!camera) throw Error("--gt depth needs --intrinsics to turn depth into range");
    for (int y = 0; y < truth.height; ++y)
      for (int x = 0; x < truth.width; ++x)
        if (cd::known_range(truth.at(x, y)))
          truth.at(x, y) = static_cast<float>(camera->range_from_depth(x, y, truth.at(x, y)));
  } else if (a.gt != "range") {
    throw Error("--gt must be range or depth");
  }
  json results = json::array();
  fmt::print("{:>8} {:>6} {:>10} {:>10} {:>10} {:>10} {:>8}\n", "density", "method", "rmse m",
             "mse m2", "median m", "var m2", "seconds");
  for (double d : densities) {
    const auto nodes = cd::sample_measurements(truth, d, a.seed);
    if (nodes.empty()) throw Error(a.truth + ": no known ground-truth pixel to sample");
    for (auto m : methods) {
      note(fmt::format("density {} ({} nodes): {}", d, nodes.size(), cd::method_name(m)));
      const auto r = cd::densify(m, image, nodes, params, camera ? &*camera : nullptr);
      const auto e = cd::range_errors(r.range, truth);
      json row = {{"method", cd::method_name(m)},
                  {"density", d},
                  {"mse", e.mse},
                  {"rmse", e.rmse},
                  {"median_abs", e.median_abs},
                  {"variance", e.variance},
                  {"seconds", r.seconds},
                  {"measured_pixels", nodes.size()},
                  {"scored_pixels", e.pixels}};
      row["missing_pixels"] = e.missing;
      if (r.solver) row["solver"] = summary_json(*r.solver);
      results.push_back(row);
      fmt::print("{:>8} {:>6} {:>10.4f} {:>10.5f} {:>10.4f} {:>10.5f} {:>8.3f}\n", d,
                 cd::method_name(m), e.rmse, e.mse, e.median_abs, e.variance, r.seconds);
    }
  }
  if (!a.json_path.empty())
    common::write_file_atomically(
        a.json_path,
        json{{"image", a.image}, {"truth", a.truth}, {"seed", a.seed}, {"results", results}}.dump(
            2) +
            "\n");
}

// ---- depth middlebury ----
// Middlebury 2014 disparity (pixels, +inf or NaN = unknown) to range: Z = f B / (d + doffs),
// range = Z |K^-1 (u, v, 1)|. Defaults: Motorcycle at the quarter size skimage ships.
struct MiddleburyArgs {
  std::string disparity, image, out;
  double f = 994.978, baseline = 0.193001, doffs = 31.086, cx = 311.193, cy = 254.877;
};

void run_middlebury(const MiddleburyArgs& a) {
  const cd::Image disp = cd::npy_to_image(cd::read_npy(a.disparity), a.disparity);
  const cd::Image image = cd::read_image(a.image);
  if (image.width != disp.width || image.height != disp.height)
    throw Error(fmt::format("{} is {}x{} but {} is {}x{}", a.disparity, disp.width, disp.height,
                            a.image, image.width, image.height));
  const cd::PinholeCamera cam{a.f, a.f, a.cx, a.cy};
  if (auto m = cam.validate(); !m.empty()) throw Error(m);
  cd::Image depth = cd::unknown_range(disp.width, disp.height), range = depth;
  std::size_t known = 0;
  for (int y = 0; y < disp.height; ++y)
    for (int x = 0; x < disp.width; ++x) {
      const double d = disp.at(x, y);
      if (!std::isfinite(d) || d + a.doffs <= 0) continue;
      const double z = a.f * a.baseline / (d + a.doffs);
      depth.at(x, y) = static_cast<float>(z);
      range.at(x, y) = static_cast<float>(cam.range_from_depth(x, y, z));
      ++known;
    }
  common::StagedDirectory dir(a.out);
  cd::write_png(dir.path("image.png"), image);
  cd::write_pfm(dir.path("depth.pfm"), depth);
  cd::write_pfm(dir.path("range.pfm"), range);
  common::write_file_atomically(dir.path("intrinsics.txt"),
                                fmt::format("{} {} {} {}\n", cam.fx, cam.fy, cam.cx, cam.cy));
  dir.commit();
  fmt::print("{}: {}x{}, {} pixels with ground truth ({:.1f} %)\n", a.out, disp.width, disp.height,
             known, 100.0 * known / disp.pixels());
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

  auto ma = std::make_shared<MiddleburyArgs>();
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
  mb->add_option("--cx", ma->cx, "principal point x, pixels");
  mb->add_option("--cy", ma->cy, "principal point y, pixels");
  mb->footer(
      "Example (after data/fetch.sh; the defaults are Motorcycle's, quarter size):\n"
      "  chronoscan depth middlebury --disparity data/cache/real/motorcycle_disp.npz "
      "--image data/cache/real/motorcycle_left.png --out moto");
  mb->callback([ma] { run_middlebury(*ma); });

  auto da = std::make_shared<DensifyArgs>();
  auto* d = depth->add_subcommand("densify", "A dense range image from an image and sparse ranges");
  d->add_option("--image", da->image, "camera image (.png, grey or colour; or .pfm)")->required();
  d->add_option("--sparse", da->sparse,
                "measurements: u,v,range[,confidence] (.csv) or a sparse range image (.pfm, "
                "16-bit .png with --sparse-scale)")
      ->required();
  d->add_option("--sparse-scale", da->sparse_scale, "metres per unit of a 16-bit range PNG");
  d->add_option("--method", da->method, "nr, nrc, mrf1 or mrf2");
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
  e->add_option("--image", ea->image, "camera image")->required();
  e->add_option("--depth-gt", ea->truth, "ground truth (.pfm; NaN, inf or <= 0 = unknown)")
      ->required();
  e->add_option("--gt", ea->gt, "the truth holds range (default) or depth (needs --intrinsics)");
  e->add_option("--densities", ea->densities, "measurements per pixel, comma-separated");
  e->add_option("--methods", ea->methods, "all, or a comma-separated list");
  e->add_option("--seed", ea->seed, "sampling seed");
  e->add_option("--intrinsics", ea->intrinsics, "camera: the MRFs use the projective model");
  e->add_option("--json", ea->json_path, "write {\"results\": [...]} as JSON");
  ea->m.add(e);
  e->callback([ea] { run_eval(*ea); });
}

}  // namespace chronoscan::cli
