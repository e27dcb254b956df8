// Point error against a simulation's truth (docs/laser.md, "Evaluation").
#include "chronoscan/laser/evaluation.hpp"

#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace chronoscan::laser {

PointErrorStats point_errors(const cloud::PointCloud& c, const SimulatedCapture& cap,
                             const ErrorBand& band, double tau, const NodderMotion* nodder) {
  const cloud::ExtraProperty* sid = nullptr;
  const cloud::ExtraProperty* beam = nullptr;
  for (const auto& e : c.extra) {
    if (e.name == "scan_id") sid = &e;
    if (e.name == "beam") beam = &e;
  }
  if (!sid || !beam) throw std::invalid_argument("point_errors: the cloud has no scan_id/beam");
  const TruePoints& t = cap.points;
  std::unordered_map<std::uint64_t, std::size_t> index;
  index.reserve(t.points.size());
  for (std::size_t i = 0; i < t.points.size(); ++i)
    index.emplace((static_cast<std::uint64_t>(t.scan_id[i]) << 16) | t.beam[i], i);
  // The logged range of each truth entry, for the range-noise-only error.
  std::unordered_map<std::uint32_t, std::size_t> scan_of;
  for (std::size_t s = 0; s < cap.log.scans.size(); ++s)
    scan_of.emplace(cap.log.scans[s].scan_id, s);
  PointErrorStats st;
  double se = 0, sn = 0, sp = 0, sa = 0;
  constexpr double kDeg = M_PI / 180.0;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const auto id = static_cast<std::uint32_t>(sid->values[i]);
    const auto b = static_cast<std::uint16_t>(beam->values[i]);
    const auto it = index.find((static_cast<std::uint64_t>(id) << 16) | b);
    if (it == index.end()) {
      ++st.unmatched;
      continue;
    }
    const std::size_t j = it->second;
    const double rt = t.true_range_m[j];
    if (rt < band.min_range_m || rt > band.max_range_m) continue;
    if (band.skip_mixed && t.mixed[j]) continue;
    const double e = (c.points[i] - t.points[j]).norm();
    se += e * e;
    st.max_m = std::max(st.max_m, e);
    const auto sit = scan_of.find(id);
    double sin_theta = 1;
    if (sit != scan_of.end()) {
      const ScanRecord& sc = cap.log.scans[sit->second];
      const double rl = sc.range_m(b);
      sn += (rl - rt) * (rl - rt);
      sin_theta = std::sin((sc.start_angle_deg() + b) * kDeg);
    }
    if (nodder && tau != 0) {
      const double dg = std::abs(tau * nodder->rate_deg_per_s(t.times_s[j]) * kDeg);
      const double z = rt * std::sin(dg);
      sp += z * z;
      const double za = 2 * rt * sin_theta * std::sin(0.5 * dg);
      sa += za * za;
    }
    ++st.points;
  }
  if (st.points) {
    const double n = static_cast<double>(st.points);
    st.rms_m = std::sqrt(se / n);
    st.range_noise_rms_m = std::sqrt(sn / n);
    st.predicted_rms_m = std::sqrt(sp / n);
    st.predicted_axis_rms_m = std::sqrt(sa / n);
  }
  return st;
}

}  // namespace chronoscan::laser
