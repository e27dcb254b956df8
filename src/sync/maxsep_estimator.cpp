#include "chronoscan/sync/maxsep_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "chronoscan/sync/error_model.hpp"

namespace chronoscan::sync {

// ---- DelayStatistics ----------------------------------------------------------------

OnlineWeibullOptions DelayStatistics::default_options() {
  OnlineWeibullOptions o;
  o.mode = OnlineWeibullOptions::Mode::kCumulative;
  o.min_samples = 10;
  o.gate_sigma = 5.0;
  o.gate_warmup = 20;
  o.mme.min_shape = 2.0;  // the k > 2 restriction of sec. 8.1.2
  o.refit_every = 10;     // the statistics change slowly; the MME is the costly part
  return o;
}

DelayStatistics::DelayStatistics(const OnlineWeibullOptions& options) : fitter_(options) {}

bool DelayStatistics::add(const Exchange& e) {
  const std::int64_t rtt_ns = e.round_trip().count();
  if (rtt_ns < 0) return true;  // a clock stepped mid-exchange: no delay information
  const double half_s = 0.5e-9 * static_cast<double>(rtt_ns);
  const bool kept = fitter_.add(half_s);
  if (kept) {
    if (!have_min_ || half_s < min_half_rtt_s_) min_half_rtt_s_ = half_s;
    have_min_ = true;
  }
  return kept;
}

void DelayStatistics::reset() {
  fitter_.reset();
  have_min_ = false;
  min_half_rtt_s_ = 0;
}

std::optional<WeibullParams> DelayStatistics::model() const {
  if (fixed_) return fixed_;
  return fitter_.params();
}

std::optional<double> DelayStatistics::min_half_rtt_s() const {
  if (!have_min_) return std::nullopt;
  return min_half_rtt_s_;
}

// ---- the error bound ----------------------------------------------------------------

std::optional<double> DelayStatistics::min_delay_lower_bound_s(double confidence) const {
  const auto w = model();
  if (!w || !have_min_) return std::nullopt;
  if (fitter_.count() < trusted_samples) return 0.0;
  const double n = static_cast<double>(std::max<std::size_t>(fitter_.count(), 1));
  const double q = w->scale * std::pow(-std::log1p(-confidence) / n, 1.0 / w->shape);
  const double top = fixed_ ? min_half_rtt_s_ : std::min(w->location, min_half_rtt_s_);
  return std::max(0.0, top - q);
}

ErrorBound maxsep_error_bound(std::size_t n, double span_s, ServerTime contact,
                              double separation_ns, const WeibullParams& delays,
                              double min_delay_lower_s, double confidence) {
  ErrorBound b;
  // Intersecting hulls (separation < 0) mean the linear model is broken: no bound.
  if (n < 2 || !(span_s > 0) || !(separation_ns >= 0)) return b;
  const double period_s = span_s / static_cast<double>(n - 1);
  b.slope = maxsep_skew_error_bound_two_sided(n, period_s, delays, confidence);
  const double sep_err_ns = std::max(0.0, separation_ns - 2e9 * std::max(0.0, min_delay_lower_s));
  b.offset_ns = 0.5 * sep_err_ns;
  b.confidence = confidence;
  b.from = b.to = contact;
  b.available = std::isfinite(b.slope) && std::isfinite(b.offset_ns);
  return b;
}

ErrorBound window_error_bound(const MaxSepWindow& w, const ReferenceFrame& frame,
                              const DelayStatistics& delays, double confidence) {
  const auto model = delays.model();
  const auto delta_lo = delays.min_delay_lower_bound_s(confidence);
  if (!model || !delta_lo || !w.solver.has_solution()) return {};
  const MaxSepSolution& s = w.solver.solution();
  return maxsep_error_bound(w.n, w.span_s(), frame.time_origin() + Duration(s.contact_time),
                            s.separation(), *model, *delta_lo, confidence);
}

// ---- MaxSepEstimator ----------------------------------------------------------------

std::string MaxSepOptions::validate() const {
  if (!(bound_confidence > 0 && bound_confidence < 1)) return "bound_confidence must lie in (0, 1)";
  if (!(synchronised_bound_ns > 0)) return "synchronised_bound_ns must be > 0";
  if (delay_model) {
    if (auto m = delay_model->validate(); !m.empty()) return "delay_model: " + m;
  }
  if (auto m = delay_fit.validate(); !m.empty()) return "delay_fit: " + m;
  return {};
}

MaxSepEstimator::MaxSepEstimator(const MaxSepOptions& options)
    : opt_(options), window_(options.hull_capacity), delays_(options.delay_fit) {
  if (auto m = opt_.validate(); !m.empty()) throw std::invalid_argument("MaxSepOptions: " + m);
  delays_.set_fixed(opt_.delay_model);
}

void MaxSepEstimator::reset() {
  frame_.clear();
  window_.clear();
  delays_.reset();
}

UpdateResult MaxSepEstimator::update(const Exchange& e) {
  if (!validate(e).empty()) return {UpdateStatus::kInvalid, SyncEvent::kNone};
  const auto pts = frame_.locate(e);
  if (!pts) return {UpdateStatus::kOutOfRange, SyncEvent::kNone};
  window_.add(*pts);
  const bool kept = delays_.add(e);
  return {UpdateStatus::kAccepted, kept ? SyncEvent::kNone : SyncEvent::kOutlier};
}

std::optional<ClockModel> MaxSepEstimator::model() const {
  if (!window_.solver.has_solution()) return std::nullopt;
  return midline_model(frame_, window_.solver.solution());
}

ErrorBound MaxSepEstimator::error_bound() const {
  return window_error_bound(window_, frame_, delays_, opt_.bound_confidence);
}

SyncStatus MaxSepEstimator::status() const {
  if (!window_.solver.has_solution()) return SyncStatus::kUnsynchronised;
  const ErrorBound b = error_bound();
  const ServerTime latest = frame_.time_origin() + Duration(window_.last_t);
  if (!b.available || b.at(latest) > opt_.synchronised_bound_ns) return SyncStatus::kConverging;
  return SyncStatus::kSynchronised;
}

}  // namespace chronoscan::sync
