#include "chronoscan/experiments/laser_stage.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "chronoscan/cloud/io.hpp"
#include "chronoscan/cloud/reconstruction.hpp"
#include "chronoscan/experiments/laser_plots.hpp"
#include "chronoscan/laser/calibration.hpp"
#include "chronoscan/laser/capture.hpp"
#include "chronoscan/laser/evaluation.hpp"
#include "chronoscan/laser/mechanical_calibration.hpp"
#include "chronoscan/laser/points.hpp"
#include "chronoscan/laser/simulator.hpp"
#include "chronoscan/laser/timing_calibration.hpp"
#include "chronoscan/plot/mesh_render.hpp"
#include "chronoscan/plot/point_render.hpp"

namespace chronoscan::experiments {

using plot::PointRenderOptions;
using plot::render_mesh_png;
using plot::render_points_png;
using plot::RenderOptions;

namespace cl = chronoscan::laser;
using nlohmann::json;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<cloud::Vec3> slice(const cloud::PointCloud& c, double half_width) {
  std::vector<cloud::Vec3> out;
  for (const auto& p : c.points)
    if (std::abs(p.x()) < half_width) out.push_back(p);
  return out;
}

// Both pictures of a pair on one scale: the extent of the union of their projections.
void shared_extent(const std::vector<cloud::Vec3>& a, const std::vector<cloud::Vec3>& b,
                   PointRenderOptions& o) {
  const cloud::Vec3 d = o.view_dir.normalized();
  const cloud::Vec3 right = d.cross(o.up).normalized(), up = right.cross(d).normalized();
  o.u_min = o.v_min = std::numeric_limits<double>::infinity();
  o.u_max = o.v_max = -o.u_min;
  for (const auto* set : {&a, &b})
    for (const auto& p : *set) {
      o.u_min = std::min(o.u_min, p.dot(right));
      o.u_max = std::max(o.u_max, p.dot(right));
      o.v_min = std::min(o.v_min, p.dot(up));
      o.v_max = std::max(o.v_max, p.dot(up));
    }
}

}  // namespace

StageReport run_laser_stage(const LaserStageOptions& o, common::StagedDirectory& dir,
                            common::LogSink* /*log*/) {
  std::string out;
  out += fmt::format("\n== Stage 5: the nodding laser (thesis ch. 3) ==\n");
  cl::CaptureSpec spec;
  spec.scene = "room";
  spec.seconds = o.seconds;
  spec.timing_offset_s = o.timing_offset_ms * 1e-3;
  spec.seed = o.seed;
  const cl::SimulationOptions opt = cl::simulation_options(spec);
  const cl::SimulatedCapture cap = cl::simulate_capture(opt);
  out += fmt::format(
      "simulated {:.0f} s in the calibration room: {} scans ({} lost), {} encoder samples, "
      "{} returns; true offset {:+.1f} ms (pairing {}), nod limits {:.3f} / {:.3f} deg\n",
      o.seconds, cap.log.scans.size(), cap.truth.dropped_scans, cap.log.encoder.size(),
      cap.points.points.size(), cap.truth.timing_offset_s * 1e3, cap.truth.pairing_offset_scans,
      cap.truth.gamma_min_deg, cap.truth.gamma_max_deg);

  auto t0 = std::chrono::steady_clock::now();
  const cl::TimingCalibrationResult tr = cl::calibrate_timing(cap.log);
  const double t_timing = seconds_since(t0);
  if (!tr.ok) throw std::runtime_error("laser stage: temporal calibration failed: " + tr.message);
  t0 = std::chrono::steady_clock::now();
  const cl::MechanicalCalibrationResult mr =
      cl::calibrate_mechanics(cap.log, tr.pairing_offset_scans);
  const double t_mech = seconds_since(t0);
  if (!mr.ok) throw std::runtime_error("laser stage: mechanical calibration failed: " + mr.message);

  cl::LaserCalibration cal;
  cal.timing = cl::timing_calibration(tr);
  cal.mechanics = mr.mechanics;
  cl::write_calibration(dir.path("laser_calibration.json"), cal);

  // Before: the nearest-timestamp pairing (with the calibrated mechanics, so that only the
  // timing differs); after: the calibrated pairing.
  const int naive = cl::nearest_timestamp_pairing(cap.log);
  cl::LaserCalibration before = cal;
  before.timing->pairing_offset_scans = naive;
  const double tau_err = (naive - cap.truth.pairing_offset_scans) / cap.truth.mirror_hz;
  t0 = std::chrono::steady_clock::now();
  const cloud::PointCloud after_c = cl::generate_points(cap.log, cal);
  const double t_points = seconds_since(t0);
  const cloud::PointCloud before_c = cl::generate_points(cap.log, before);
  const cl::ErrorBand all{0, 100, true};
  const cl::PointErrorStats eb = cl::point_errors(before_c, cap, all, tau_err, &opt.nodder);
  const cl::PointErrorStats ea = cl::point_errors(after_c, cap, all);
  cloud::write_ply(dir.path("laser_cloud.ply"), after_c);

  common::write_file_atomically(dir.path("laser_area_curve.svg"), area_curve_svg(tr));
  PointRenderOptions view;
  shared_extent(before_c.points, after_c.points, view);
  common::write_file_atomically(dir.path("laser_cloud_before.png"),
                                render_points_png(before_c.points, view));
  common::write_file_atomically(dir.path("laser_cloud_after.png"),
                                render_points_png(after_c.points, view));
  PointRenderOptions side;
  side.view_dir = cloud::Vec3(-1, 0, 0);  // from the left: forward to the right, up is up
  side.splat = 1;
  const auto sb = slice(before_c, 0.15), sa = slice(after_c, 0.15);
  shared_extent(sb, sa, side);
  common::write_file_atomically(dir.path("laser_slice_before.png"), render_points_png(sb, side));
  common::write_file_atomically(dir.path("laser_slice_after.png"), render_points_png(sa, side));

  out += fmt::format("  pairing  offset[ms]  |signed area| [m^2]\n");
  for (const auto& s : tr.curve)
    out += fmt::format("  {:>7}  {:>+10.2f}  {:>19.4f}{}\n", s.pairing_offset_scans,
                       s.offset_s * 1e3, std::abs(s.signed_area_m2),
                       s.pairing_offset_scans == tr.pairing_offset_scans ? "  <- minimum" : "");
  out += fmt::format(
      "temporal calibration ({:.1f} ms): pairing {} ({}), offset {:+.3f} ms (truth {:+.3f})\n",
      t_timing * 1e3, tr.pairing_offset_scans,
      tr.pairing_offset_scans == cap.truth.pairing_offset_scans ? "correct" : "WRONG",
      tr.offset_s * 1e3, cap.truth.timing_offset_s * 1e3);
  out += fmt::format(
      "mechanical calibration ({:.2f} s): gamma {:.3f} / {:.3f} deg (truth {:.3f} / {:.3f}), "
      "Delta error {:+.4f} deg\n",
      t_mech, mr.mechanics.gamma_min_deg, mr.mechanics.gamma_max_deg, cap.truth.gamma_min_deg,
      cap.truth.gamma_max_deg,
      (mr.mechanics.gamma_max_deg - mr.mechanics.gamma_min_deg) -
          (cap.truth.gamma_max_deg - cap.truth.gamma_min_deg));
  out += fmt::format(
      "  cloud                         RMS error vs truth   predicted r sin(theta) sin(tau "
      "dgamma/dt)\n");
  out += fmt::format("  nearest-timestamp ({:+.1f} ms)  {:>12.1f} mm   {:>12.1f} mm\n",
                     tau_err * 1e3, eb.rms_m * 1e3, eb.predicted_axis_rms_m * 1e3);
  out +=
      fmt::format("  calibrated                    {:>12.1f} mm   (range noise alone {:.1f} mm)\n",
                  ea.rms_m * 1e3, ea.range_noise_rms_m * 1e3);
  out += fmt::format("  {} points in {:.1f} ms ({:.1f} M/s)\n", after_c.size(), t_points * 1e3,
                     1e-6 * static_cast<double>(after_c.size()) / std::max(t_points, 1e-9));

  json j = {{"true_offset_s", cap.truth.timing_offset_s},
            {"true_pairing", cap.truth.pairing_offset_scans},
            {"pairing", tr.pairing_offset_scans},
            {"offset_s", tr.offset_s},
            {"gamma_min_deg", mr.mechanics.gamma_min_deg},
            {"gamma_max_deg", mr.mechanics.gamma_max_deg},
            {"true_gamma_min_deg", cap.truth.gamma_min_deg},
            {"true_gamma_max_deg", cap.truth.gamma_max_deg},
            {"uncalibrated_timing_error_s", tau_err},
            {"uncalibrated_rms_m", eb.rms_m},
            {"uncalibrated_predicted_rms_m", eb.predicted_axis_rms_m},
            {"calibrated_rms_m", ea.rms_m},
            {"range_noise_rms_m", ea.range_noise_rms_m},
            {"seconds_timing", t_timing},
            {"seconds_mechanics", t_mech},
            {"seconds_points", t_points},
            {"area_curve", json::array()}};
  for (const auto& c : tr.curve)
    j["area_curve"].push_back({{"pairing_offset_scans", c.pairing_offset_scans},
                               {"offset_s", c.offset_s},
                               {"signed_area_m2", c.signed_area_m2},
                               {"points", c.points}});

  if (o.reconstruct) {
    // Stage 3's pipeline on the calibrated cloud: tangent planes, MST orientation seeded
    // and steered by the per-point sensor origins (eq. 2.3), signed distance, marching cubes.
    cloud::ReconstructionOptions ro;  // orientation: kMstViewpoints by default
    t0 = std::chrono::steady_clock::now();
    const cloud::ReconstructionResult rec = cloud::reconstruct_surface(after_c, ro);
    const double t_rec = seconds_since(t0);
    cloud::write_mesh_ply(dir.path("laser_mesh.ply"), rec.mesh);
    RenderOptions mo;
    mo.view_dir = cloud::Vec3(0.35, 1, -0.45);  // from behind the scanner, looking at the wall
    mo.up = cloud::Vec3(0, 0, 1);
    mo.light_dir = cloud::Vec3(0.3, 1, -0.6);
    common::write_file_atomically(dir.path("laser_mesh.png"), render_mesh_png(rec.mesh, mo));
    const cloud::MeshTopology topo = cloud::mesh_topology(rec.mesh);
    out += fmt::format(
        "surface reconstruction of the calibrated cloud: {} triangles, {} components in "
        "{:.1f} s\n",
        rec.mesh.triangle_count(), topo.components, t_rec);
    j["mesh_triangles"] = rec.mesh.triangle_count();
    j["mesh_components"] = topo.components;
    j["seconds_reconstruction"] = t_rec;
  }
  return {out, j, true};
}

}  // namespace chronoscan::experiments
