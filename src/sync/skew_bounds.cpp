#include "chronoscan/sync/skew_bounds.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "chronoscan/sync/error_model.hpp"

namespace chronoscan::sync {

std::string SkewBoundsOptions::validate() const {
  if (auto m = delay.validate(); !m.empty()) return "SkewBoundsOptions.delay: " + m;
  if (!(rate_hz > 0)) return "SkewBoundsOptions.rate_hz must be > 0";
  if (!(confidence > 0 && confidence < 1)) return "SkewBoundsOptions.confidence must lie in (0, 1)";
  if (windows_s.empty()) return "SkewBoundsOptions.windows_s is empty";
  for (double w : windows_s) {
    if (!(w > 0)) return "SkewBoundsOptions.windows_s: window lengths must be > 0 seconds";
    if (std::llround(w * rate_hz) < 2) {
      char text[64];
      std::snprintf(text, sizeof text, "%g s holds fewer than 2 samples", w);
      return std::string("SkewBoundsOptions.windows_s: ") + text;
    }
  }
  if (!(target_skew_ppb >= 0)) return "SkewBoundsOptions.target_skew_ppb must be >= 0";
  return {};
}

SkewBoundsTable skew_bounds_table(const SkewBoundsOptions& o) {
  if (auto m = o.validate(); !m.empty()) throw std::invalid_argument(m);
  const double period = 1.0 / o.rate_hz;
  SkewBoundsTable t;
  for (double w : o.windows_s) {
    SkewBoundsRow r;
    r.window_s = w;
    r.samples = static_cast<std::size_t>(std::llround(w * o.rate_hz));
    r.min_detectable_skew = min_detectable_skew_error(r.samples, period, o.delay, o.confidence);
    r.skew_bound_752 = maxsep_skew_error_bound(r.samples, period, o.delay, o.confidence);
    t.rows.push_back(r);
  }
  if (o.target_skew_ppb > 0) {
    const double eps = o.target_skew_ppb * 1e-9;
    t.required =
        RequiredSamples{std::ceil(required_samples_maxsep(eps, period, o.delay, o.confidence)),
                        std::ceil(required_samples_moon(eps, period, o.delay, o.confidence))};
  }
  return t;
}

}  // namespace chronoscan::sync
