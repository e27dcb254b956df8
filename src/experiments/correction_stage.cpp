// Stage 7 of the demo: a moving capture corrected for roll, pitch and yaw slip (thesis sec.
// 4.1), scored against the truth beside the raw odometry; see correction_stage.hpp.
#include "chronoscan/experiments/correction_stage.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/experiments/correction_evaluation.hpp"
#include "chronoscan/experiments/correction_plots.hpp"
#include "chronoscan/experiments/correction_report.hpp"
#include "chronoscan/laser/moving_capture.hpp"

namespace chronoscan::experiments {

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double reduction(double method, double odometry) {
  return odometry > 0 ? 1 - method / odometry : NAN;
}

json score_json(const MethodScore& m) {
  return {{"roll_rms_deg", m.roll_rms_deg},
          {"pitch_rms_deg", m.pitch_rms_deg},
          {"yaw_final_abs_deg", m.yaw_final_abs_deg},
          {"surface_rms_m", m.surface_rms_m},
          {"point_rms_m", m.point_rms_m}};
}

// The stage's state, stage by stage: simulate -> correct -> score -> write.
struct CorrectionStage {
  const CorrectionStageOptions& o;
  common::LogSink* log;
  cl::MovingCapture sim;
  cl::MotionInput input;
  cl::CorrectionResult result;
  MethodScore odometry, planes;
  SurfaceScore truth;
  double simulate_s = 0, correct_s = 0;

  void simulate() {
    const auto t0 = std::chrono::steady_clock::now();
    cl::CaptureSpec spec;
    spec.scene = o.scene;
    spec.seconds = o.seconds;
    spec.seed = o.seed;
    cl::PlatformSpec platform;
    platform.seconds = o.seconds;
    platform.speed_mps = o.speed_mps;
    platform.seed = o.seed;
    sim = cl::simulate_moving_capture(spec, platform);
    simulate_s = seconds_since(t0);
  }

  void correct() {
    const auto t0 = std::chrono::steady_clock::now();
    cl::PointOptions points = o.correction.points;
    points.per_point_ids = true;  // the surface truth finds each point's by scan_id/beam
    input =
        cl::prepare_motion_input(sim.capture.log, sim.calibration, points, o.correction.subclouds);
    result = cl::correct_motion(input, sim.platform.odometry, o.correction, log);
    correct_s = seconds_since(t0);
  }

  void score() {
    const SurfaceTruth surface =
        surface_truth(input.vehicle, sim.capture.points, sim.options.scene, o.max_surface_range_m);
    truth = score_surface(cl::reproject(input.vehicle, sim.platform.truth), surface);
    // result.before / result.after are the points re-projected by these two trajectories.
    const auto score = [&](const cl::Trajectory& estimate, const cloud::PointCloud& cloud,
                           const char* name) {
      MethodScore m = score_trajectory(estimate, sim.platform.truth, o.seconds);
      m.method = name;
      const SurfaceScore s = score_surface(cloud, surface);
      m.surface_rms_m = s.surface_rms_m;
      m.point_rms_m = s.point_rms_m;
      return m;
    };
    odometry = score(result.odometry, result.before, "odometry");
    planes = score(result.corrected, result.after, "planes");
  }

  void write(common::StagedDirectory& dir) const {
    std::filesystem::create_directories(dir.path("correction"));
    auto path = [&dir](const char* file) { return dir.path(std::string("correction/") + file); };
    cloud::write_ply(path("corrected.ply"), result.after);
    cloud::write_ply(path("before.ply"), result.before);
    common::write_file_atomically(path("corrections.svg"),
                                  correction_svg(result, &sim.platform.truth));
    const CorrectionViews v = correction_views(result);
    common::write_file_atomically(path("plan_before.png"), v.plan_before);
    common::write_file_atomically(path("plan_after.png"), v.plan_after);
    common::write_file_atomically(path("oblique_before.png"), v.oblique_before);
    common::write_file_atomically(path("oblique_after.png"), v.oblique_after);
    CorrectionReportContext context;
    context.options = &o.correction;
    common::write_file_atomically(path("report.json"), correction_report_json(result, context));
  }

  std::string text() const {
    std::string out = "\n== Stage 7: point clouds from a moving platform (thesis sec. 4.1) ==\n";
    out += fmt::format("simulated {:.0f} s of '{}' at {:.1f} m/s in {:.2f} s: {} scans\n",
                       o.seconds, o.scene, o.speed_mps, simulate_s, sim.capture.log.scans.size());
    out += correction_summary(result);
    out += fmt::format("  {:<17} {:>14} {:>15} {:>15} {:>16}\n", "against the truth",
                       "roll RMS [deg]", "pitch RMS [deg]", "final yaw [deg]", "surface RMS [mm]");
    for (const MethodScore* m : {&odometry, &planes})
      out += fmt::format("  {:<17} {:>14.3f} {:>15.3f} {:>15.3f} {:>16.1f}\n", m->method,
                         m->roll_rms_deg, m->pitch_rms_deg, m->yaw_final_abs_deg,
                         1e3 * m->surface_rms_m);
    out += fmt::format("  {:<17} {:>14} {:>15} {:>15} {:>16.1f}\n", "true trajectory", "", "", "",
                       1e3 * truth.surface_rms_m);
    out += fmt::format(
        "reduction against odometry: roll {:.0f} %, pitch {:.0f} %, final yaw {:.0f} % "
        "(correction {:.2f} s)\n",
        100 * reduction(planes.roll_rms_deg, odometry.roll_rms_deg),
        100 * reduction(planes.pitch_rms_deg, odometry.pitch_rms_deg),
        100 * reduction(planes.yaw_final_abs_deg, odometry.yaw_final_abs_deg), correct_s);
    return out;
  }

  json summary() const {
    std::size_t planes_total = 0;
    for (const auto& e : result.subclouds) planes_total += e.planes;
    return {{"seconds", o.seconds},
            {"speed_mps", o.speed_mps},
            {"scene", o.scene},
            {"subclouds", result.subclouds.size()},
            {"planes_found", planes_total},
            {"points", input.vehicle.size()},
            {"odometry", score_json(odometry)},
            {"planes", score_json(planes)},
            {"truth_surface_rms_m", truth.surface_rms_m},
            {"roll_reduction", reduction(planes.roll_rms_deg, odometry.roll_rms_deg)},
            {"pitch_reduction", reduction(planes.pitch_rms_deg, odometry.pitch_rms_deg)},
            {"yaw_reduction", reduction(planes.yaw_final_abs_deg, odometry.yaw_final_abs_deg)},
            {"roll_observable", result.roll_observable},
            {"pitch_observable", result.pitch_observable},
            {"warnings", result.warnings},
            {"simulation_seconds", simulate_s},
            {"correction_seconds", correct_s}};
  }
};

}  // namespace

std::string CorrectionStageOptions::validate() const {
  if (!(seconds > 0) || !std::isfinite(seconds))
    return "CorrectionStageOptions.seconds must be > 0";
  if (!(speed_mps > 0) || !std::isfinite(speed_mps))
    return "CorrectionStageOptions.speed_mps must be > 0";
  if (scene.empty()) return "CorrectionStageOptions.scene must not be empty";
  if (!(max_surface_range_m > 0)) return "CorrectionStageOptions.max_surface_range_m must be > 0";
  if (std::string e = correction.validate(); !e.empty())
    return "CorrectionStageOptions.correction." + e;
  return "";
}

StageReport run_correction_stage(const CorrectionStageOptions& o, common::StagedDirectory& dir,
                                 common::LogSink* log) {
  if (const std::string m = o.validate(); !m.empty()) throw std::invalid_argument(m);
  common::note(log, "correction stage: simulating and correcting a moving capture");
  CorrectionStage s{o, log, {}, {}, {}, {}, {}, {}};
  s.simulate();
  s.correct();
  s.score();
  s.write(dir);
  StageReport r;
  r.text = s.text();
  r.summary = s.summary();
  return r;
}

}  // namespace chronoscan::experiments
