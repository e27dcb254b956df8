// `chronoscan calib target-laser | target-image | extrinsics | colourize`: the user's chain of
// the laser-camera calibration (thesis sec. 4.2.3-4.2.6, docs/calib.md). Each command reads
// its inputs, calls the calib library, and writes its outputs only once everything succeeded.
#include <fmt/core.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "calib_commands.hpp"
#include "chronoscan/calib/colourize.hpp"
#include "chronoscan/calib/corner_files.hpp"
#include "chronoscan/calib/session.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/camera/rectify.hpp"
#include "chronoscan/cloud/io.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/depth/image_io.hpp"
#include "chronoscan/experiments/calib_plots.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace cc = chronoscan::calib;
using nlohmann::json;

namespace {

// Outputs are collected and written together at the end: no partial results.
using Outputs = std::vector<std::pair<std::string, std::string>>;
void write_all(const Outputs& outputs) {
  for (const auto& [path, bytes] : outputs)
    if (!path.empty()) common::write_file_atomically(path, bytes);
}

cc::TargetModel model_or_default(const std::string& path) {
  return path.empty() ? cc::TargetModel{} : cc::read_target_model(path);
}

struct TargetLaserArgs {
  std::string cloud, model, crop, out, classified, json_path;
  cc::TargetLaserOptions options;
};

void run_target_laser(TargetLaserArgs a) {
  a.options.crop = cc::parse_crop_box(a.crop, "--crop");
  const cc::TargetModel model = model_or_default(a.model);
  const cloud::PointCloud c = cloud::read_point_cloud(a.cloud);
  StderrLog log;
  const cc::TargetLaserResult r = cc::locate_target_in_laser(c, model, a.options, &log);
  if (!r.ok) throw Error(a.cloud + ": target not found: " + r.message);
  const std::string corners = cc::format_laser_corners(r, a.cloud);
  write_all({{a.classified, a.classified.empty()
                                ? ""
                                : cloud::encode_ply(cc::classified_cloud(r),
                                                    cloud::PlyEncoding::kBinaryLittleEndian)},
             {a.json_path, a.json_path.empty() ? "" : corners},
             {a.out, corners}});
  std::string planes;
  for (int p = 0; p < cc::kTargetPlanes; ++p)
    planes += fmt::format(" {} {}", cc::target_plane_name(static_cast<cc::TargetPlane>(p)),
                          r.plane_points[static_cast<std::size_t>(p)]);
  fmt::print(
      "{}: {} points in the crop, {} RANSAC planes, {} off the 5 directions; kept{}\n"
      "model fit (eq. 4.12): {:.2f} mm RMS in {} iterations -> {}\n",
      a.cloud, r.cropped_points, r.ransac_planes, r.gated_out, planes, r.rms_m * 1e3, r.iterations,
      a.out);
}

struct TargetImageArgs {
  std::string image, camera, model, seeds, out, rectified, json_path;
  cc::TargetImageOptions options;
};

void run_target_image(const TargetImageArgs& a) {
  const camera::CameraModel cam = camera::read_camera_yaml(a.camera);
  const cc::TargetModel model = model_or_default(a.model);
  std::optional<cc::RegionSeeds> seeds;
  if (!a.seeds.empty()) seeds = cc::read_region_seeds(a.seeds);
  const depth::Image image = depth::read_image(a.image);
  if (image.width != cam.width || image.height != cam.height)
    throw Error(fmt::format("{}: image is {}x{} but the camera in {} is {}x{}", a.image,
                            image.width, image.height, a.camera, cam.width, cam.height));
  if (image.channels != 3)
    throw Error(a.image + ": a colour image is needed (the target's colours)");
  const depth::Image rect = camera::rectify(image, cam);
  const cc::TargetImageResult r = cc::locate_target_in_image(rect, model, seeds, a.options);
  if (!r.ok) throw Error(a.image + ": target not found: " + r.message);
  const std::string corners = cc::format_image_corners(r, a.image);
  if (!a.rectified.empty()) depth::write_png(a.rectified, rect);
  write_all({{a.json_path, a.json_path.empty() ? "" : corners}, {a.out, corners}});
  double worst = 0;
  for (double v : r.line_rms_px) worst = std::max(worst, v);
  fmt::print(
      "{}: front region {} px, back region {} px; 8 corners, edge lines fit to {:.3f} px "
      "RMS or better -> {}\n",
      a.image, r.front_region_px, r.back_region_px, worst, a.out);
}

struct ExtrinsicsArgs {
  std::string session, camera, initial, out, plot, json_path;
  std::vector<std::string> laser, image;
  int test_poses = 0;
  cc::ExtrinsicsOptions options;
  cc::SessionLocatorOptions locators;
};

std::vector<cc::Correspondence> from_corner_files(const ExtrinsicsArgs& a) {
  if (a.laser.size() != a.image.size())
    throw Error(fmt::format("--laser gives {} corner files but --image {}: one of each per pose",
                            a.laser.size(), a.image.size()));
  std::vector<cc::Correspondence> all;
  for (std::size_t i = 0; i < a.laser.size(); ++i) {
    const cc::TargetLaserResult l = cc::read_laser_corners(a.laser[i]);
    const cc::TargetImageResult m = cc::read_image_corners(a.image[i]);
    const auto factors = cc::corner_error_factors(l);
    for (int k = 0; k < cc::kTargetCorners; ++k)
      all.push_back({l.corners_laser[k], m.corners_px[k], static_cast<int>(i), k, factors[k]});
  }
  return all;
}

void run_extrinsics(ExtrinsicsArgs a) {
  if (a.session.empty() == a.laser.empty())
    throw Error("give either --session DIR or --laser and --image corner files");
  std::vector<cc::Correspondence> all;
  camera::CameraModel cam;
  if (!a.camera.empty()) cam = camera::read_camera_yaml(a.camera);
  if (!a.session.empty()) {
    cc::Session s = cc::read_session(a.session);
    if (!a.camera.empty()) s.camera = cam;
    cam = s.camera;
    if (a.initial.empty()) a.options.initial_T_camera_laser = s.initial_T_camera_laser;
    StderrLog log;
    all = cc::correspondences(cc::observe_session(s, a.locators, &log));
  } else {
    if (a.camera.empty()) throw Error("--camera is required with --laser/--image");
    if (a.initial.empty())
      throw Error(
          "--initial x,y,z,roll,pitch,yaw (a rough guess) is required with --laser/--image");
    all = from_corner_files(a);
  }
  if (!a.initial.empty()) {
    const std::vector<double> v = parse_number_list(a.initial, "--initial");
    if (v.size() != 6) throw Error("--initial needs 6 numbers: x,y,z [m],roll,pitch,yaw [deg]");
    a.options.initial_T_camera_laser = cc::to_isometry({{v[0], v[1], v[2]}, {v[3], v[4], v[5]}});
  }
  std::set<int> poses;
  for (const auto& c : all) poses.insert(c.pose);
  const int located = static_cast<int>(poses.size());
  if (located < a.test_poses + 3)
    throw Error(
        fmt::format("--test-poses {} leaves {} of the {} poses located for training "
                    "(need >= 3)",
                    a.test_poses, std::max(0, located - a.test_poses), located));
  const experiments::ExtrinsicsSplit split =
      experiments::solve_train_test(all, cam, a.options, a.test_poses);
  if (!split.result.converged) throw Error("extrinsics did not converge: " + split.result.message);
  if (split.result.rms_px > 3)
    note(
        fmt::format("training RMS {:.1f} px is far above sub-pixel corners: check the poses "
                    "listed above, the intrinsics and the model's dimensions",
                    split.result.rms_px));
  write_all({{a.plot, a.plot.empty() ? "" : experiments::reprojection_error_svg(split)},
             {a.json_path, experiments::extrinsics_summary_json(split).dump(2) + "\n"},
             {a.out, cc::format_extrinsics(experiments::extrinsics_file(split))}});
  fmt::print("{}wrote {}\n", experiments::extrinsics_table(split), a.out);
}

struct ColourizeArgs {
  std::string cloud, image, camera, extrinsics, out, json_path;
  bool rectified = false, keep = false;
};

void run_colourize(const ColourizeArgs& a) {
  const camera::CameraModel cam = camera::read_camera_yaml(a.camera);
  const cc::ExtrinsicsFile ext = cc::read_extrinsics(a.extrinsics);
  const depth::Image image = depth::read_image(a.image);
  const cloud::PointCloud c = cloud::read_point_cloud(a.cloud);
  const cc::ColourizeResult r =
      cc::colourize(c, image, cam, ext.T_camera_laser, a.rectified, a.keep);
  if (r.coloured == 0)
    throw Error(
        fmt::format("no point of {} projects into {} ({} behind the camera, {} outside "
                    "the image): are --extrinsics right?",
                    a.cloud, a.image, r.behind, r.outside));
  cloud::write_point_cloud(a.out, r.cloud);
  const json j = {{"points", c.size()},
                  {"coloured", r.coloured},
                  {"outside", r.outside},
                  {"behind", r.behind},
                  {"output", a.out}};
  write_all({{a.json_path, j.dump(2) + "\n"}});
  fmt::print("coloured {} of {} points ({} outside the image, {} behind the camera{}) -> {}\n",
             r.coloured, c.size(), r.outside, r.behind, a.keep ? ", kept grey" : ", dropped",
             a.out);
}

void add_target_laser(CLI::App* calib) {
  auto a = std::make_shared<TargetLaserArgs>();
  cc::TargetLaserOptions& o = a->options;
  auto* c = calib->add_subcommand("target-laser",
                                  "Locate the target's 8 corners in a laser cloud (sec. 4.2.3)");
  c->add_option("cloud", a->cloud, "laser capture of the target (PLY/PCD/XYZ), laser frame")
      ->required();
  c->add_option("--model", a->model, "target model file (JSON; default: the built-in model)");
  c->add_option("--crop", a->crop, "rough box around the target: xmin,ymin,zmin,xmax,ymax,zmax [m]")
      ->required();
  c->add_option("-o,--out", a->out, "corner file to write (JSON)")->required();
  c->add_option("--classified", a->classified, "also write the points coloured by plane (PLY)");
  c->add_option("--json", a->json_path, "also write the result as JSON");
  c->add_option("--normal-k", o.normal_neighbours, "neighbours of each point's normal");
  c->add_option("--gate-deg", o.gate_deg, "drop normals this far from their cluster [deg]");
  c->add_option("--ransac-threshold", o.ransac.threshold_m, "RANSAC support distance [m]");
  c->add_option("--ransac-iterations", o.ransac.iterations, "RANSAC hypotheses per plane");
  c->add_option("--min-plane-points", o.min_plane_points, "points each plane needs");
  c->add_option("--max-iterations", o.max_iterations, "model fit iterations");
  c->add_option("--seed", o.seed, "RANSAC seed");
  c->footer(
      "Example:\n  chronoscan calib target-laser session/pose00/target.ply --model "
      "session/target.json \\\n    --crop=-0.9,1.6,-0.9,0.9,3.4,0.9 -o laser00.json "
      "--classified classified00.ply");
  c->callback([a] { run_target_laser(*a); });
}

void add_target_image(CLI::App* calib) {
  auto a = std::make_shared<TargetImageArgs>();
  cc::TargetImageOptions& o = a->options;
  auto* c = calib->add_subcommand("target-image",
                                  "Locate the target's 8 corners in an image (sec. 4.2.4)");
  c->add_option("image", a->image, "image of the target (PNG/JPEG), as taken")->required();
  c->add_option("--camera", a->camera, "intrinsics (OpenCV or ROS camera_info YAML)")->required();
  c->add_option("--model", a->model, "target model file (JSON; default: the built-in model)");
  c->add_option("--seeds", a->seeds,
                "rough region seeds: lines 'front U V', 'back U V' (rectified px)");
  c->add_option("-o,--out", a->out, "corner file to write (JSON)")->required();
  c->add_option("--rectified", a->rectified, "also write the rectified image (PNG)");
  c->add_option("--json", a->json_path, "also write the result as JSON");
  c->add_option("--colour-tolerance", o.colour_tolerance, "RGB distance from the model colours");
  c->add_option("--edge-band-px", o.edge_band_px, "half-width of each edge's search band [px]");
  c->add_option("--min-region-px", o.min_region_px, "smallest coloured region taken as the target");
  c->add_option("--edge-samples", o.edge_samples, "sub-pixel edge points per side");
  c->footer(
      "Example:\n  chronoscan calib target-image session/pose00/target.png --camera "
      "session/camera.yaml \\\n    --model session/target.json --seeds "
      "session/pose00/seeds.txt -o image00.json");
  c->callback([a] { run_target_image(*a); });
}

void add_extrinsics(CLI::App* calib) {
  auto a = std::make_shared<ExtrinsicsArgs>();
  auto* c = calib->add_subcommand("extrinsics",
                                  "T_camera_laser from the corners of every pose (sec. 4.2.5)");
  c->add_option("--session", a->session, "session directory: locate the target in every pose");
  c->add_option("--laser", a->laser, "laser corner files, one per pose (calib target-laser)");
  c->add_option("--image", a->image, "image corner files, in the same pose order");
  c->add_option("--camera", a->camera, "intrinsics YAML (default with --session: the session's)");
  c->add_option(
      "--initial", a->initial,
      "rough guess x,y,z [m],roll,pitch,yaw [deg] (default with --session: the session's)");
  c->add_option("--test-poses", a->test_poses,
                "leave the last N poses out of the fit and score them (sec. 4.2.6)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--pixel-sigma", a->options.pixel_sigma_px,
                "corner noise for the covariance [px] (0 = from the residuals)");
  c->add_option("--huber-px", a->options.huber_px, "robust loss scale [px] (0 = least squares)");
  c->add_option("--normal-k", a->locators.laser.normal_neighbours,
                "with --session: as target-laser");
  c->add_option("--gate-deg", a->locators.laser.gate_deg, "with --session: as target-laser");
  c->add_option("--colour-tolerance", a->locators.image.colour_tolerance,
                "with --session: as target-image");
  c->add_option("-o,--out", a->out, "extrinsics file to write (JSON)")->required();
  c->add_option("--plot", a->plot,
                "also plot every correspondence's error with 1-sigma ellipses (SVG, fig. 4.17)");
  c->add_option("--json", a->json_path, "also write the result and the train/test errors as JSON");
  c->footer(
      "Examples:\n  chronoscan calib extrinsics --session session --test-poses 4 -o "
      "extrinsics.json --plot errors.svg\n  chronoscan calib extrinsics --laser laser*.json "
      "--image image*.json --camera camera.yaml \\\n    --initial 0.05,0.08,0.15,-90,0,0 -o "
      "extrinsics.json");
  c->callback([a] { run_extrinsics(*a); });
}

void add_colourize(CLI::App* calib) {
  auto a = std::make_shared<ColourizeArgs>();
  auto* c = calib->add_subcommand("colourize", "Colour a laser cloud from an image (fig. 4.18)");
  c->add_option("cloud", a->cloud, "laser cloud (PLY/PCD/XYZ), laser frame")->required();
  c->add_option("--image", a->image, "image from the camera (PNG/JPEG)")->required();
  c->add_option("--camera", a->camera, "intrinsics YAML")->required();
  c->add_option("--extrinsics", a->extrinsics, "extrinsics file (calib extrinsics)")->required();
  c->add_option("-o,--out", a->out, "coloured cloud to write (PLY with red, green, blue)")
      ->required();
  c->add_flag("--rectified", a->rectified, "the image is already rectified");
  c->add_flag("--keep-uncoloured", a->keep, "keep points outside the image, grey");
  c->add_option("--json", a->json_path, "also write the counts as JSON");
  c->footer(
      "Example:\n  chronoscan calib colourize scan.ply --image photo.png --camera camera.yaml "
      "--extrinsics extrinsics.json -o coloured.ply");
  c->callback([a] { run_colourize(*a); });
}

}  // namespace

void add_calib_pipeline_commands(CLI::App& calib) {
  add_target_laser(&calib);
  add_target_image(&calib);
  add_extrinsics(&calib);
  add_colourize(&calib);
}

}  // namespace chronoscan::cli
