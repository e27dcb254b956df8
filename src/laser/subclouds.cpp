// The moving-platform correction's input, thesis sec. 4.1.1, eq. (4.1): half-nod sub-clouds
// of mirror-sweep slices (subclouds.hpp).
#include "chronoscan/laser/subclouds.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "chronoscan/laser/stream_timing.hpp"

namespace chronoscan::laser {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr std::size_t kSmoothHalf = 2;  // samples either side of the moving average
constexpr long kRefineHalf = 4;         // samples either side of the parabola fit
constexpr double kHysteresis = 0.05;    // fraction of the nod's range a turn must retreat
constexpr double kEdgeTolerance = 1.5;  // scan periods: a half nod whose slices start or
                                        // end farther from its extremes is partial

struct Extreme {
  double t_s = 0;
  bool maximum = false;
};

double percentile(std::vector<double> v, double q) {
  const std::size_t i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(i), v.end());
  return v[i];
}

// Sub-sample position of the extremum near sample c: least-squares parabola through the
// raw elevations at c - kRefineHalf .. c + kRefineHalf (clamped to +-1 sample).
double refine_extremum(const std::vector<double>& e, std::size_t c) {
  const long n = static_cast<long>(e.size()), ci = static_cast<long>(c);
  if (ci < kRefineHalf || ci + kRefineHalf >= n) return static_cast<double>(c);
  double sx2 = 0, sx4 = 0, sy = 0, sx2y = 0, sxy = 0;
  for (long d = -kRefineHalf; d <= kRefineHalf; ++d) {
    const double x = static_cast<double>(d), y = e[static_cast<std::size_t>(ci + d)];
    sx2 += x * x;
    sx4 += x * x * x * x;
    sy += y;
    sx2y += x * x * y;
    sxy += x * y;
  }
  const double m = 2 * kRefineHalf + 1;
  const double a = (m * sx2y - sx2 * sy) / (m * sx4 - sx2 * sx2);
  const double b = sxy / sx2;
  if (!(std::abs(a) > 0)) return static_cast<double>(c);
  return static_cast<double>(c) + std::clamp(-b / (2 * a), -1.0, 1.0);
}

// Turns of the smoothed elevation s: a running maximum (minimum) becomes a turn once the
// signal has fallen (risen) h below (above) it. The first turn also needs the signal to have
// approached it by h, so that the capture's first sample is never taken for one.
std::vector<std::size_t> find_turns(const std::vector<double>& s, double h,
                                    std::vector<bool>& is_max) {
  std::vector<std::size_t> turns;
  int state = 0;  // 0 unknown, +1 looking for a maximum, -1 for a minimum
  std::size_t imax = 0, imin = 0;
  double lowest_before_max = s[0], highest_before_min = s[0];
  double lowest = s[0], highest = s[0];
  for (std::size_t i = 1; i < s.size(); ++i) {
    if (s[i] > s[imax]) {
      imax = i;
      lowest_before_max = lowest;
    }
    if (s[i] < s[imin]) {
      imin = i;
      highest_before_min = highest;
    }
    lowest = std::min(lowest, s[i]);
    highest = std::max(highest, s[i]);
    if (state >= 0 && s[i] < s[imax] - h) {
      if (state > 0 || lowest_before_max <= s[imax] - h) {
        turns.push_back(imax);
        is_max.push_back(true);
      }
      state = -1;
      imin = i;
      highest = highest_before_min = s[i];
    } else if (state <= 0 && s[i] > s[imin] + h) {
      if (state < 0 || highest_before_min >= s[imin] + h) {
        turns.push_back(imin);
        is_max.push_back(false);
      }
      state = 1;
      imax = i;
      lowest = lowest_before_max = s[i];
    }
  }
  return turns;
}

std::vector<Extreme> find_extremes(const RawLog& log, const LaserCalibration& cal) {
  if (!cal.timing) throw std::invalid_argument("nod_extremes: the calibration has no timing part");
  if (!cal.mechanics)
    throw std::invalid_argument("nod_extremes: the calibration has no mechanics part");
  if (const std::string m = cal.mechanics->validate(); !m.empty())
    throw std::invalid_argument("nod_extremes: mechanics: " + m);
  const std::size_t n = log.encoder.size();
  if (n < 2 * kSmoothHalf + 3) return {};
  std::vector<double> e(n), s(n);
  for (std::size_t i = 0; i < n; ++i) e[i] = cal.mechanics->elevation_deg(log.encoder[i].voltage);
  // Centred moving average: encoder noise cannot make a turn of its own.
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= kSmoothHalf ? i - kSmoothHalf : 0;
    const std::size_t b = std::min(n - 1, i + kSmoothHalf);
    double sum = 0;
    for (std::size_t j = a; j <= b; ++j) sum += e[j];
    s[i] = sum / static_cast<double>(b - a + 1);
  }
  const double range = percentile(s, 0.99) - percentile(s, 0.01);
  if (!(range > 0)) return {};
  std::vector<bool> is_max;
  const std::vector<std::size_t> turns = find_turns(s, kHysteresis * range, is_max);
  // The same time axis as generate_points: the encoder's jitter-free axis minus the latency.
  const StreamAxis axis = encoder_axis(log);
  const double lat = cal.timing->encoder_latency_s;
  std::vector<Extreme> out;
  for (std::size_t k = 0; k < turns.size(); ++k)
    out.push_back({axis.at(refine_extremum(e, turns[k])) - lat, is_max[k]});
  return out;
}

// The stages of prepare_motion_input, with their state.
struct InputPreparation {
  const RawLog& log;
  const SubCloudOptions& o;
  MotionInput in;
  std::vector<Extreme> extremes;
  double T = 0;               // s per mirror revolution (generate_points' axis)
  std::vector<Vec2> beam[4];  // per interleave: (cos, sin) of each beam's angle

  InputPreparation(const RawLog& l, const SubCloudOptions& opts) : log(l), o(opts) {
    for (int il = 0; il < 4; ++il)
      for (int b = 0; b < 181; ++b) {
        const double th = (0.25 * il + b) * kDeg;  // ScanRecord::start_angle_deg() + b
        beam[il].emplace_back(std::cos(th), std::sin(th));
      }
  }

  void make_slices();
  void make_subclouds();
  void add_subcloud(double t0_s, double t1_s, bool rising, double median_s);
};

void InputPreparation::make_slices() {
  const cloud::PointCloud& c = in.vehicle;
  const std::vector<double>* ids = nullptr;
  const std::vector<double>* beams = nullptr;
  for (const auto& e : c.extra) {
    if (e.name == "scan_id") ids = &e.values;
    if (e.name == "beam") beams = &e.values;
  }
  if (c.empty() || !ids || !beams) return;
  std::size_t s = 0;  // index into log.scans
  for (std::size_t i = 0; i < c.size();) {
    const auto id = static_cast<std::uint32_t>((*ids)[i]);
    while (s < log.scans.size() && log.scans[s].scan_id != id) ++s;
    if (s == log.scans.size())
      throw std::logic_error("prepare_motion_input: scan IDs out of order");
    const ScanRecord& sc = log.scans[s];
    ScanSlice sl;
    sl.scan_id = id;
    sl.points_2d.reserve(sc.ranges.size());
    sl.beams.reserve(sc.ranges.size());
    sl.point_index.reserve(sc.ranges.size());
    const std::vector<Vec2>& dir = beam[sc.interleave & 3];
    const std::size_t mid = sc.ranges.size() / 2;  // the middle beam
    for (; i < c.size() && static_cast<std::uint32_t>((*ids)[i]) == id; ++i) {
      const auto b = static_cast<std::size_t>((*beams)[i]);
      if (sl.points_2d.empty())
        sl.t_s = c.times[i] + (static_cast<double>(mid) - static_cast<double>(b)) / 360.0 * T;
      sl.points_2d.push_back(sc.range_m(b) * dir[b]);
      sl.beams.push_back(b);
      sl.point_index.push_back(i);
    }
    in.slices.push_back(std::move(sl));
  }
}

// Half nods between consecutive extremes (sec. 4.1: T_S is half the nod period); partial
// ones (the laser stream starts or ends inside them) are clamped to their slices. The
// capture's leading part (its first slice to the first extreme) and trailing part (the last
// extreme to its last slice) are partial half nods too: kept when they pass the same tests,
// so that the estimates reach the capture's ends instead of being extrapolated over them.
void InputPreparation::make_subclouds() {
  if (extremes.size() < 2 || in.slices.empty()) return;
  std::vector<double> durations;
  for (std::size_t k = 0; k + 1 < extremes.size(); ++k)
    durations.push_back(extremes[k + 1].t_s - extremes[k].t_s);
  std::sort(durations.begin(), durations.end());
  const double median = durations[durations.size() / 2];
  // Boundaries: [first slice], extremes..., [just after the last slice].
  struct Boundary {
    double t_s;
    bool maximum;  ///< the elevation peaks here (an ending boundary of a rising half nod)
  };
  std::vector<Boundary> bounds;
  const double first_t = in.slices.front().t_s, last_t = in.slices.back().t_s;
  if (first_t < extremes.front().t_s) bounds.push_back({first_t, !extremes.front().maximum});
  for (const Extreme& e : extremes) bounds.push_back({e.t_s, e.maximum});
  if (last_t > extremes.back().t_s) bounds.push_back({last_t + 1e-9, !extremes.back().maximum});
  for (std::size_t k = 0; k + 1 < bounds.size(); ++k)
    add_subcloud(bounds[k].t_s, bounds[k + 1].t_s, !bounds[k].maximum, median);
}

void InputPreparation::add_subcloud(double t0, double t1, bool rising, double median) {
  const auto slice_time_less = [](const ScanSlice& sl, double t) { return sl.t_s < t; };
  SubCloud sub;
  sub.first_slice = static_cast<std::size_t>(
      std::lower_bound(in.slices.begin(), in.slices.end(), t0, slice_time_less) -
      in.slices.begin());
  sub.end_slice = static_cast<std::size_t>(
      std::lower_bound(in.slices.begin(), in.slices.end(), t1, slice_time_less) -
      in.slices.begin());
  if (sub.end_slice <= sub.first_slice) return;
  const double first_t = in.slices[sub.first_slice].t_s;
  const double last_t = in.slices[sub.end_slice - 1].t_s;
  sub.t_begin_s = first_t - t0 > kEdgeTolerance * T ? first_t : t0;
  sub.t_end_s = t1 - last_t > kEdgeTolerance * T ? last_t : t1;
  sub.t_mid_s = 0.5 * (sub.t_begin_s + sub.t_end_s);
  sub.rising = rising;
  for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j)
    sub.points += in.slices[j].points_2d.size();
  if (sub.points < o.min_points) return;
  if (sub.t_end_s - sub.t_begin_s < o.min_fraction * median) return;
  in.subclouds.push_back(sub);
}

}  // namespace

std::string SubCloudOptions::validate() const {
  if (!(min_fraction >= 0 && min_fraction <= 1))
    return "SubCloudOptions.min_fraction must be in [0, 1]";
  return {};
}

std::vector<double> nod_extremes(const RawLog& log, const LaserCalibration& calibration) {
  std::vector<double> out;
  for (const Extreme& e : find_extremes(log, calibration)) out.push_back(e.t_s);
  return out;
}

MotionInput prepare_motion_input(const RawLog& log, const LaserCalibration& calibration,
                                 const PointOptions& points, const SubCloudOptions& options) {
  if (const std::string m = options.validate(); !m.empty()) throw std::invalid_argument(m);
  InputPreparation p(log, options);
  PointOptions po = points;
  po.per_point_ids = true;
  generate_points_into(log, calibration, po, nullptr, &p.in.summary, p.in.vehicle);
  p.extremes = find_extremes(log, calibration);
  for (const Extreme& e : p.extremes) p.in.nod_extremes_s.push_back(e.t_s);
  if (log.encoder.size() >= 2) {
    const StreamAxis axis = encoder_axis(log);
    p.T = axis.period_s > 0 ? axis.period_s : 1.0 / log.header.mirror_hz;
  }
  p.make_slices();
  p.make_subclouds();
  return std::move(p.in);
}

void subcloud_points(const MotionInput& input, const SubCloud& sub, const Trajectory& trajectory,
                     double t_ref_s, std::vector<Vec3>& out, std::vector<std::size_t>* slice_of) {
  out.clear();
  if (slice_of) slice_of->clear();
  if (sub.end_slice > input.slices.size() || sub.first_slice > sub.end_slice)
    throw std::invalid_argument("subcloud_points: the sub-cloud's slices are not in the input");
  const cloud::PointCloud& c = input.vehicle;
  const Isometry3 T_ref_world = trajectory.at(t_ref_s).inverse();
  std::size_t total = 0;
  for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j)
    total += input.slices[j].point_index.size();
  out.reserve(total);
  if (slice_of) slice_of->reserve(total);
  for (std::size_t j = sub.first_slice; j < sub.end_slice; ++j) {
    const ScanSlice& sl = input.slices[j];
    if (sl.point_index.empty()) continue;
    // One sweep lasts a few milliseconds: T_ref^-1 T(t) at its first and last points,
    // interpolated between them (nlerp of the rotation, lerp of the translation), instead
    // of a trajectory lookup per point.
    const double ta = c.times[sl.point_index.front()], tb = c.times[sl.point_index.back()];
    const Isometry3 A = T_ref_world * trajectory.at(ta), B = T_ref_world * trajectory.at(tb);
    const Eigen::Quaterniond qa(A.linear()), qb0(B.linear());
    const Eigen::Quaterniond qb = qa.dot(qb0) < 0 ? Eigen::Quaterniond(-qb0.coeffs()) : qb0;
    const double inv = tb > ta ? 1.0 / (tb - ta) : 0.0;
    for (std::size_t i : sl.point_index) {
      const double a = (c.times[i] - ta) * inv;
      Eigen::Quaterniond q;
      q.coeffs() = (1 - a) * qa.coeffs() + a * qb.coeffs();
      q.normalize();
      out.push_back(q * c.points[i] + (1 - a) * A.translation() + a * B.translation());
      if (slice_of) slice_of->push_back(j);
    }
  }
}

}  // namespace chronoscan::laser
