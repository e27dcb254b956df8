// A simulated nodding laser (thesis ch. 3): an LMS200-like scanner on a continuously
// nodding cradle, ray cast against a Scene from a stationary or moving platform. It
// produces the raw log exactly as a host would record it -- two streams with their own
// latency and jitter, lost scans, no pairing information -- and, separately, the truth:
// the pairing, the timing offset, the mechanics, the poses and the noise-free points.
//
// Timing model (docs/laser.md, "Simulated timing"). Mirror revolution k starts (its sync
// pulse, mirror at 0 degrees) at t_k = t_0 + k / mirror_hz on the host clock. The encoder is
// sampled at t_k and that sample reaches the host at t_k + encoder_latency + J_e; scan k's
// beam at angle theta is measured at t_k + theta / (360 mirror_hz) and the whole scan
// reaches the host at t_k + encoder_latency + timing_offset + J_l. J_e, J_l >= 0 are
// exponential host jitter (arrivals are kept in order). So timing_offset is the laser
// stream's extra latency over the encoder stream's: the quantity the temporal calibration
// recovers.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chronoscan/laser/nodder.hpp"
#include "chronoscan/laser/raw_log.hpp"
#include "chronoscan/laser/scene.hpp"
#include "chronoscan/laser/trajectory.hpp"

namespace chronoscan::laser {

/// The nod: roughly sinusoidal with a quick return (sec. 3.2). Elevation at time t is
/// gamma_mid - amp cos(2 pi u), u = phi + (asymmetry / 4 pi) (1 - cos(2 pi phi)), phi = t /
/// period + phase: u runs from 0 to 1 over a period but passes 1/2 (the top) early, so the
/// upward stroke is the quicker one (about 0.5 - asymmetry / 2 pi of the period).
/// A period that is a whole number of mirror revolutions (1.2 s = 90 at 75 Hz) samples every
/// nod at the same phases; a real motor does not, and `chronoscan laser simulate` draws the
/// period from 1.2 s +- 2 %.
struct NodderMotion {
  double period_s = 1.2;            ///< s
  double gamma_min_deg = -26;       ///< true lower limit, degrees
  double gamma_max_deg = 44;        ///< true upper limit, degrees
  double asymmetry = 0.15;          ///< quick-return warp, |asymmetry| < 2 (0 = pure sinusoid)
  double phase = 0;                 ///< of the nod at t = 0, in periods
  double encoder_v_min = 0.5;       ///< encoder voltage at gamma_min, volts
  double encoder_v_max = 4.5;       ///< encoder voltage at gamma_max, volts
  double voltage_noise_v = 0.0003;  ///< Gaussian noise on each sample, volts
  double adc_lsb_v = 5.0 / 4096;    ///< ADC quantisation step (12 bits over 5 V); 0 = none

  double elevation_deg(double t_s) const;
  double rate_deg_per_s(double t_s) const;
};

struct ScannerModel {
  double mirror_hz = 75;  ///< revolutions per second: one scan each, 13.33 ms apart
  AngularMode mode = AngularMode::kQuarterInterleaved;
  std::uint8_t range_unit_mm = 1;
  double max_range_m = 32;
  double range_sigma_m = 0.015;     ///< Gaussian range noise
  double beam_width_deg = 0.5;      ///< footprint across which returns mix (fig. 4.9)
  double mixed_threshold_m = 0.3;   ///< a footprint spanning a larger range step is mixed
  double drop_probability = 0.002;  ///< chance that a scan is lost (buffer overflow)
};

struct StreamTiming {
  double timing_offset_s = 0.027;      ///< laser latency minus encoder latency (may be < 0)
  double encoder_latency_s = 0.050;    ///< fixed part of the encoder path's latency; the laser's
                                       ///< (this + timing_offset) must be >= one sweep
  double laser_jitter_mean_s = 0.003;  ///< mean of the laser stream's exponential jitter
  double encoder_jitter_mean_s = 0.002;
  double encoder_lead_s = 0.05;  ///< the encoder stream starts this much before the laser's
                                 ///< (negative: after)
};

struct SimulationOptions {
  Scene scene;
  double seconds = 10;  ///< length of the capture, s
  std::uint64_t seed = 1;
  NodderMotion nodder;
  ScannerModel scanner;
  StreamTiming timing;
  Isometry3 T_vehicle_nodder = Isometry3(Eigen::Translation3d(0, 0, 0.6));
  std::optional<Trajectory> trajectory;  ///< T_world_vehicle(t); none = stationary at identity
  std::uint32_t first_scan_id = 1000;    ///< scan ID of revolution 0

  /// Empty if usable; else a message naming the first bad field.
  std::string validate() const;
};

/// What the log does not say.
struct SimulationTruth {
  double timing_offset_s = 0;
  int pairing_offset_scans = 0;     ///< encoder index paired with the log's first scan
  std::uint32_t first_scan_id = 0;  ///< scan ID of the log's first scan
  double gamma_min_deg = 0, gamma_max_deg = 0;
  double encoder_v_min = 0, encoder_v_max = 0;
  double encoder_latency_s = 0;
  double mirror_hz = 0;
  double range_sigma_m = 0;
  std::size_t dropped_scans = 0;
  std::size_t mixed_returns = 0;
  std::uint64_t seed = 0;
  std::string scene;
};

/// The noise-free counterpart of every logged return, in the output frame (vehicle frame if
/// stationary, else world frame).
struct TruePoints {
  std::vector<std::uint32_t> scan_id;
  std::vector<std::uint16_t> beam;   ///< index into the scan's ranges
  std::vector<Vec3> points;          ///< true position (for a mixed return: the true ray
                                     ///< at the mixed range)
  std::vector<Vec3> origins;         ///< sensor origin (nod axis) at the beam's time
  std::vector<double> times_s;       ///< host-clock time of the measurement
  std::vector<double> true_range_m;  ///< noise-free range logged before quantisation
  std::vector<std::uint8_t> mixed;   ///< 1 if the return mixes two surfaces
};

struct SimulatedCapture {
  RawLog log;
  SimulationTruth truth;
  TruePoints points;
  Trajectory poses;  ///< T_world_vehicle at every revolution start (identity if stationary)
};

/// Throws std::invalid_argument if options.validate() is not empty.
SimulatedCapture simulate_capture(const SimulationOptions& options);

}  // namespace chronoscan::laser
