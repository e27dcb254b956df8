// `chronoscan laser evaluate-correction` (issue 16): seeded simulated runs with truth, each
// corrected by every method on the same prepared input (thesis sec. 4.1.1's half-nod
// sub-clouds) and scored against the truth (correction_scoring.cpp). Runs go in parallel;
// each run is single-threaded inside.
#include "chronoscan/experiments/correction_evaluation.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>

#include "chronoscan/common/parallel.hpp"
#include "chronoscan/laser/moving_capture.hpp"

namespace chronoscan::experiments {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool is_icp_method(const std::string& name) { return parse_icp_method(name).has_value(); }

// A uniform draw in [0, 1) from a seed (splitmix64), for the run's length.
double unit_draw(std::uint64_t seed) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// The peer executable, or why there is none.
struct PeerLookup {
  std::string path;
  std::string problem;  ///< when path is empty
};

PeerLookup find_peer(const CorrectionEvaluationOptions& o) {
  PeerLookup p;
  if (std::none_of(o.methods.begin(), o.methods.end(), is_icp_method)) return p;
  try {
    p.path = find_icp_peer_executable(o.icp_peer);
  } catch (const std::exception& e) {
    p.problem = e.what();
    return p;
  }
  if (p.path.empty())
    p.problem = "the ICP peer chronoscan-icp-peers was not built (Open3D not found)";
  return p;
}

MethodScore failed(const std::string& name, const std::string& message) {
  MethodScore m;
  m.method = name;
  m.ok = false;
  m.message = message;
  m.roll_rms_deg = m.pitch_rms_deg = m.yaw_final_abs_deg = NAN;
  m.surface_rms_m = m.point_rms_m = NAN;
  return m;
}

// One run: simulate, prepare once, correct with every method, score.
struct RunStage {
  const CorrectionEvaluationOptions& o;
  const PeerLookup& peer;
  RunScore score;
  laser::MovingCapture sim;
  laser::MotionInput input;
  laser::Trajectory odometry_trajectory;
  SurfaceTruth surface;

  RunStage(const CorrectionEvaluationOptions& options, const PeerLookup& p, std::size_t i)
      : o(options), peer(p) {
    score.seed = o.seed + i;
    score.speed_mps = o.speed_mps;
    score.seconds = o.seconds;
    if (o.seconds_max > o.seconds)
      score.seconds = o.seconds + unit_draw(score.seed) * (o.seconds_max - o.seconds);
  }

  void simulate() {
    laser::CaptureSpec spec = o.capture;
    spec.scene = o.scene;
    spec.seconds = score.seconds;
    spec.seed = score.seed;
    laser::PlatformSpec platform = o.platform;
    platform.seconds = score.seconds;
    platform.speed_mps = o.speed_mps;
    platform.seed = score.seed;
    sim = laser::simulate_moving_capture(spec, platform);
  }

  void prepare() {
    laser::PointOptions points = o.planes.points;
    points.threads = 1;
    points.per_point_ids = true;
    input =
        laser::prepare_motion_input(sim.capture.log, sim.calibration, points, o.planes.subclouds);
    score.points = input.vehicle.size();
    score.subclouds = input.subclouds.size();
    odometry_trajectory = laser::odometry_trajectory(sim.platform.odometry);
    surface =
        surface_truth(input.vehicle, sim.capture.points, sim.options.scene, o.max_surface_range_m);
    const SurfaceScore truth =
        score_surface(laser::reproject(input.vehicle, sim.platform.truth, 1), surface);
    score.truth_surface_rms_m = truth.surface_rms_m;
    score.truth_point_rms_m = truth.point_rms_m;
  }

  // The method's trajectory (and its own time and warnings in `m`); throws on failure. The
  // vertical-plane methods also hand back the cloud they re-projected with it (`after`),
  // so that it is not re-projected again for scoring.
  laser::Trajectory correct(MethodScore& m, std::optional<cloud::PointCloud>& after) {
    const auto t0 = std::chrono::steady_clock::now();
    if (m.method == "odometry") {
      m.seconds = seconds_since(t0);
      return odometry_trajectory;
    }
    if (m.method == "planes" || m.method == "planes-thesis") {
      laser::CorrectionOptions c =
          m.method == "planes" ? o.planes : laser::thesis_correction_options();
      c.threads = 1;
      c.points.threads = 1;
      laser::CorrectionResult r = laser::correct_motion(input, sim.platform.odometry, c);
      m.seconds = seconds_since(t0);
      m.warnings = std::move(r.warnings);
      after = std::move(r.after);
      return std::move(r.corrected);
    }
    const std::optional<IcpMethod> icp = parse_icp_method(m.method);
    if (!icp) throw std::invalid_argument("unknown method " + m.method);
    if (peer.path.empty()) throw std::runtime_error(peer.problem);
    IcpOptions io = *icp == IcpMethod::kPointToPlane ? o.icp_point_to_plane : o.icp_gicp;
    io.method = *icp;
    if (io.threads == 0) io.threads = 1;  // runs go in parallel
    IcpCorrection r = icp_correct(input, sim.platform.odometry, peer.path, io);
    m.seconds = r.seconds;
    return std::move(r.corrected);
  }

  MethodScore run_method(const std::string& name) {
    MethodScore m;
    m.method = name;
    try {
      std::optional<cloud::PointCloud> after;
      const laser::Trajectory estimate = correct(m, after);
      const MethodScore attitude = score_trajectory(estimate, sim.platform.truth, score.seconds);
      m.roll_rms_deg = attitude.roll_rms_deg;
      m.pitch_rms_deg = attitude.pitch_rms_deg;
      m.yaw_final_abs_deg = attitude.yaw_final_abs_deg;
      if (!after) after = laser::reproject(input.vehicle, estimate, 1);
      const SurfaceScore s = score_surface(*after, surface);
      m.surface_rms_m = s.surface_rms_m;
      m.point_rms_m = s.point_rms_m;
    } catch (const std::exception& e) {
      const double seconds = m.seconds;
      m = failed(name, e.what());
      m.seconds = seconds;
    }
    return m;
  }

  RunScore run() {
    try {
      simulate();
      prepare();
    } catch (const std::exception& e) {  // data-dependent: every method fails this run
      for (const std::string& name : o.methods)
        score.methods.push_back(failed(name, std::string("run: ") + e.what()));
      return std::move(score);
    }
    for (const std::string& name : o.methods) score.methods.push_back(run_method(name));
    return std::move(score);
  }
};

MethodSummary summarise(const std::vector<RunScore>& runs, const std::string& name, std::size_t k) {
  MethodSummary s;
  s.method = name;
  std::vector<double> roll, pitch, yaw, surface, point, secs;
  for (const RunScore& r : runs) {
    const MethodScore& m = r.methods[k];
    if (!m.ok) {
      ++s.runs_failed;
      continue;
    }
    ++s.runs_ok;
    s.runs_with_warnings += !m.warnings.empty();
    roll.push_back(m.roll_rms_deg);
    pitch.push_back(m.pitch_rms_deg);
    yaw.push_back(m.yaw_final_abs_deg);
    if (std::isfinite(m.surface_rms_m)) surface.push_back(m.surface_rms_m);
    if (std::isfinite(m.point_rms_m)) point.push_back(m.point_rms_m);
    secs.push_back(m.seconds);
  }
  s.roll_rms_deg = quantiles(roll);
  s.pitch_rms_deg = quantiles(pitch);
  s.yaw_final_abs_deg = quantiles(yaw);
  s.surface_rms_m = quantiles(surface);
  s.point_rms_m = quantiles(point);
  s.seconds = quantiles(secs);
  return s;
}

void add_reductions(std::vector<MethodSummary>& methods) {
  const MethodSummary* odo = nullptr;
  for (const MethodSummary& m : methods)
    if (m.method == "odometry") odo = &m;
  for (MethodSummary& m : methods) {
    const auto reduction = [odo](const Quantiles& q, const Quantiles MethodSummary::*field) {
      return odo ? 1 - q.p50 / (odo->*field).p50 : NAN;
    };
    m.roll_reduction = reduction(m.roll_rms_deg, &MethodSummary::roll_rms_deg);
    m.pitch_reduction = reduction(m.pitch_rms_deg, &MethodSummary::pitch_rms_deg);
    m.yaw_reduction = reduction(m.yaw_final_abs_deg, &MethodSummary::yaw_final_abs_deg);
  }
}

}  // namespace

CorrectionEvaluation evaluate_correction(const CorrectionEvaluationOptions& options,
                                         common::LogSink* log) {
  if (std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  const auto t0 = std::chrono::steady_clock::now();
  CorrectionEvaluation ev;
  ev.options = options;
  const PeerLookup peer = find_peer(options);
  ev.icp_available = !peer.path.empty();
  ev.icp_peer = peer.path;
  if (!peer.problem.empty())
    common::note(log, "evaluate-correction: ICP methods not run: " + peer.problem);
  ev.runs.resize(options.runs);
  std::mutex log_mutex;
  std::size_t done = 0;
  common::progress(log, "runs", 0, options.runs);
  common::parallel_for(
      options.runs,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          ev.runs[i] = RunStage(options, peer, i).run();
          const std::lock_guard<std::mutex> lock(log_mutex);
          common::progress(log, "runs", ++done, options.runs);
        }
      },
      static_cast<unsigned>(options.threads), 1);
  std::vector<double> truth_surface, truth_point;
  for (const RunScore& r : ev.runs) {
    if (std::isfinite(r.truth_surface_rms_m)) truth_surface.push_back(r.truth_surface_rms_m);
    if (std::isfinite(r.truth_point_rms_m)) truth_point.push_back(r.truth_point_rms_m);
  }
  ev.truth_surface_rms_m = quantiles(truth_surface);
  ev.truth_point_rms_m = quantiles(truth_point);
  for (std::size_t k = 0; k < options.methods.size(); ++k)
    ev.methods.push_back(summarise(ev.runs, options.methods[k], k));
  add_reductions(ev.methods);
  ev.seconds = seconds_since(t0);
  return ev;
}

}  // namespace chronoscan::experiments
