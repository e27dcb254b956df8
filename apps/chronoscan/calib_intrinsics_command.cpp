// `chronoscan calib intrinsics`: the camera from chessboard images (calib::calibrate_intrinsics,
// OpenCV's Zhang method), written as OpenCV or ROS camera_info YAML, with a table of each
// image's reprojection error and, with --json, the same as JSON.
#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib_commands.hpp"
#include "chronoscan/calib/intrinsics.hpp"
#include "chronoscan/camera/camera_yaml.hpp"
#include "chronoscan/common/atomic_file.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace {

struct IntrinsicsArgs {
  std::vector<std::string> images;
  calib::IntrinsicsOptions options;
  std::string out, json_path, format = "opencv", camera_name = "camera";
  bool quiet = false;
};

/// An output's directory must exist before anything is written (no partial outputs).
void check_output_dir(const std::string& path, const std::string& flag) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    throw Error(flag + " " + path + ": directory " + dir.string() + " does not exist");
  }
}

void print_table(const calib::IntrinsicsResult& r) {
  std::size_t width = 5;
  for (const auto& im : r.images) width = std::max(width, im.name.size());
  fmt::print("{:<{}}  {:>8}\n", "image", width, "RMS [px]");
  for (const auto& im : r.images) {
    if (im.found) {
      fmt::print("{:<{}}  {:>8.3f}\n", im.name, width, im.rms_px);
    } else {
      fmt::print("{:<{}}  {:>8}\n", im.name, width, "no board");
    }
  }
  const camera::CameraModel& c = r.camera;
  const camera::Distortion& d = c.dist;
  fmt::print("{} of {} images show the {}x{} board; RMS reprojection error {:.3f} px\n",
             r.boards_found(), r.images.size(), r.board.cols, r.board.rows, r.rms_px);
  fmt::print("image {}x{}  fx {:.3f}  fy {:.3f}  cx {:.3f}  cy {:.3f} px\n", c.width, c.height,
             c.fx, c.fy, c.cx, c.cy);
  fmt::print("K = [{:.6g} 0 {:.6g}; 0 {:.6g} {:.6g}; 0 0 1]\n", c.fx, c.cx, c.fy, c.cy);
  fmt::print("dist = [k1 {:.6g}, k2 {:.6g}, p1 {:.6g}, p2 {:.6g}, k3 {:.6g}]\n", d.k1, d.k2, d.p1,
             d.p2, d.k3);
}

void run_intrinsics(const IntrinsicsArgs& a) {
  if (const std::string m = a.options.validate(); !m.empty()) throw Error(m);
  const camera::YamlFormat format = camera::format_from_name(a.format);
  check_output_dir(a.out, "-o");
  if (!a.json_path.empty()) check_output_dir(a.json_path, "--json");
  StderrLog log;
  const calib::IntrinsicsResult r =
      calib::calibrate_intrinsics(a.images, a.options, a.quiet ? nullptr : &log);
  if (!r.ok) throw Error("intrinsic calibration failed: " + r.message);
  // Both texts first, then the files: nothing is written unless everything can be.
  const std::string yaml = camera::format_camera_yaml(r.camera, format, a.camera_name);
  const std::string json = calib::intrinsics_json(r);
  common::write_file_atomically(a.out, yaml);
  if (!a.json_path.empty()) {
    try {
      common::write_file_atomically(a.json_path, json);
    } catch (...) {
      std::filesystem::remove(a.out);
      throw;
    }
  }
  if (a.quiet) return;
  print_table(r);
  fmt::print("wrote {} ({}){}\n", a.out, camera::format_name(format),
             a.json_path.empty() ? "" : " and " + a.json_path);
}

}  // namespace

void add_calib_intrinsics_command(CLI::App& calib) {
  auto a = std::make_shared<IntrinsicsArgs>();
  auto* c = calib.add_subcommand(
      "intrinsics", "Camera intrinsics from chessboard images (OpenCV: Zhang's method)");
  c->option_defaults()->always_capture_default();
  calib::IntrinsicsOptions& o = a->options;
  c->add_option("images", a->images, "chessboard images (PNG or JPEG, all of one size)")
      ->required();
  c->add_option_function<std::string>(
       "--board",
       [&o](const std::string& text) {
         try {
           const calib::ChessboardSpec size = calib::parse_board_size(text, "--board");
           o.board.cols = size.cols;
           o.board.rows = size.rows;
         } catch (const std::invalid_argument& e) {
           throw CLI::ValidationError(e.what());
         }
       },
       "inner corners COLSxROWS (OpenCV's pattern size)")
      ->default_str(fmt::format("{}x{}", o.board.cols, o.board.rows));
  c->add_option("--square", o.board.square_m,
                "square side [m] (scales the board poses only, not the intrinsics)");
  c->add_option("-o,--out", a->out, "camera file to write (YAML)")->required();
  c->add_option("--format", a->format, "opencv (cv::FileStorage) or ros (camera_info)")
      ->check(CLI::IsMember({"opencv", "ros"}));
  c->add_option("--camera-name", a->camera_name, "camera_name in a ros file");
  c->add_option("--json", a->json_path, "also write K, dist, the RMS and each image's error");
  c->add_flag("!--free-k3", o.fix_k3, "fit k3 too (default: k3 = 0, CALIB_FIX_K3)");
  c->add_flag("--zero-tangential", o.fix_tangential, "keep p1 = p2 = 0");
  c->add_flag("--fix-aspect-ratio", o.fix_aspect_ratio, "fx = fy");
  c->add_option("--min-images", o.min_images, "boards that must be found");
  c->add_option("--subpix-window", o.subpix_half_window_px,
                "cornerSubPix half window [px]: (2 h + 1)^2 pixels");
  c->add_flag("--quiet", a->quiet, "print nothing");
  c->footer(
      "Examples:\n"
      "  chronoscan calib intrinsics left*.jpg --board 9x6 --square 0.025 -o camera.yaml "
      "--json intrinsics.json\n"
      "  chronoscan calib intrinsics img/*.png --board 7x5 --format ros -o camera_info.yaml\n"
      "Boards that are not found are listed and skipped; the command fails (exit 1, no files "
      "written) when fewer than --min-images remain or an image cannot be read.");
  c->callback([a] { run_intrinsics(*a); });
}

}  // namespace chronoscan::cli
