// Simulated captures from the moving platform (moving_capture.hpp; thesis sec. 4.1).
#include "chronoscan/laser/moving_capture.hpp"

#include <filesystem>
#include <stdexcept>

#include "chronoscan/common/atomic_file.hpp"
#include "chronoscan/laser/odometry.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

// The calibration the simulator used. Its clocks agree with generate_points' without a
// correction: a point's time there is the encoder's jitter-free axis (the lower envelope of
// the arrivals, t_k + encoder_latency) minus encoder_latency, i.e. the simulator's host time
// of the beam, on which the platform's trajectory is sampled.
LaserCalibration true_calibration(const SimulatedCapture& cap) {
  const SimulationTruth& t = cap.truth;
  TimingCalibration timing;
  timing.pairing_offset_scans = t.pairing_offset_scans;
  timing.first_scan_id = t.first_scan_id;
  timing.offset_s = t.timing_offset_s;
  timing.offset_timestamps_s = t.timing_offset_s;
  timing.encoder_latency_s = t.encoder_latency_s;
  timing.capture_fingerprint = capture_fingerprint(cap.log);
  LaserCalibration cal;
  cal.timing = timing;
  cal.mechanics =
      NodderMechanics{t.gamma_min_deg, t.gamma_max_deg, t.encoder_v_min, t.encoder_v_max};
  return cal;
}

MovingCapture simulate_moving_capture(const CaptureSpec& spec, const PlatformSpec& platform) {
  const PlatformSpec defaults;
  PlatformSpec p = platform;
  if (p.seconds == defaults.seconds) p.seconds = spec.seconds;
  if (p.seed == defaults.seed) p.seed = spec.seed;
  // The log may run encoder_lead_s past `seconds` (simulator.hpp's logging windows).
  if (!(p.seconds + p.margin_s >= spec.seconds + std::max(0.0, spec.encoder_lead_s)))
    throw std::invalid_argument(
        "PlatformSpec.seconds + margin_s must cover the capture (CaptureSpec.seconds + "
        "encoder_lead_s)");
  CaptureSpec s = spec;
  s.trajectory.clear();
  s.speed_mps = 0;
  MovingCapture m;
  m.platform = simulate_platform(p);
  m.options = simulation_options(s);
  m.options.trajectory = m.platform.truth;
  m.capture = simulate_capture(m.options);
  m.calibration = true_calibration(m.capture);
  m.calibration.T_vehicle_nodder = m.options.T_vehicle_nodder;
  return m;
}

// write_capture() into a directory inside our own staging directory, its files moved up,
// then the platform's files beside them: the whole of DIR appears at once or not at all.
void write_moving_capture(const std::string& out, const MovingCapture& m, const CaptureSpec& spec) {
  namespace fs = std::filesystem;
  try {
    common::StagedDirectory dir(out);
    const std::string inner = dir.path("capture");
    write_capture(inner, m.capture, m.options, spec);
    for (const fs::directory_entry& e : fs::directory_iterator(inner))
      fs::rename(e.path(), dir.path(e.path().filename().string()));
    fs::remove(inner);
    common::write_file_atomically(dir.path("odometry.csv"),
                                  format_odometry_csv(m.platform.odometry));
    common::write_file_atomically(dir.path("truth_trajectory.csv"),
                                  format_trajectory_csv(m.platform.truth));
    common::write_file_atomically(dir.path("truth_calibration.json"),
                                  format_calibration_json(m.calibration));
    dir.commit();
  } catch (const std::exception& e) {
    throw std::runtime_error(out + ": " + e.what());
  }
}

}  // namespace chronoscan::laser
