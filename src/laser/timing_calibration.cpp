// Temporal calibration, thesis sec. 3.3.2: eqs. (3.1)-(3.2), Algorithm 1, and a continuous
// refinement of the offset (docs/laser.md, "Temporal calibration").
#include "chronoscan/laser/timing_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace chronoscan::laser {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

// Algorithm 1, sec. 3.3.2 (signed: the sign tells which way the curve is traversed).
double signed_curve_area(const std::vector<double>& y, const std::vector<double>& z) {
  double a = 0;
  const std::size_t n = std::min(y.size(), z.size());
  for (std::size_t i = 1; i < n; ++i) a += (z[i] - z[i - 1]) * 0.5 * (y[i] + y[i - 1]);
  return a;
}

TimingCalibration timing_calibration(const TimingCalibrationResult& r, double encoder_latency_s) {
  TimingCalibration t;
  t.pairing_offset_scans = r.pairing_offset_scans;
  t.first_scan_id = r.first_scan_id;
  t.offset_s = r.offset_s;
  t.offset_timestamps_s = r.offset_timestamps_s;
  t.encoder_latency_s = encoder_latency_s;
  t.capture_fingerprint = r.capture_fingerprint;
  return t;
}

int nearest_timestamp_pairing(const RawLog& log) {
  if (log.scans.empty() || log.encoder.empty())
    throw std::invalid_argument("nearest_timestamp_pairing: needs scans and encoder samples");
  std::vector<int> offs;
  offs.reserve(log.scans.size());
  for (const ScanRecord& sc : log.scans) {
    auto it =
        std::lower_bound(log.encoder.begin(), log.encoder.end(), sc.host_time_ns,
                         [](const EncoderSample& e, std::int64_t v) { return e.host_time_ns < v; });
    std::size_t j = static_cast<std::size_t>(it - log.encoder.begin());
    if (j == log.encoder.size()) --j;
    if (j > 0 && sc.host_time_ns - log.encoder[j - 1].host_time_ns <
                     log.encoder[j].host_time_ns - sc.host_time_ns)
      --j;
    offs.push_back(static_cast<int>(j) - static_cast<int>(sc.scan_id - log.scans.front().scan_id));
  }
  std::nth_element(offs.begin(), offs.begin() + static_cast<long>(offs.size() / 2), offs.end());
  return offs[offs.size() / 2];
}

namespace {

struct CurveContext {
  const std::vector<StripeSample>* stripe = nullptr;
  const std::vector<double>* elev_deg = nullptr;
  double k_first = 0, k_last = 0;  // the whole-period window, encoder indices
};

// Eq. (3.2) for the elevations looked up at fractional encoder index k_of(sample); only
// samples whose index at `k_of` lies in the window take part, unless `members` fixes them.
template <class KOf>
double area_for(const CurveContext& c, KOf k_of, std::size_t* points,
                std::vector<std::size_t>* members_out, const std::vector<std::size_t>* members) {
  std::vector<double> y, z;
  const auto& st = *c.stripe;
  auto add = [&](std::size_t i) {
    const StripeSample& s = st[i];
    const double g = interpolate_elevation(*c.elev_deg, k_of(s)) * kDeg;
    const double h = s.range_m * std::sin(s.theta_rad);
    y.push_back(h * std::cos(g));
    z.push_back(h * std::sin(g));
  };
  if (members) {
    y.reserve(members->size());
    z.reserve(members->size());
    for (std::size_t i : *members) add(i);
  } else {
    for (std::size_t i = 0; i < st.size(); ++i) {
      const double k = k_of(st[i]);
      if (k < c.k_first || k > c.k_last) continue;
      add(i);
      if (members_out) members_out->push_back(i);
    }
  }
  if (points) *points = y.size();
  return signed_curve_area(y, z);
}

}  // namespace

std::string TimingCalibrationOptions::validate() const {
  if (!(max_offset_s > 0)) return "max_offset_s must be > 0";
  if (min_nod_periods < 1) return "min_nod_periods must be >= 1";
  if (!(refine_tolerance_s > 0)) return "refine_tolerance_s must be > 0";
  if (!(consistency_cap_m > 0)) return "consistency_cap_m must be > 0";
  if (const std::string m = mechanics.validate(); !m.empty()) return "mechanics: " + m;
  return "";
}

namespace {

// The discrete trial pairing p: the elevation of a stripe sample at encoder index
// p + scan * (laser period / encoder period) + fraction.
struct KOfPairing {
  int p;
  double ratio;
  double operator()(const StripeSample& s) const {
    return p + s.scan_number * ratio + s.sweep_fraction;
  }
};

// The continuous offset tau: the elevation is looked up at the beam's time on the encoder's
// axis, laser_axis(n) - tau + fraction * T.
struct KOfOffset {
  const StreamAxis* laser;
  double encoder_intercept_s, T, tau;
  double operator()(const StripeSample& s) const {
    return (laser->at(s.scan_number) - tau - encoder_intercept_s) / T + s.sweep_fraction;
  }
};

// The stages of calibrate_timing, with their state. Each stage returns false (with
// r.message set) when the calibration cannot go on.
struct TimingCalibrationRun {
  const RawLog& log;
  const TimingCalibrationOptions& o;
  TimingCalibrationResult r;

  TimingCalibrationRun(const RawLog& l, const TimingCalibrationOptions& opts) : log(l), o(opts) {}

  TurningPoints tp;
  std::vector<double> elev;  // encoder elevations, deg
  std::vector<StripeSample> stripe;
  double T = 0;  // encoder period, s
  CurveContext ctx;
  // Refinement: the stripe samples on the curve at the discrete optimum, their strokes (the
  // stretches between turning points; -1 before the first turn) and their (y, z).
  std::vector<std::size_t> members;
  std::vector<std::size_t> turns;
  std::vector<int> stroke;
  int n_strokes = 0;
  std::vector<double> y, z;

  bool find_nods();
  bool load_streams();
  bool choose_pairing();
  KOfOffset k_at(double tau) const { return KOfOffset{&r.laser, r.encoder.intercept_s, T, tau}; }
  double area(double tau) const { return area_for(ctx, k_at(tau), nullptr, nullptr, &members); }
  void sample_fine_curve();
  void find_area_root();
  void assign_strokes();
  double consistency(double tau);
  double nearest_opposite_stroke_d2(std::size_t m, const std::vector<std::size_t>& begin,
                                    const std::vector<std::size_t>& end) const;
  void minimise_consistency();
};

// The nod's turning points give a window of whole periods (the curve must be closed).
bool TimingCalibrationRun::find_nods() {
  tp = find_turning_points(log);
  const auto& ext = tp.maxima.size() >= tp.minima.size() ? tp.maxima : tp.minima;
  if (ext.size() < 2 || ext.size() - 1 < static_cast<std::size_t>(o.min_nod_periods)) {
    r.message = "the capture holds " + std::to_string(ext.empty() ? 0 : ext.size() - 1) +
                " complete nod period(s); at least " + std::to_string(o.min_nod_periods) +
                " are needed (capture for longer)";
    return false;
  }
  r.nod_periods = ext.size() - 1;
  r.window_first_sample = ext.front();
  r.window_last_sample = ext.back();
  return true;
}

// The elevations (mechanics from the turning points' voltages), the mid-beam stripe and the
// two streams' time axes.
bool TimingCalibrationRun::load_streams() {
  NodderMechanics mech = o.mechanics;
  if (!tp.min_voltage.empty() && !tp.max_voltage.empty()) {
    double lo = 0, hi = 0;
    for (double v : tp.min_voltage) lo += v;
    for (double v : tp.max_voltage) hi += v;
    mech.encoder_v_min = lo / static_cast<double>(tp.min_voltage.size());
    mech.encoder_v_max = hi / static_cast<double>(tp.max_voltage.size());
  }
  elev = encoder_elevations_deg(log, mech);
  stripe = extract_stripe(log, o.stripe);
  if (stripe.size() < 16) {
    r.message = "only " + std::to_string(stripe.size()) +
                " usable mid-beam returns (the scene ahead is out of range?)";
    return false;
  }
  r.encoder = encoder_axis(log);
  r.laser = scan_axis(log);
  T = r.encoder.period_s;
  if (!(T > 0)) {
    r.message = "the encoder stream's period is not positive";
    return false;
  }
  ctx = CurveContext{&stripe, &elev, static_cast<double>(r.window_first_sample),
                     static_cast<double>(r.window_last_sample)};
  return true;
}

// Discrete trial pairings, those whose implied latency difference is within the bound; the
// one with the smallest |area| (eq. 3.2) wins.
bool TimingCalibrationRun::choose_pairing() {
  const double d0 = r.laser.intercept_s - r.encoder.intercept_s;
  const int p_lo = static_cast<int>(std::ceil((d0 - o.max_offset_s) / T));
  const int p_hi = static_cast<int>(std::floor((d0 + o.max_offset_s) / T));
  if (p_hi < p_lo) {
    r.message = "no pairing is consistent with |offset| <= max_offset_s";
    return false;
  }
  const double ratio = r.laser.period_s / T;
  for (int p = p_hi; p >= p_lo; --p) {  // increasing offset
    AreaSample a;
    a.pairing_offset_scans = p;
    a.offset_s = d0 - p * T;
    a.signed_area_m2 = area_for(ctx, KOfPairing{p, ratio}, &a.points, nullptr, nullptr);
    r.curve.push_back(a);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < r.curve.size(); ++i)
    if (std::abs(r.curve[i].signed_area_m2) < std::abs(r.curve[best].signed_area_m2)) best = i;
  r.best_area_m2 = std::abs(r.curve[best].signed_area_m2);
  r.second_area_m2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < r.curve.size(); ++i)
    if (i != best)
      r.second_area_m2 = std::min(r.second_area_m2, std::abs(r.curve[i].signed_area_m2));
  r.pairing_offset_scans = r.curve[best].pairing_offset_scans;
  r.offset_timestamps_s = r.curve[best].offset_s;
  r.offset_s = r.offset_timestamps_s;
  r.ok = true;
  return true;
}

// The continuous offset: the point set is fixed at the discrete optimum so that the area is a
// continuous function of tau; the area around it, +-one revolution.
void TimingCalibrationRun::sample_fine_curve() {
  area_for(ctx, k_at(r.offset_timestamps_s), nullptr, &members, nullptr);
  for (int i = -10; i <= 10; ++i) {
    AreaSample a;
    a.pairing_offset_scans = r.pairing_offset_scans;
    a.offset_s = r.offset_timestamps_s + i * T / 10;
    a.signed_area_m2 = area(a.offset_s);
    a.points = members.size();
    r.fine_curve.push_back(a);
  }
}

// The signed area's root within half a revolution either side (the right pairing puts the
// true offset there), by Illinois regula falsi: reported, not used (see the header).
void TimingCalibrationRun::find_area_root() {
  r.offset_area_root_s = r.offset_timestamps_s;
  double a = r.offset_timestamps_s - 0.5 * T, b = r.offset_timestamps_s + 0.5 * T;
  double fa = area(a), fb = area(b);
  if (!(fa * fb < 0)) return;
  for (int it = 0; it < 100; ++it) {
    r.root_iterations = it + 1;
    const double c = b - fb * (b - a) / (fb - fa);
    const double fc = area(c);
    if (fc == 0) {
      b = c;
      break;
    }
    if (fc * fb < 0) {  // the root lies between b and c
      a = b;
      fa = fb;
    } else {  // keep a; halve its weight so the bracket shrinks from both ends
      fa *= 0.5;
    }
    b = c;
    fb = fc;
    if (std::abs(b - a) <= o.refine_tolerance_s) break;
  }
  r.offset_area_root_s = b;
}

// Stroke consistency. Strokes are the stretches between turning points; they are fixed at
// the discrete optimum (a sub-revolution shift moves few returns across a turn).
void TimingCalibrationRun::assign_strokes() {
  turns = tp.maxima;
  turns.insert(turns.end(), tp.minima.begin(), tp.minima.end());
  std::sort(turns.begin(), turns.end());
  stroke.assign(members.size(), -1);
  const KOfOffset k0 = k_at(r.offset_timestamps_s);
  for (std::size_t m = 0; m < members.size(); ++m) {
    const double k = k0(stripe[members[m]]);
    const auto it = std::upper_bound(turns.begin(), turns.end(), k, [](double v, std::size_t t) {
      return v < static_cast<double>(t);
    });
    stroke[m] = static_cast<int>(it - turns.begin()) - 1;  // -1 before the first turn
  }
  n_strokes = static_cast<int>(turns.size());
  y.assign(members.size(), 0.0);
  z.assign(members.size(), 0.0);
}

// Squared distance of member m to the polylines of the neighbouring strokes (each stroke is
// the run [begin, end) of members), truncated at consistency_cap_m.
double TimingCalibrationRun::nearest_opposite_stroke_d2(std::size_t m,
                                                        const std::vector<std::size_t>& begin,
                                                        const std::vector<std::size_t>& end) const {
  double best = o.consistency_cap_m * o.consistency_cap_m;
  for (int dj : {-1, 1}) {
    const int j = stroke[m] + dj;
    if (j < 0 || j > n_strokes) continue;
    const auto ju = static_cast<std::size_t>(j);
    for (std::size_t q = begin[ju]; q + 1 < end[ju]; ++q) {
      const double ay = y[q], az = z[q], by = y[q + 1], bz = z[q + 1];
      const double dy = by - ay, dz = bz - az, len2 = dy * dy + dz * dz;
      if (len2 > 0.25) continue;  // a jump between surfaces, not a stretch of one
      double t = len2 > 0 ? ((y[m] - ay) * dy + (z[m] - az) * dz) / len2 : 0;
      t = std::clamp(t, 0.0, 1.0);
      const double ey = ay + t * dy - y[m], ez = az + t * dz - z[m];
      best = std::min(best, ey * ey + ez * ez);
    }
  }
  return best;
}

// The stroke-to-stroke RMS distance at offset tau.
double TimingCalibrationRun::consistency(double tau) {
  const KOfOffset kf = k_at(tau);
  for (std::size_t m = 0; m < members.size(); ++m) {
    const StripeSample& s = stripe[members[m]];
    const double g = interpolate_elevation(elev, kf(s)) * kDeg;
    const double h = s.range_m * std::sin(s.theta_rad);
    y[m] = h * std::cos(g);
    z[m] = h * std::sin(g);
  }
  // Members are in scan order, so each stroke is a contiguous run.
  std::vector<std::size_t> begin(static_cast<std::size_t>(n_strokes + 1), members.size()),
      end(static_cast<std::size_t>(n_strokes + 1), 0);
  for (std::size_t m = 0; m < members.size(); ++m) {
    if (stroke[m] < 0) continue;
    const auto j = static_cast<std::size_t>(stroke[m]);
    begin[j] = std::min(begin[j], m);
    end[j] = std::max(end[j], m + 1);
  }
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t m = 0; m < members.size(); ++m) {
    if (stroke[m] < 0) continue;
    sum += nearest_opposite_stroke_d2(m, begin, end);
    ++count;
  }
  return count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

// A grid over +-half a revolution, then golden-section search around its best point.
void TimingCalibrationRun::minimise_consistency() {
  double best_tau = r.offset_timestamps_s, best_cost = std::numeric_limits<double>::infinity();
  for (int i = -10; i <= 10; ++i) {
    const double tau = r.offset_timestamps_s + i * 0.05 * T;
    const double c = consistency(tau);
    r.consistency_curve.emplace_back(tau, c);
    if (c < best_cost) {
      best_cost = c;
      best_tau = tau;
    }
  }
  double lo = best_tau - 0.05 * T, hi = best_tau + 0.05 * T;
  const double phi = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
  double f1 = consistency(x1), f2 = consistency(x2);
  while (hi - lo > o.refine_tolerance_s && r.golden_iterations < 100) {
    ++r.golden_iterations;
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - phi * (hi - lo);
      f1 = consistency(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + phi * (hi - lo);
      f2 = consistency(x2);
    }
  }
  r.offset_s = 0.5 * (lo + hi);
  r.consistency_rms_m = consistency(r.offset_s);
}

}  // namespace

TimingCalibrationResult calibrate_timing(const RawLog& log, const TimingCalibrationOptions& o) {
  if (const std::string m = o.validate(); !m.empty())
    throw std::invalid_argument("temporal calibration: " + m);
  TimingCalibrationRun run(log, o);
  TimingCalibrationResult& r = run.r;
  if (log.scans.size() < 8 || log.encoder.size() < 8) {
    r.message = "too few scans or encoder samples for a temporal calibration";
    return r;
  }
  r.first_scan_id = log.scans.front().scan_id;
  r.capture_fingerprint = capture_fingerprint(log);
  if (!run.find_nods() || !run.load_streams() || !run.choose_pairing()) return r;
  if (!o.refine) return r;
  run.sample_fine_curve();
  run.find_area_root();
  run.assign_strokes();
  run.minimise_consistency();
  return r;
}

}  // namespace chronoscan::laser
