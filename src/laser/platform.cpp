// The simulated skid-steer platform (platform.hpp; thesis sec. 4.1, fig. 4.1): commanded
// (v, omega) segments with smooth ramps, yaw slip, roll and pitch, and the wheel odometry.
//
// The run is integrated on a fine grid t_i = i h (h <= 1 ms, every truth sample a node) from
// before -margin to after seconds + margin: the true heading integrates the true yaw rate
// (1 - s) omega_wheel + r, the position the wheel speed along the true heading. The odometry
// samples the wheels at its own times, adds its errors and integrates them by itself. Both
// are then moved (a rotation about +z and a translation) so that at t = 0 they stand at the
// origin heading along world +y.
#include "chronoscan/laser/platform.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "platform_motion.hpp"

namespace chronoscan::laser {
namespace {

using detail::CommandProfile;
using detail::PlanarState;
using detail::stream_seed;

constexpr double kDeg = M_PI / 180;
/// Integration steps at most this long, s.
constexpr double kMaxStep_s = 1e-3;

/// An Ornstein-Uhlenbeck process with the given mean, stationary standard deviation and
/// correlation time, sampled exactly on the nodes (step h), started from its stationary law.
std::vector<double> ou_process(std::size_t n, double h, double mean, double sigma, double tau,
                               std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double a = std::exp(-h / tau), b = sigma * std::sqrt(1 - a * a);
  std::vector<double> x(n);
  double v = mean + sigma * gauss(rng);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = v;
    v = mean + a * (v - mean) + b * gauss(rng);
  }
  return x;
}

/// Static tilt plus two sinusoids (platform.hpp), degrees.
struct TiltAxis {
  double offset_deg = 0;
  double amplitude_deg[2] = {0, 0}, hz[2] = {0, 0}, phase_rad[2] = {0, 0};

  TiltAxis(const PlatformSpec& s, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    offset_deg = s.tilt_offset_deg * (2 * u(rng) - 1);
    for (int k = 0; k < 2; ++k) {
      amplitude_deg[k] = s.tilt_amplitude_deg * (0.5 + 0.5 * u(rng));
      hz[k] = s.tilt_min_hz + (s.tilt_max_hz - s.tilt_min_hz) * u(rng);
      phase_rad[k] = 2 * M_PI * u(rng);
    }
  }
  double deg(double t) const {
    double a = offset_deg;
    for (int k = 0; k < 2; ++k)
      a += amplitude_deg[k] * std::sin(2 * M_PI * hz[k] * t + phase_rad[k]);
    return a;
  }
};

/// The rigid planar motion taking `at` to the origin with heading pi / 2.
struct Anchor {
  double x0 = 0, y0 = 0, turn = 0, c = 1, s = 0;
  explicit Anchor(const PlanarState& at)
      : x0(at.x), y0(at.y), turn(0.5 * M_PI - at.theta), c(std::cos(turn)), s(std::sin(turn)) {}
  PlanarState operator()(const PlanarState& p) const {
    const double dx = p.x - x0, dy = p.y - y0;
    return {c * dx - s * dy, s * dx + c * dy, p.theta + turn};
  }
};

// The stages of simulate_platform, with their state.
struct PlatformSimulation {
  const PlatformSpec& spec;
  int per_truth = 1;  ///< fine steps per truth sample
  double h = 0;       ///< fine step, s
  long i_begin = 0;   ///< first node index (t = i h), <= 0
  std::size_t n = 0;  ///< nodes
  std::vector<double> slip_fraction, slip_rate_rad_s;
  std::vector<PlanarState> truth_state;  ///< per node, before anchoring
  std::vector<double> wheel_omega;       ///< per node, rad/s
  CommandProfile profile;
  PlatformRun out;

  explicit PlatformSimulation(const PlatformSpec& s) : spec(s), profile(s) {}

  double t(std::size_t node) const {
    return static_cast<double>(i_begin + static_cast<long>(node)) * h;
  }
  /// Skid-steer slip on gravel: (1 - s) x the wheels' yaw rate + r, at node i.
  double true_yaw_rate(std::size_t i, double wheel_rad_s) const {
    return (1 - std::clamp(slip_fraction[i], 0.0, 0.95)) * wheel_rad_s + slip_rate_rad_s[i];
  }
  void layout();
  void draw_slip();
  void integrate_truth();
  void sample_truth();
  void simulate_odometry();
};

void PlatformSimulation::layout() {
  per_truth = std::max(1, static_cast<int>(std::ceil(1.0 / (spec.truth_hz * kMaxStep_s) - 1e-9)));
  h = 1.0 / (spec.truth_hz * per_truth);
  const double pad = 1.0 / spec.truth_hz + 1.0 / spec.odometry_hz + 2 * h;
  i_begin = static_cast<long>(std::floor((-spec.margin_s - pad) / h));
  const long i_end = static_cast<long>(std::ceil((spec.seconds + spec.margin_s + pad) / h));
  n = static_cast<std::size_t>(i_end - i_begin + 1);
}

void PlatformSimulation::draw_slip() {
  std::mt19937_64 rng(stream_seed(spec.seed, 1));
  slip_fraction = ou_process(n, h, spec.slip_fraction_mean, spec.slip_fraction_sigma,
                             spec.slip_correlation_s, rng);
  slip_rate_rad_s =
      ou_process(n, h, 0.0, spec.slip_rate_sigma_deg_s * kDeg, spec.slip_correlation_s, rng);
}

// The true motion: heading from the true yaw rate, position from the wheel speed along it
// (trapezoidal rule on both, the position at the step's mean heading).
void PlatformSimulation::integrate_truth() {
  truth_state.resize(n);
  wheel_omega.resize(n);
  const std::size_t origin = static_cast<std::size_t>(-i_begin);
  PlanarState p{0, 0, 0.5 * M_PI};
  profile.start(t(0), p);
  detail::Command c0 = profile.at(t(0));
  for (std::size_t i = 0; i < n; ++i) {
    truth_state[i] = p;
    wheel_omega[i] = c0.omega_rad_s;
    if (i == origin) profile.set_origin(p);
    if (i + 1 == n) break;
    profile.update(t(i), p, c0.v_mps);
    const detail::Command c1 = profile.at(t(i + 1));
    const double dtheta =
        0.5 * h * (true_yaw_rate(i, c0.omega_rad_s) + true_yaw_rate(i + 1, c1.omega_rad_s));
    const double v = 0.5 * (c0.v_mps + c1.v_mps);
    const double mid = p.theta + 0.5 * dtheta;
    p = {p.x + h * v * std::cos(mid), p.y + h * v * std::sin(mid), p.theta + dtheta};
    c0 = c1;
  }
}

// Every per_truth-th node from before -margin to after seconds + margin (t = 0 among them):
// R = Rz(heading - 90 deg) Ry(pitch) Rx(roll), z = 0.
void PlatformSimulation::sample_truth() {
  std::mt19937_64 rng(stream_seed(spec.seed, 2));
  const TiltAxis roll(spec, rng), pitch(spec, rng);
  const std::size_t origin = static_cast<std::size_t>(-i_begin);
  const Anchor anchor(truth_state[origin]);
  const long k0 = -static_cast<long>(std::ceil(spec.margin_s * spec.truth_hz - 1e-9));
  const long k1 =
      static_cast<long>(std::ceil((spec.seconds + spec.margin_s) * spec.truth_hz - 1e-9));
  Trajectory& tr = out.truth;
  for (long k = k0; k <= k1; ++k) {
    const std::size_t i = static_cast<std::size_t>(k * per_truth - i_begin);
    const double ti = static_cast<double>(k) / spec.truth_hz;
    const PlanarState p = anchor(truth_state[i]);
    Isometry3 T = pose_from_xyz_rpy(Vec3(p.x, p.y, 0),
                                    Vec3(roll.deg(ti), pitch.deg(ti), p.theta / kDeg - 90));
    tr.times_s.push_back(ti);
    tr.T_world_vehicle.push_back(T);
    const double omega = wheel_omega[i];
    out.yaw_slip_rate_rad_s.push_back(true_yaw_rate(i, omega) - omega);
  }
}

// The robot's own log: the wheels at its own times (a random phase), with the wheel radius'
// scale error and per-sample noise, integrated by the trapezoidal rule; it knows nothing of
// slip, roll or pitch.
void PlatformSimulation::simulate_odometry() {
  std::mt19937_64 rng(stream_seed(spec.seed, 3));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double phase = u(rng);
  const double scale = 1 + spec.speed_scale_error * (2 * u(rng) - 1);
  const double hz = spec.odometry_hz;
  const long j0 = static_cast<long>(std::floor(-spec.margin_s * hz - phase));
  const long j1 = static_cast<long>(std::ceil((spec.seconds + spec.margin_s) * hz - phase));
  std::vector<OdometrySample>& s = out.odometry.samples;
  s.reserve(static_cast<std::size_t>(j1 - j0 + 1));
  for (long j = j0; j <= j1; ++j) {
    OdometrySample o;
    o.t_s = (static_cast<double>(j) + phase) / hz;
    const detail::Command c = profile.at(o.t_s);
    o.v_mps = c.v_mps * scale * (1 + spec.speed_noise * gauss(rng));
    o.omega_rad_s = c.omega_rad_s * scale + spec.omega_noise_deg_s * kDeg * gauss(rng);
    if (!s.empty()) {
      const OdometrySample& a = s.back();
      const double dt = o.t_s - a.t_s;
      const double dtheta = 0.5 * dt * (a.omega_rad_s + o.omega_rad_s);
      const double v = 0.5 * (a.v_mps + o.v_mps), mid = a.yaw_rad + 0.5 * dtheta;
      o.x_m = a.x_m + dt * v * std::cos(mid);
      o.y_m = a.y_m + dt * v * std::sin(mid);
      o.yaw_rad = a.yaw_rad + dtheta;
    } else {
      o.yaw_rad = 0.5 * M_PI;
    }
    s.push_back(o);
  }
  // The pose at t = 0, interpolated linearly between the samples around it (the rigid
  // motion commutes with that interpolation, so the anchored odometry is exact there).
  std::size_t k = 0;
  while (k + 2 < s.size() && s[k + 1].t_s <= 0) ++k;
  const double w = (0 - s[k].t_s) / (s[k + 1].t_s - s[k].t_s);
  const Anchor anchor(PlanarState{s[k].x_m + w * (s[k + 1].x_m - s[k].x_m),
                                  s[k].y_m + w * (s[k + 1].y_m - s[k].y_m),
                                  s[k].yaw_rad + w * (s[k + 1].yaw_rad - s[k].yaw_rad)});
  for (OdometrySample& o : s) {
    const PlanarState p = anchor(PlanarState{o.x_m, o.y_m, o.yaw_rad});
    o.x_m = p.x;
    o.y_m = p.y;
    o.yaw_rad = p.theta;
  }
}

bool finite_in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

std::string PlatformSpec::validate() const {
  if (!finite_in(seconds, 0, 1e4) || !(seconds > 0))
    return "PlatformSpec.seconds must be in (0, 1e4]";
  if (!finite_in(margin_s, 0, 100)) return "PlatformSpec.margin_s must be in [0, 100]";
  if (!finite_in(speed_mps, 0, 10) || !(speed_mps > 0))
    return "PlatformSpec.speed_mps must be in (0, 10]";
  if (!finite_in(mean_segment_s, 1, 1e4)) return "PlatformSpec.mean_segment_s must be in [1, 1e4]";
  if (!finite_in(turn_rate_deg_s, 0, 360) || !(turn_rate_deg_s > 0))
    return "PlatformSpec.turn_rate_deg_s must be in (0, 360]";
  if (!finite_in(reverse_probability, 0, 1))
    return "PlatformSpec.reverse_probability must be in [0, 1]";
  if (!finite_in(arena_radius_m, 0, 1e6) || !(arena_radius_m > 0))
    return "PlatformSpec.arena_radius_m must be positive";
  if (!finite_in(slip_fraction_mean, 0, 0.9))
    return "PlatformSpec.slip_fraction_mean must be in [0, 0.9]";
  if (!finite_in(slip_fraction_sigma, 0, 0.5))
    return "PlatformSpec.slip_fraction_sigma must be in [0, 0.5]";
  if (!finite_in(slip_rate_sigma_deg_s, 0, 90))
    return "PlatformSpec.slip_rate_sigma_deg_s must be in [0, 90]";
  if (!finite_in(slip_correlation_s, 0, 1e4) || !(slip_correlation_s > 0))
    return "PlatformSpec.slip_correlation_s must be positive";
  if (!finite_in(tilt_offset_deg, 0, 30)) return "PlatformSpec.tilt_offset_deg must be in [0, 30]";
  if (!finite_in(tilt_amplitude_deg, 0, 20))
    return "PlatformSpec.tilt_amplitude_deg must be in [0, 20]";
  if (!finite_in(tilt_min_hz, 0, 100) || !(tilt_min_hz > 0))
    return "PlatformSpec.tilt_min_hz must be in (0, 100]";
  if (!finite_in(tilt_max_hz, tilt_min_hz, 100))
    return "PlatformSpec.tilt_max_hz must be in [tilt_min_hz, 100]";
  if (!finite_in(odometry_hz, 0, 1e4) || !(odometry_hz > 0))
    return "PlatformSpec.odometry_hz must be in (0, 1e4]";
  if (!finite_in(speed_noise, 0, 1)) return "PlatformSpec.speed_noise must be in [0, 1]";
  if (!finite_in(speed_scale_error, 0, 0.5))
    return "PlatformSpec.speed_scale_error must be in [0, 0.5]";
  if (!finite_in(omega_noise_deg_s, 0, 90))
    return "PlatformSpec.omega_noise_deg_s must be in [0, 90]";
  if (!finite_in(truth_hz, 0, 1e4) || !(truth_hz > 0))
    return "PlatformSpec.truth_hz must be in (0, 1e4]";
  const double span = seconds + 2 * margin_s + 2;
  if (span * std::max(truth_hz, 1 / kMaxStep_s) > 2e7 || span * odometry_hz > 2e7)
    return "PlatformSpec.seconds + 2 margin_s is too long for truth_hz / odometry_hz (over 2e7 "
           "samples)";
  return {};
}

PlatformRun simulate_platform(const PlatformSpec& spec) {
  if (const std::string m = spec.validate(); !m.empty()) throw std::invalid_argument(m);
  PlatformSimulation sim(spec);
  sim.layout();
  sim.draw_slip();
  sim.integrate_truth();
  sim.sample_truth();
  sim.simulate_odometry();
  return std::move(sim.out);
}

}  // namespace chronoscan::laser
