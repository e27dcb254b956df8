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
  // What matters to the error model is the lower end of the delays. A second mode far
  // out (held or retransmitted packets) drags the moments of a single Weibull apart, and
  // the chi-square gate on the mean and variance cannot remove a mode that makes up 10 %
  // of the data. So delays beyond kTailMedians times the median excess over the minimum
  // (both over the last kRing delays, all of them, so that a network that really slows
  // down moves the median too) are kept out of the fit.
  ring_[ring_pos_] = half_s;
  ring_pos_ = (ring_pos_ + 1) % ring_.size();
  if (ring_n_ < ring_.size()) ++ring_n_;
  if (ring_n_ < kTailGateWarmup) return true;  // held until the gate can judge them
  if (ring_n_ < ring_.size() || ring_pos_ % 16 == 0) {
    std::copy(ring_.begin(), ring_.begin() + static_cast<std::ptrdiff_t>(ring_n_),
              scratch_.begin());
    const auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(ring_n_ / 2);
    std::nth_element(scratch_.begin(), mid,
                     scratch_.begin() + static_cast<std::ptrdiff_t>(ring_n_));
    median_s_ = *mid;
    floor_s_ = *std::min_element(scratch_.begin(),
                                 scratch_.begin() + static_cast<std::ptrdiff_t>(ring_n_));
  }
  const auto body = [&](double x) {
    return median_s_ - floor_s_ <= 1e-6 || x <= floor_s_ + kTailMedians * (median_s_ - floor_s_);
  };
  const auto fit = [&](double x) {
    const bool k = fitter_.add(x);
    if (k && (!have_min_ || x < min_half_rtt_s_)) min_half_rtt_s_ = x;
    have_min_ = have_min_ || k;
    return k;
  };
  if (ring_n_ == kTailGateWarmup) {  // the held delays, now that there is a median
    for (std::size_t i = 0; i + 1 < kTailGateWarmup; ++i) {
      if (body(ring_[i])) fit(ring_[i]);
    }
  }
  if (!body(half_s)) {
    ++tail_gated_;
    return false;
  }
  return fit(half_s);
}

void DelayStatistics::reset() {
  fitter_.reset();
  tail_gated_ = 0;
  ring_n_ = ring_pos_ = 0;
  median_s_ = floor_s_ = 0;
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
                              const DelayStatistics& delays, double confidence,
                              double path_asymmetry) {
  const auto model = delays.model();
  const auto delta_lo = delays.min_delay_lower_bound_s(confidence);
  if (!model || !delta_lo || !w.solver.has_solution()) return {};
  const MaxSepSolution& s = w.solver.solution();
  ErrorBound b = maxsep_error_bound(w.n, w.span_s(), frame.time_origin() + Duration(s.contact_time),
                                    s.separation(), *model, *delta_lo, confidence);
  if (b.available) b.offset_ns += path_asymmetry * 1e9 * delays.min_half_rtt_s().value_or(0.0);
  return b;
}

// ---- MaxSepEstimator ----------------------------------------------------------------

std::string MaxSepOptions::validate() const {
  if (!(bound_confidence > 0 && bound_confidence < 1)) return "bound_confidence must lie in (0, 1)";
  if (!(synchronised_bound_ns > 0)) return "synchronised_bound_ns must be > 0";
  if (!(path_asymmetry >= 0 && path_asymmetry <= 1)) return "path_asymmetry must lie in [0, 1]";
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
  const Admission admitted = admit_exchange(frame_, e);
  if (!admitted.accepted()) return admitted.refusal();
  const auto& pts = admitted.points;
  window_.add(*pts);
  const bool kept = delays_.add(e);
  return {UpdateStatus::kAccepted, kept ? SyncEvent::kNone : SyncEvent::kOutlier};
}

std::optional<ClockModel> MaxSepEstimator::model() const {
  if (!window_.solver.has_solution()) return std::nullopt;
  return midline_model(frame_, window_.solver.solution());
}

ErrorBound MaxSepEstimator::error_bound() const {
  return window_error_bound(window_, frame_, delays_, opt_.bound_confidence, opt_.path_asymmetry);
}

SyncStatus MaxSepEstimator::status() const {
  if (!window_.solver.has_solution()) return SyncStatus::kUnsynchronised;
  const ErrorBound b = error_bound();
  const ServerTime latest = frame_.time_origin() + Duration(window_.last_t);
  if (!b.available || b.at(latest) > opt_.synchronised_bound_ns) return SyncStatus::kConverging;
  return SyncStatus::kSynchronised;
}

}  // namespace chronoscan::sync
