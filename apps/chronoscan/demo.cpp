// `chronoscan demo`: the whole system on built-in data, written to ./chronoscan-demo/.
// Stage 1: clock synchronisation with TICSync+ against its peers. Stage 2: the time
// service live on loopback. Stage 3: surface reconstruction of the Stanford bunny.
// Stage 4: dense range from sparse laser and an image on Middlebury Motorcycle. Stage 5:
// the nodding laser, calibrated, its cloud reconstructed as a surface. Stage 6: the
// laser-camera calibration with the truncated-pyramid target. Stage 7: point clouds from a
// moving platform, corrected for roll, pitch and yaw slip. The stages live in
// chronoscan::experiments; this prints their reports and writes summary.json.
#include "demo.hpp"

#include <fmt/core.h>

#include <nlohmann/json.hpp>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/common/process.hpp"
#include "chronoscan/experiments/calib_stage.hpp"
#include "chronoscan/experiments/cloud_stage.hpp"
#include "chronoscan/experiments/correction_stage.hpp"
#include "chronoscan/experiments/depth_stage.hpp"
#include "chronoscan/experiments/laser_stage.hpp"
#include "chronoscan/experiments/live_stage.hpp"
#include "chronoscan/experiments/sync_stage.hpp"
#include "cli_util.hpp"

namespace chronoscan::cli {

namespace ex = chronoscan::experiments;
using nlohmann::json;

namespace {

struct DemoCli {
  std::string out = "chronoscan-demo";
  ex::SyncStageOptions sync;  ///< its seed is the demo's --seed, passed to every stage
  ex::LiveStageOptions live;
  ex::CloudStageOptions cloud;
  bool depth = true;
  ex::DepthStageOptions depth_options;
  bool laser = true;
  ex::LaserStageOptions laser_options;
  bool calib = true;
  ex::CalibStageOptions calib_options;
  bool correction = true;
  ex::CorrectionStageOptions correction_options;
};

// Prints the stage's report and files its summary.
bool show(const ex::StageReport& r, const char* key, json& summary) {
  fmt::print("{}", r.text);
  std::fflush(stdout);
  summary[key] = r.summary;
  return r.ran;
}

void write_readme(common::StagedDirectory& dir) {
  common::write_file_atomically(
      dir.path("README.md"),
      "# chronoscan demo output\n\n"
      "Stage 1, clock synchronisation (thesis chapters 6-8):\n\n"
      "- `sync_exchanges.csv` - the simulated two-way exchanges (replay with `chronoscan sync "
      "replay`)\n"
      "- `sync_truth.csv` - the true server time at each exchange's client_recv\n"
      "- `sync_ticsync_estimates.csv` - TICSync+ estimates, 95 % bounds and events, with truth\n"
      "- `sync_corridor.svg` - the bounds corridor with the lines of maximum separation\n"
      "- `sync_error.svg` - error against truth of TICSync+ and its peers; TICSync+'s bound\n"
      "- `summary.json` - the printed tables\n\n"
      "Stage 2, the time service live on loopback:\n\n"
      "- `live/` - logs of the server, impairment proxy, clients (exchanges, estimates with truth) "
      "and chronyd\n"
      "- `live_error.svg` - error against truth of both clients, and of chronyd -x on the same "
      "path\n\n"
      "Stage 3, surface reconstruction (thesis chapter 2):\n\n"
      "- `cloud_bunny_mesh.ply` - the bunny reconstructed from six noisy simulated scans\n"
      "- `cloud_bunny.png` - a picture of it (back faces blue: there should be none)\n\n"
      "Stage 4, dense range from sparse laser and an image (thesis chapter 5):\n\n"
      "- `depth_errors.png` - Motorcycle's image, then the range error of mrf2 and of the best "
      "peer at 0.01 measurements per pixel (black = 0, pale yellow = 0.25 m or more, slate blue "
      "= no ground truth)\n"
      "- `depth_ranges.png` - the true range, mrf2's and the best peer's (near = bright)\n"
      "- `depth_mrf2.pfm` - mrf2's dense range image, metres\n\n"
      "Stage 5, the nodding laser (thesis chapter 3):\n\n"
      "- `laser_area_curve.svg` - the area enclosed by the mid-beam curve against the trial "
      "offset (fig. 3.6)\n"
      "- `laser_cloud_before.png`, `laser_cloud_after.png` - the cloud paired by nearest "
      "timestamps, and after temporal calibration\n"
      "- `laser_slice_before.png`, `laser_slice_after.png` - the vertical slice straight ahead, "
      "seen from the side: doubled surfaces before\n"
      "- `laser_calibration.json` - the calibration file; `laser_cloud.ply` - the calibrated "
      "cloud with per-point time and sensor origin\n"
      "- `laser_mesh.ply`, `laser_mesh.png` - that cloud reconstructed by stage 3's pipeline\n\n"
      "Stage 6, laser-camera calibration (thesis sec. 4.2, docs/calib.md):\n\n"
      "- `calib_errors.svg` - every corner's reprojection error, training and test poses, with "
      "1-sigma ellipses (fig. 4.17)\n"
      "- `calib_extrinsics.json` - T_camera_laser and its covariance; `calib_pose00.png` - pose "
      "0's image\n"
      "- `calib_classified.ply` - pose 0's laser points coloured by plane (fig. 4.14); "
      "`calib_coloured.ply` - its capture coloured from the image (fig. 4.18)\n"
      "- `calib_real_intrinsics.yaml` - intrinsics from OpenCV's chessboard samples (with "
      "data/fetch.sh)\n\n"
      "Stage 7, a moving platform (thesis sec. 4.1, docs/laser.md):\n\n"
      "- `correction/corrections.svg` - roll, pitch and yaw-slip rate over time: per sub-cloud, "
      "smoothed and true (fig. 4.6)\n"
      "- `correction/{plan,oblique}_{before,after}.png` - the cloud by the odometry and "
      "corrected (fig. 4.8); `correction/before.ply`, `correction/corrected.ply`, "
      "`correction/report.json`\n");
}

void run_demo(DemoCli a) {
  StderrLog log;
  common::StagedDirectory dir(a.out);
  json summary;
  const std::uint64_t seed = a.sync.seed;
  show(ex::run_sync_stage(a.sync, dir, &log), "sync", summary);
  if (a.live.seconds > 0) {
    a.live.seed = seed;
    if (a.live.executable.empty()) a.live.executable = common::self_executable();
    show(ex::run_live_stage(a.live, dir, &log), "live", summary);
  }
  bool cloud = false;
  if (!a.cloud.mesh.empty()) {
    a.cloud.seed = seed;
    cloud = show(ex::run_cloud_stage(a.cloud, dir, &log), "cloud", summary);
  }
  bool depth = false;
  if (a.depth) {
    a.depth_options.seed = seed;
    depth = show(ex::run_depth_stage(a.depth_options, dir, &log), "depth", summary);
  }
  if (a.laser) {
    a.laser_options.seed = seed;
    show(ex::run_laser_stage(a.laser_options, dir, &log), "laser", summary);
  }
  if (a.calib) {
    a.calib_options.spec.seed = seed;
    show(ex::run_calib_stage(a.calib_options, dir, &log), "calib", summary);
  }
  if (a.correction) {
    a.correction_options.seed = seed;
    show(ex::run_correction_stage(a.correction_options, dir, &log), "correction", summary);
  }
  common::write_file_atomically(dir.path("summary.json"), summary.dump(2) + "\n");
  write_readme(dir);
  dir.commit();
  fmt::print(
      "\nWrote {}/: summary.json, sync_corridor.svg, sync_error.svg, sync_exchanges.csv, "
      "sync_truth.csv, sync_ticsync_estimates.csv{}{}{}{}{}{}\n",
      a.out, a.live.seconds > 0 ? ", live_error.svg, live/" : "",
      cloud ? ", cloud_bunny_mesh.ply, cloud_bunny.png" : "",
      depth ? ", depth_errors.png, depth_ranges.png, depth_mrf2.pfm" : "",
      a.laser ? ", laser_*.png, laser_area_curve.svg, laser_cloud.ply, laser_mesh.ply" : "",
      a.calib ? ", calib_errors.svg, calib_extrinsics.json, calib_*.ply" : "",
      a.correction ? ", correction/" : "");
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto a = std::make_shared<DemoCli>();
  auto* c =
      app.add_subcommand("demo", "Run the whole system on built-in data into ./chronoscan-demo/");
  c->add_option("--out,-o", a->out, "output directory (replaced atomically)")
      ->capture_default_str();
  c->add_option("--seed", a->sync.seed, "random seed of the simulated data")->capture_default_str();
  c->add_option("--live-seconds", a->live.seconds, "length of the live network stage (0 = skip it)")
      ->capture_default_str();
  c->add_option("--bunny", a->cloud.mesh,
                "ground-truth mesh for the reconstruction stage ('' = skip it; data/fetch.sh "
                "downloads the default)")
      ->capture_default_str();
  c->add_flag("!--no-depth", a->depth, "skip the dense-range stage");
  c->add_flag("!--no-laser", a->laser, "skip the nodding-laser stage");
  c->add_flag("!--no-calib", a->calib, "skip the laser-camera calibration stage");
  c->add_flag("!--no-correction", a->correction, "skip the moving-platform stage");
  c->add_option("--laser-offset-ms", a->laser_options.timing_offset_ms,
                "true timing offset of the nodding-laser stage's capture [ms]")
      ->capture_default_str();
  c->add_option("--depth-params", a->depth_options.params,
                "frozen parameters of the dense-range stage ('' = the thesis's values)")
      ->capture_default_str();
  c->footer("Example:\n  chronoscan demo            # writes ./chronoscan-demo/");
  c->callback([a] { run_demo(*a); });
}

}  // namespace chronoscan::cli
