// Jitter-free time axes of the two streams: the lower envelope of arrival time against
// sample number (docs/laser.md, "Time axes").
#include "chronoscan/laser/stream_timing.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace chronoscan::laser {

StreamAxis fit_lower_envelope(const std::vector<double>& n, const std::vector<double>& t_s) {
  if (n.size() != t_s.size()) throw std::invalid_argument("fit_lower_envelope: size mismatch");
  if (n.size() < 2) throw std::invalid_argument("fit_lower_envelope: needs at least 2 samples");
  for (std::size_t i = 1; i < n.size(); ++i)
    if (!(n[i] > n[i - 1])) throw std::invalid_argument("fit_lower_envelope: n must increase");
  // Lower convex hull (monotone chain; n is sorted). Time is taken relative to the first
  // sample so the cross products keep their precision at large host times.
  const double t0 = t_s.front();
  auto tt = [&](std::size_t i) { return t_s[i] - t0; };
  std::vector<std::size_t> hull;
  for (std::size_t i = 0; i < n.size(); ++i) {
    while (hull.size() >= 2) {
      const std::size_t a = hull[hull.size() - 2], b = hull.back();
      const double cross = (n[b] - n[a]) * (tt(i) - tt(a)) - (tt(b) - tt(a)) * (n[i] - n[a]);
      if (cross <= 0)
        hull.pop_back();  // b lies on or above the chord a-i
      else
        break;
    }
    hull.push_back(i);
  }
  // Minimising the summed gaps sum(t_i - a - b n_i) under t_i >= a + b n_i maximises
  // a + b * mean(n): the supporting line of the hull at the mean abscissa, i.e. the hull
  // edge that spans it.
  double mean_n = 0;
  for (double v : n) mean_n += v;
  mean_n /= static_cast<double>(n.size());
  std::size_t e = 0;
  while (e + 2 < hull.size() && n[hull[e + 1]] < mean_n) ++e;
  const std::size_t a = hull[e], b = hull[e + 1];
  StreamAxis axis;
  axis.period_s = (tt(b) - tt(a)) / (n[b] - n[a]);
  axis.intercept_s = t0 + tt(a) - axis.period_s * n[a];
  axis.samples = n.size();
  double sum = 0, mx = 0;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const double gap = std::max(0.0, t_s[i] - axis.at(n[i]));
    sum += gap;
    mx = std::max(mx, gap);
  }
  axis.jitter_mean_s = sum / static_cast<double>(n.size());
  axis.jitter_max_s = mx;
  return axis;
}

StreamAxis encoder_axis(const RawLog& log) {
  std::vector<double> n(log.encoder.size()), t(log.encoder.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    n[i] = static_cast<double>(i);
    t[i] = 1e-9 * static_cast<double>(log.encoder[i].host_time_ns);
  }
  return fit_lower_envelope(n, t);
}

StreamAxis scan_axis(const RawLog& log) {
  std::vector<double> n(log.scans.size()), t(log.scans.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    n[i] = static_cast<double>(log.scans[i].scan_id - log.scans.front().scan_id);
    t[i] = 1e-9 * static_cast<double>(log.scans[i].host_time_ns);
  }
  return fit_lower_envelope(n, t);
}

}  // namespace chronoscan::laser
