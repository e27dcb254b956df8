// The mid-scan stripe and the encoder-stream helpers shared by both calibrations
// (thesis sec. 3.3.1-3.3.2).
#include "chronoscan/laser/stripe.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::laser {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

std::vector<StripeSample> extract_stripe(const RawLog& log, const StripeOptions& o) {
  std::vector<StripeSample> out;
  if (log.scans.empty()) return out;
  out.reserve(log.scans.size());
  const std::uint32_t first = log.scans.front().scan_id;
  for (std::size_t s = 0; s < log.scans.size(); ++s) {
    const ScanRecord& scan = log.scans[s];
    if (scan.ranges.empty()) continue;
    const double start = scan.start_angle_deg();
    const long i = std::lround(o.beam_deg - start);
    if (i < 0 || i >= static_cast<long>(scan.ranges.size())) continue;
    const double theta = start + static_cast<double>(i);
    if (std::abs(theta - o.beam_deg) > o.tolerance_deg + 1e-12) continue;
    if (scan.ranges[static_cast<std::size_t>(i)] == kNoReturn) continue;
    const double r = scan.range_m(static_cast<std::size_t>(i));
    if (r < o.min_range_m || r > o.max_range_m) continue;
    StripeSample p;
    p.scan = s;
    p.scan_number = static_cast<double>(scan.scan_id - first);
    p.range_m = r;
    p.theta_rad = theta * kDeg;
    p.sweep_fraction = theta / 360.0;
    out.push_back(p);
  }
  return out;
}

std::vector<double> encoder_elevations_deg(const RawLog& log, const NodderMechanics& m) {
  std::vector<double> e(log.encoder.size());
  for (std::size_t i = 0; i < e.size(); ++i) e[i] = m.elevation_deg(log.encoder[i].voltage);
  return e;
}

TurningPoints find_turning_points(const RawLog& log) {
  TurningPoints tp;
  const std::size_t n = log.encoder.size();
  if (n < 8) return tp;
  std::vector<double> v(n), s(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = log.encoder[i].voltage;
  // Light smoothing (5-sample box) so that noise cannot make a crossing twice.
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= 2 ? i - 2 : 0, b = std::min(n - 1, i + 2);
    double sum = 0;
    for (std::size_t j = a; j <= b; ++j) sum += v[j];
    s[i] = sum / static_cast<double>(b - a + 1);
  }
  const auto [lo_it, hi_it] = std::minmax_element(s.begin(), s.end());
  const double lo = *lo_it, hi = *hi_it, mid = 0.5 * (lo + hi), band = 0.1 * (hi - lo);
  if (!(hi - lo > 0)) return tp;
  // Hysteresis crossings of the mid level; between an upward and the next downward
  // crossing lies one maximum, between a downward and the next upward one a minimum.
  int state = s[0] > mid ? 1 : -1;
  std::size_t seg_start = 0;
  bool seg_complete = false;  // the first segment starts mid-stroke: not a whole extremum
  for (std::size_t i = 1; i < n; ++i) {
    int next = state;
    if (state < 0 && s[i] > mid + band) next = 1;
    if (state > 0 && s[i] < mid - band) next = -1;
    if (next == state) continue;
    if (seg_complete) {
      // Extremum of the raw samples in [seg_start, i).
      std::size_t best = seg_start;
      for (std::size_t j = seg_start; j < i; ++j)
        if (state > 0 ? v[j] > v[best] : v[j] < v[best]) best = j;
      // Least-squares parabola over +-3 samples for the sub-sample peak value.
      double peak = v[best];
      if (best >= 3 && best + 3 < n) {
        double sx2 = 0, sx4 = 0, sy = 0, sx2y = 0, sxy = 0;
        for (int d = -3; d <= 3; ++d) {
          const double x = d, y = v[static_cast<std::size_t>(static_cast<long>(best) + d)];
          sx2 += x * x;
          sx4 += x * x * x * x;
          sy += y;
          sx2y += x * x * y;
          sxy += x * y;
        }
        // y = c + b x + a x^2 over symmetric x: b = sxy / sx2, a and c from the even part.
        const double m = 7;
        const double a = (m * sx2y - sx2 * sy) / (m * sx4 - sx2 * sx2);
        const double c = (sy - a * sx2) / m;
        const double b = sxy / sx2;
        if (a != 0) {
          const double x0 = std::clamp(-b / (2 * a), -1.0, 1.0);
          peak = c + b * x0 + a * x0 * x0;
        }
      }
      if (state > 0) {
        tp.maxima.push_back(best);
        tp.max_voltage.push_back(peak);
      } else {
        tp.minima.push_back(best);
        tp.min_voltage.push_back(peak);
      }
    }
    seg_complete = true;
    seg_start = i;
    state = next;
  }
  std::vector<double> gaps;
  for (std::size_t i = 1; i < tp.maxima.size(); ++i)
    gaps.push_back(static_cast<double>(tp.maxima[i] - tp.maxima[i - 1]));
  if (!gaps.empty()) {
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
    tp.period_samples = gaps[gaps.size() / 2];
  }
  return tp;
}

}  // namespace chronoscan::laser
