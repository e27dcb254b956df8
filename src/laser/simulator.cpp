// The simulated nodding laser (thesis ch. 3). See simulator.hpp for the timing model; in
// short, every mirror revolution k starts at t_k = t_0 + k / mirror_hz, the encoder is
// sampled then (sec. 3.2.1: the sync pulse triggers the sampling), the scan's beams are
// measured during the front half of the revolution and each stream reaches the host after
// its own latency plus exponential jitter.
#include "chronoscan/laser/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <tuple>

namespace chronoscan::laser {

namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kTwoPi = 2 * M_PI;
/// Arrivals within one stream are at least this far apart (the host reads them in order).
constexpr double kMinArrivalGap = 1e-6;

bool finite(double x) { return std::isfinite(x); }

/// Revolutions the capture simulates: every one whose earliest possible arrival (zero
/// jitter) in either stream is before the end of logging.
struct Layout {
  double shift = 0;  ///< host-time shift making the earliest logged arrival >= 0
  double start_laser = 0, start_encoder = 0, end = 0;
  double t0 = 0;  ///< start of revolution 0
  std::size_t revolutions = 0;
};

Layout layout(const SimulationOptions& o) {
  const StreamTiming& tm = o.timing;
  const double latency_e = tm.encoder_latency_s;
  const double latency_l = tm.encoder_latency_s + tm.timing_offset_s;
  Layout L;
  // Logging windows (before the shift): laser [0, seconds], encoder [-lead, seconds].
  L.shift = std::max(0.0, tm.encoder_lead_s);
  L.start_laser = L.shift;
  L.start_encoder = L.shift - tm.encoder_lead_s;
  L.end = L.shift + o.seconds;
  // Revolution 0 is the first whose sample could be logged in either stream.
  L.t0 = std::min(L.start_encoder - latency_e, L.start_laser - latency_l);
  const double span = (L.end - L.t0 - std::min(latency_e, latency_l)) * o.scanner.mirror_hz;
  L.revolutions = static_cast<std::size_t>(std::floor(span)) + 1;
  return L;
}

std::string validate_scene(const Scene& s) {
  for (std::size_t i = 0; i < s.planes.size(); ++i) {
    const Plane& p = s.planes[i];
    if (!p.normal.allFinite() || !finite(p.offset) || p.normal.norm() < 1e-12)
      return "scene.planes[" + std::to_string(i) + "] needs a finite, non-zero normal";
  }
  for (std::size_t i = 0; i < s.rectangles.size(); ++i) {
    const Rectangle& r = s.rectangles[i];
    if (!r.corner.allFinite() || !r.edge_u.allFinite() || !r.edge_v.allFinite() ||
        r.edge_u.cross(r.edge_v).norm() < 1e-12)
      return "scene.rectangles[" + std::to_string(i) + "] needs finite, non-parallel edges";
  }
  for (std::size_t i = 0; i < s.polygons.size(); ++i) {
    const std::string problem = polygon_problem(s.polygons[i]);
    if (!problem.empty()) return "scene.polygons[" + std::to_string(i) + "]: " + problem;
  }
  for (std::size_t i = 0; i < s.boxes.size(); ++i) {
    const Box& b = s.boxes[i];
    if (!b.center.allFinite() || !b.half_size.allFinite() || !finite(b.yaw_deg) ||
        !(b.half_size.minCoeff() >= 0))
      return "scene.boxes[" + std::to_string(i) + "] needs finite values, half sizes >= 0";
  }
  for (std::size_t i = 0; i < s.cylinders.size(); ++i) {
    const Cylinder& c = s.cylinders[i];
    if (!finite(c.x) || !finite(c.y) || !finite(c.z_min) || !finite(c.z_max) || !(c.radius > 0) ||
        !finite(c.radius) || !(c.z_min <= c.z_max))
      return "scene.cylinders[" + std::to_string(i) +
             "] needs finite values, radius > 0, z_min <= z_max";
  }
  return {};
}

}  // namespace

// sec. 3.2: "roughly sinusoidal", from gamma_min to gamma_max, with a quick-return warp.
double NodderMotion::elevation_deg(double t_s) const {
  const double phi = t_s / period_s + phase;
  const double u = phi + asymmetry / (2 * kTwoPi) * (1 - std::cos(kTwoPi * phi));
  const double mid = 0.5 * (gamma_min_deg + gamma_max_deg);
  const double amp = 0.5 * (gamma_max_deg - gamma_min_deg);
  return mid - amp * std::cos(kTwoPi * u);
}

double NodderMotion::rate_deg_per_s(double t_s) const {
  const double phi = t_s / period_s + phase;
  const double u = phi + asymmetry / (2 * kTwoPi) * (1 - std::cos(kTwoPi * phi));
  const double du_dt = (1 + 0.5 * asymmetry * std::sin(kTwoPi * phi)) / period_s;
  const double amp = 0.5 * (gamma_max_deg - gamma_min_deg);
  return amp * kTwoPi * std::sin(kTwoPi * u) * du_dt;
}

std::string SimulationOptions::validate() const {
  if (!(seconds > 0) || !finite(seconds)) return "seconds must be positive and finite";
  // Nodder.
  const NodderMotion& n = nodder;
  if (!(n.period_s > 0) || !finite(n.period_s)) return "nodder.period_s must be positive";
  if (!finite(n.gamma_min_deg) || !finite(n.gamma_max_deg) || !(n.gamma_min_deg < n.gamma_max_deg))
    return "nodder.gamma_min_deg must be less than nodder.gamma_max_deg (both finite)";
  if (!(std::abs(n.asymmetry) < 2)) return "nodder.asymmetry must satisfy |asymmetry| < 2";
  if (!finite(n.phase)) return "nodder.phase must be finite";
  if (!finite(n.encoder_v_min) || !finite(n.encoder_v_max) || n.encoder_v_min == n.encoder_v_max)
    return "nodder.encoder_v_min and encoder_v_max must be finite and differ";
  if (!(n.voltage_noise_v >= 0) || !finite(n.voltage_noise_v))
    return "nodder.voltage_noise_v must be >= 0";
  if (!(n.adc_lsb_v >= 0) || !finite(n.adc_lsb_v)) return "nodder.adc_lsb_v must be >= 0";
  // Scanner.
  const ScannerModel& s = scanner;
  if (!(s.mirror_hz > 0) || !finite(s.mirror_hz)) return "scanner.mirror_hz must be positive";
  if (s.mode != AngularMode::kOneDegree && s.mode != AngularMode::kQuarterInterleaved)
    return "scanner.mode is not a known angular mode";
  if (s.range_unit_mm != 1 && s.range_unit_mm != 10) return "scanner.range_unit_mm must be 1 or 10";
  if (!(s.max_range_m > 0) || !finite(s.max_range_m)) return "scanner.max_range_m must be positive";
  if (!(s.range_sigma_m >= 0) || !finite(s.range_sigma_m))
    return "scanner.range_sigma_m must be >= 0";
  if (!(s.beam_width_deg >= 0) || !(s.beam_width_deg < 90))
    return "scanner.beam_width_deg must be in [0, 90)";
  if (!(s.mixed_threshold_m >= 0)) return "scanner.mixed_threshold_m must be >= 0";
  if (!(s.drop_probability >= 0 && s.drop_probability < 1))
    return "scanner.drop_probability must be in [0, 1)";
  // Timing.
  const StreamTiming& t = timing;
  if (!finite(t.timing_offset_s)) return "timing.timing_offset_s must be finite";
  if (!(t.encoder_latency_s >= 0) || !finite(t.encoder_latency_s))
    return "timing.encoder_latency_s must be >= 0";
  // The scan is sent after the mirror's front half (sec. 3.2.1): it cannot arrive before
  // the sweep through 180 degrees has ended.
  if (t.encoder_latency_s + t.timing_offset_s < 0.5 / s.mirror_hz)
    return "timing.encoder_latency_s + timing.timing_offset_s must be >= one sweep (0.5 / "
           "scanner.mirror_hz)";
  if (!(t.laser_jitter_mean_s >= 0) || !finite(t.laser_jitter_mean_s))
    return "timing.laser_jitter_mean_s must be >= 0";
  if (!(t.encoder_jitter_mean_s >= 0) || !finite(t.encoder_jitter_mean_s))
    return "timing.encoder_jitter_mean_s must be >= 0";
  if (!finite(t.encoder_lead_s)) return "timing.encoder_lead_s must be finite";
  // Geometry.
  if (!T_vehicle_nodder.matrix().allFinite()) return "T_vehicle_nodder must be finite";
  const Eigen::Matrix3d R = T_vehicle_nodder.linear();
  if (!(R.transpose() * R).isIdentity(1e-6) || !(R.determinant() > 0))
    return "T_vehicle_nodder must be a rigid transform (orthonormal rotation)";
  if (trajectory) {
    const Trajectory& tr = *trajectory;
    if (tr.empty()) return "trajectory is empty";
    if (tr.times_s.size() != tr.T_world_vehicle.size())
      return "trajectory has different numbers of times and poses";
    for (std::size_t i = 0; i < tr.times_s.size(); ++i) {
      if (!finite(tr.times_s[i]) || (i > 0 && !(tr.times_s[i] > tr.times_s[i - 1])))
        return "trajectory times must be finite and strictly increasing";
    }
  }
  std::string scene_error = validate_scene(scene);
  if (!scene_error.empty()) return scene_error;
  // Scan IDs must not wrap within the log.
  const double revolutions =
      (seconds + std::abs(t.encoder_lead_s) + t.encoder_latency_s + std::abs(t.timing_offset_s)) *
          s.mirror_hz +
      2;
  if (revolutions > 1e8) return "seconds * scanner.mirror_hz is too large (over 1e8 scans)";
  if (static_cast<double>(first_scan_id) + revolutions >
      static_cast<double>(std::numeric_limits<std::uint32_t>::max()))
    return "first_scan_id is too large: scan IDs would wrap within the capture";
  return {};
}

namespace {

/// One beam's return: the range the scanner sees (between two surfaces for a mixed pixel).
struct BeamReturn {
  Vec3 dir;  ///< unit direction, world (or vehicle) frame
  double range = 0;
  bool has = false, mixed = false;
};

// The stages of simulate_capture, with their state. The random draws happen in one fixed
// order (pass 1 per revolution, then pass 2 per beam), so a seed gives one capture.
struct CaptureSimulation {
  const SimulationOptions& options;
  const NodderMotion& nod;
  const ScannerModel& sc;
  const StreamTiming& tm;
  Layout L;
  std::size_t K = 0;  ///< revolutions

  std::mt19937_64 rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  std::exponential_distribution<double> expo{1.0};
  std::uniform_real_distribution<double> uniform{0.0, 1.0};

  // Per revolution: start time, encoder voltage, both arrivals, the scan-loss draw.
  std::vector<double> t_start, voltage, arrive_e, arrive_l, drop_draw;
  std::size_t enc_first = 0, enc_last = 0, scan_first = 0, scan_last = 0;

  SimulatedCapture out;
  std::size_t dropped = 0, mixed_count = 0;
  bool moving = false;
  double unit_m = 0, half_width = 0;

  explicit CaptureSimulation(const SimulationOptions& o)
      : options(o),
        nod(o.nodder),
        sc(o.scanner),
        tm(o.timing),
        L(layout(o)),
        K(L.revolutions),
        rng(o.seed),
        moving(o.trajectory.has_value()),
        unit_m(0.001 * o.scanner.range_unit_mm),
        half_width(0.5 * o.scanner.beam_width_deg * kDegToRad) {}

  void simulate_revolutions();
  std::pair<std::size_t, std::size_t> window(const std::vector<double>& arrive, double start) const;
  void find_windows();
  void write_header();
  void write_encoder();
  void write_scans();
  ScanRecord simulate_scan(std::size_t k);
  Vec3 ray(const Isometry3& T_wn, double cg, double sg, double th) const;
  BeamReturn beam_return(const Isometry3& T_wn, double cg, double sg, double theta);
  void write_poses();
  void write_truth();
};

std::int64_t host_ns(double t) { return static_cast<std::int64_t>(std::llround(t * 1e9)); }

// Pass 1, per revolution in order: the encoder sample and both arrival times (sec. 3.2.1,
// 3.3.2), and whether the scan is lost.
void CaptureSimulation::simulate_revolutions() {
  const double rev_s = 1.0 / sc.mirror_hz;
  const double latency_e = tm.encoder_latency_s;
  const double latency_l = tm.encoder_latency_s + tm.timing_offset_s;
  for (std::vector<double>* v : {&t_start, &voltage, &arrive_e, &arrive_l, &drop_draw})
    v->resize(K);
  const double volts_per_deg =
      (nod.encoder_v_max - nod.encoder_v_min) / (nod.gamma_max_deg - nod.gamma_min_deg);
  for (std::size_t k = 0; k < K; ++k) {
    const double t = L.t0 + static_cast<double>(k) * rev_s;
    t_start[k] = t;
    double v = nod.encoder_v_min + (nod.elevation_deg(t) - nod.gamma_min_deg) * volts_per_deg +
               nod.voltage_noise_v * gauss(rng);
    if (nod.adc_lsb_v > 0) v = std::round(v / nod.adc_lsb_v) * nod.adc_lsb_v;
    voltage[k] = v;
    const double je = tm.encoder_jitter_mean_s * expo(rng);
    const double jl = tm.laser_jitter_mean_s * expo(rng);
    drop_draw[k] = uniform(rng);
    // Both streams arrive in order (sec. 3.3.2).
    arrive_e[k] = t + latency_e + je;
    arrive_l[k] = t + latency_l + jl;
    if (k > 0) {
      arrive_e[k] = std::max(arrive_e[k], arrive_e[k - 1] + kMinArrivalGap);
      arrive_l[k] = std::max(arrive_l[k], arrive_l[k - 1] + kMinArrivalGap);
    }
  }
}

// A logging window; arrivals are increasing, so it is a run of revolutions (K, K if empty).
std::pair<std::size_t, std::size_t> CaptureSimulation::window(const std::vector<double>& arrive,
                                                              double start) const {
  std::size_t first = K, last = K;
  for (std::size_t k = 0; k < K; ++k) {
    if (arrive[k] < start) continue;
    if (arrive[k] > L.end) break;
    if (first == K) first = k;
    last = k;
  }
  return {first, last};
}

void CaptureSimulation::find_windows() {
  std::tie(enc_first, enc_last) = window(arrive_e, L.start_encoder);
  std::tie(scan_first, scan_last) = window(arrive_l, L.start_laser);
}

void CaptureSimulation::write_header() {
  SensorHeader& h = out.log.header;
  h.mirror_hz = sc.mirror_hz;
  h.mode = sc.mode;
  h.max_range_m = sc.max_range_m;
  const Vec3 xyz = options.T_vehicle_nodder.translation();
  const Vec3 rpy = rpy_deg_from_rotation(options.T_vehicle_nodder.linear());
  for (int i = 0; i < 3; ++i) {
    h.mount_xyz_m[i] = xyz[i];
    h.mount_rpy_deg[i] = rpy[i];
  }
  h.description = "simulated nodding laser: scene '" + options.scene.name + "', seed " +
                  std::to_string(options.seed);
}

void CaptureSimulation::write_encoder() {
  if (enc_first >= K) return;
  out.log.encoder.reserve(enc_last - enc_first + 1);
  for (std::size_t k = enc_first; k <= enc_last; ++k)
    out.log.encoder.push_back(EncoderSample{host_ns(arrive_e[k]), voltage[k]});
}

// Pass 2: the logged scans, beam by beam. The first and the last scan of the window are
// never lost, so every lost scan shows as a scan-ID gap in the log (sec. 3.3.2).
void CaptureSimulation::write_scans() {
  if (scan_first >= K) return;
  out.log.scans.reserve(scan_last - scan_first + 1);
  const std::size_t most = (scan_last - scan_first + 1) * 181;
  TruePoints& truth_points = out.points;
  truth_points.scan_id.reserve(most);
  truth_points.beam.reserve(most);
  truth_points.points.reserve(most);
  truth_points.origins.reserve(most);
  truth_points.times_s.reserve(most);
  truth_points.true_range_m.reserve(most);
  truth_points.mixed.reserve(most);
  for (std::size_t k = scan_first; k <= scan_last; ++k) {
    if (k != scan_first && k != scan_last && drop_draw[k] < sc.drop_probability) {
      ++dropped;
      continue;
    }
    out.log.scans.push_back(simulate_scan(k));
  }
}

// One logged scan (revolution k); its returns go to the truth points too.
ScanRecord CaptureSimulation::simulate_scan(std::size_t k) {
  const Isometry3& T_vn = options.T_vehicle_nodder;
  TruePoints& truth_points = out.points;
  ScanRecord rec;
  rec.scan_id = options.first_scan_id + static_cast<std::uint32_t>(k);
  rec.host_time_ns = host_ns(arrive_l[k]);
  rec.mode = sc.mode;
  rec.interleave =
      sc.mode == AngularMode::kQuarterInterleaved ? static_cast<std::uint8_t>(k % 4) : 0;
  rec.range_unit_mm = sc.range_unit_mm;
  const std::size_t beams = expected_beam_count(rec.mode, rec.interleave);
  rec.ranges.assign(beams, kNoReturn);
  for (std::size_t i = 0; i < beams; ++i) {
    const double theta_deg = rec.start_angle_deg() + static_cast<double>(i);
    const double theta = theta_deg * kDegToRad;
    // sec. 3.3.3: the beam is measured part-way through the sweep, and the nodder keeps
    // moving meanwhile.
    const double t = t_start[k] + theta_deg / (360.0 * sc.mirror_hz);
    const double gamma = nod.elevation_deg(t) * kDegToRad;
    const double cg = std::cos(gamma), sg = std::sin(gamma);
    const Isometry3 T_wn = moving ? Isometry3(options.trajectory->at(t) * T_vn) : T_vn;
    const Vec3 origin = T_wn.translation();
    const BeamReturn b = beam_return(T_wn, cg, sg, theta);
    if (!b.has || b.range > sc.max_range_m) continue;
    const double measured = b.range + sc.range_sigma_m * gauss(rng);
    const double units = std::clamp(std::round(measured / unit_m), 1.0, 65535.0);
    rec.ranges[i] = static_cast<std::uint16_t>(units);
    if (b.mixed) ++mixed_count;
    truth_points.scan_id.push_back(rec.scan_id);
    truth_points.beam.push_back(static_cast<std::uint16_t>(i));
    truth_points.points.push_back(origin + b.range * b.dir);
    truth_points.origins.push_back(origin);
    truth_points.times_s.push_back(t);
    truth_points.true_range_m.push_back(b.range);
    truth_points.mixed.push_back(b.mixed ? 1 : 0);
  }
  return rec;
}

// The beam at mirror angle th with the nod at elevation (cos cg, sin sg), in T_wn's frame.
Vec3 CaptureSimulation::ray(const Isometry3& T_wn, double cg, double sg, double th) const {
  const double s = std::sin(th);
  return Vec3(T_wn.linear() * Vec3(std::cos(th), cg * s, sg * s));
}

BeamReturn CaptureSimulation::beam_return(const Isometry3& T_wn, double cg, double sg,
                                          double theta) {
  const Vec3 origin = T_wn.translation();
  BeamReturn b;
  b.dir = ray(T_wn, cg, sg, theta);
  const std::optional<double> hit = raycast(options.scene, origin, b.dir, sc.max_range_m);
  if (half_width > 0) {
    // Mixed pixels (fig. 4.9): a footprint spanning a depth step returns a range between
    // the surfaces.
    const double r0 = hit.value_or(sc.max_range_m);
    const double r1 =
        raycast(options.scene, origin, ray(T_wn, cg, sg, theta - half_width), sc.max_range_m)
            .value_or(sc.max_range_m);
    const double r2 =
        raycast(options.scene, origin, ray(T_wn, cg, sg, theta + half_width), sc.max_range_m)
            .value_or(sc.max_range_m);
    const double near = std::min({r0, r1, r2}), far = std::max({r0, r1, r2});
    if (far - near > sc.mixed_threshold_m) {
      const double w = uniform(rng);
      b.range = w * near + (1 - w) * far;
      b.has = b.mixed = true;
    }
  }
  if (!b.mixed && hit) {
    b.range = *hit;
    b.has = true;
  }
  return b;
}

void CaptureSimulation::write_poses() {
  out.poses.times_s = t_start;
  out.poses.T_world_vehicle.reserve(K);
  for (std::size_t k = 0; k < K; ++k)
    out.poses.T_world_vehicle.push_back(moving ? options.trajectory->at(t_start[k])
                                               : Isometry3::Identity());
}

void CaptureSimulation::write_truth() {
  SimulationTruth& truth = out.truth;
  truth.timing_offset_s = tm.timing_offset_s;
  if (scan_first < K && enc_first < K)
    truth.pairing_offset_scans =
        static_cast<int>(static_cast<long long>(scan_first) - static_cast<long long>(enc_first));
  truth.first_scan_id =
      scan_first < K ? options.first_scan_id + static_cast<std::uint32_t>(scan_first) : 0;
  truth.gamma_min_deg = nod.gamma_min_deg;
  truth.gamma_max_deg = nod.gamma_max_deg;
  truth.encoder_v_min = nod.encoder_v_min;
  truth.encoder_v_max = nod.encoder_v_max;
  truth.encoder_latency_s = tm.encoder_latency_s;
  truth.mirror_hz = sc.mirror_hz;
  truth.range_sigma_m = sc.range_sigma_m;
  truth.dropped_scans = dropped;
  truth.mixed_returns = mixed_count;
  truth.seed = options.seed;
  truth.scene = options.scene.name;
}

}  // namespace

SimulatedCapture simulate_capture(const SimulationOptions& options) {
  const std::string error = options.validate();
  if (!error.empty()) throw std::invalid_argument("simulate_capture: " + error);
  CaptureSimulation sim(options);
  sim.simulate_revolutions();
  sim.find_windows();
  sim.write_header();
  sim.write_encoder();
  sim.write_scans();
  sim.write_poses();
  sim.write_truth();
  return std::move(sim.out);
}

}  // namespace chronoscan::laser
