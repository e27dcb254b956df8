#include "chronoscan/sync/ticsync_plus.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chronoscan/sync/error_model.hpp"

namespace chronoscan::sync {

std::string TicSyncPlusOptions::validate() const {
  if (bank_size < 1 || bank_size > 30) return "bank_size must lie in [1, 30]";
  if (min_window < 2) return "min_window must be >= 2 exchanges";
  if (!(detection_confidence > 0 && detection_confidence < 1)) {
    return "detection_confidence must lie in (0, 1)";
  }
  if (!(bound_confidence > 0 && bound_confidence < 1)) return "bound_confidence must lie in (0, 1)";
  if (!(synchronised_bound_ns > 0)) return "synchronised_bound_ns must be > 0";
  if (!(path_asymmetry >= 0 && path_asymmetry <= 1)) return "path_asymmetry must lie in [0, 1]";
  if (out_of_range_limit < 1) return "out_of_range_limit must be >= 1";
  if (delay_model) {
    if (auto m = delay_model->validate(); !m.empty()) return "delay_model: " + m;
  }
  if (auto m = delay_fit.validate(); !m.empty()) return "delay_fit: " + m;
  return {};
}

TicSyncPlus::TicSyncPlus(const TicSyncPlusOptions& options)
    : opt_(options), delays_(options.delay_fit) {
  if (auto m = opt_.validate(); !m.empty()) throw std::invalid_argument("TicSyncPlusOptions: " + m);
  delays_.set_fixed(opt_.delay_model);
  bank_.reserve(opt_.bank_size + 1);
  for (std::size_t i = 0; i <= opt_.bank_size; ++i) {
    bank_.emplace_back(opt_.hull_capacity);
  }
}

void TicSyncPlus::reset() {
  reset_bank();
  frame_.clear();
  delays_.reset();
  stats_ = {};
  consecutive_out_of_range_ = 0;
  since_upset_ = 0;
  had_upset_ = false;
  prior_skew_.reset();
  last_model_.reset();
  prior_bound_.reset();
}

void TicSyncPlus::reset_bank() {
  for (MaxSepWindow& m : bank_) m.clear();
}

// Algorithm 4 (UPDATE-ESTIMATOR-BANK).
void TicSyncPlus::update_bank(const ReferenceFrame::Points& p, bool fast, double delay_s) {
  const std::size_t s = bank_.size() - 1;
  const std::size_t w = opt_.min_window;
  if (bank_[1].n == w) {
    for (std::size_t j = s; j >= 2; --j) {
      if (bank_[j].n == (w << (j - 1))) bank_[j] = bank_[j - 1];  // copy reuses capacity
    }
    bank_[1].clear();
  }
  for (MaxSepWindow& m : bank_) m.add(p, fast, delay_s);
}

std::optional<TicSyncPlus::Thresholds> TicSyncPlus::thresholds() const {
  const auto w = delays_.model();
  const auto delta_lo = delays_.min_delay_lower_bound_s(opt_.detection_confidence);
  if (!w || !delta_lo) return std::nullopt;
  Thresholds th;
  th.delays = *w;
  th.gamma1 = std::tgamma(1.0 + 1.0 / w->shape);
  th.quantile = std::pow(-std::log1p(-opt_.detection_confidence), 1.0 / w->shape);
  th.delta_lo_s = *delta_lo;
  return th;
}

std::optional<double> TicSyncPlus::slope_threshold(std::size_t i, const Thresholds& th) const {
  const MaxSepWindow& m = bank_[i];
  // A window that has just restarted holds a handful of exchanges, one of which may be a
  // straggler far outside the delay model; its slope says nothing until it has half of
  // the smallest window (E_1 then tests half the time, the others always).
  const std::size_t min_n = i == 0 ? 2 : std::max<std::size_t>(3, opt_.min_window / 2);
  if (m.n < min_n || !m.solver.has_solution() || m.last_t <= m.first_t) return std::nullopt;
  // The network may have become slower than the long-run fit says: scale the fit up to
  // what this window saw, by two estimates of the same shape's scale (7.54). Under the
  // model a fraction F(location + lambda) = 1 - 1/e of delays are "fast"; a window with a
  // fraction p of them has the scale lambda (-ln(1 - p))^(-1/k), which ignores a far tail
  // (held or retransmitted packets). Its mean delay (each capped at 3 scales) gives
  // (mean - location) / Gamma(1 + 1/k), which reacts sooner to a uniform slow-down.
  double scale = th.delays.scale;
  if (opt_.window_delay_scaling && m.scored > 0) {
    const double by_quantile =
        th.delays.scale * std::pow(-std::log1p(-m.fast_fraction()), -1.0 / th.delays.shape);
    const double by_mean = (m.mean_delay_s() - th.delays.location) / th.gamma1;
    if (std::isfinite(by_quantile)) scale = std::max(scale, by_quantile);
    if (std::isfinite(by_mean)) scale = std::max(scale, by_mean);
  }
  const double period_s = m.span_s() / static_cast<double>(m.n - 1);
  if (opt_.table81_thresholds) {
    WeibullParams w = th.delays;
    w.scale = scale;
    return sync::min_detectable_skew_error(m.n, period_s, w, opt_.detection_confidence);
  }
  // The c-quantile of Eq. (7.52), as maxsep_skew_error_bound (the N - 1 form; the N
  // form of Table 8.1 is less conservative and gave false alarms in small windows).
  return psi(m.n, period_s, th.delays.shape) * scale * th.quantile;
}

double TicSyncPlus::offset_threshold(std::size_t i, std::int64_t t, double slope,
                                     const Thresholds& th) const {
  const MaxSepSolution& s = bank_[i].solver.solution();
  const double sep_err_ns = std::max(0.0, s.separation() - 2e9 * th.delta_lo_s);
  // Eq. (7.62) about the contact point: eps_sep / 2 + eps |t - t*|.
  return 0.5 * sep_err_ns + slope * std::fabs(static_cast<double>(t - s.contact_time));
}

std::optional<double> TicSyncPlus::min_detectable_slope_error(std::size_t i) const {
  const auto th = thresholds();
  if (!th || i >= bank_.size()) return std::nullopt;
  return slope_threshold(i, *th);
}

std::optional<double> TicSyncPlus::min_detectable_offset_error(std::size_t i,
                                                               std::int64_t t) const {
  const auto th = thresholds();
  if (!th || i >= bank_.size()) return std::nullopt;
  const auto slope = slope_threshold(i, *th);
  if (!slope) return std::nullopt;
  return offset_threshold(i, t, *slope, *th);
}

// Algorithms 5 (DETECT-UPSETS) and 6 (offset test).
SyncEvent TicSyncPlus::detect_upsets(std::int64_t now_t) {
  const MaxSepWindow& e0 = bank_[0];
  if (!e0.solver.has_solution()) return SyncEvent::kNone;
  const MaxSepSolution& s0 = e0.solver.solution();
  if (s0.intersecting()) {  // sec. 8.2.1
    stats_.last_detector = 0;
    return SyncEvent::kReset;
  }
  const auto th = thresholds();
  if (!th) return SyncEvent::kNone;
  const auto slope0 = slope_threshold(0, *th);
  if (!slope0) return SyncEvent::kNone;
  const double offset0 = offset_threshold(0, now_t, *slope0, *th);
  // Algorithm 5 (slopes) and Algorithm 6 (offsets now) for every window against E_0.
  // A reset moves both, and so does a frequency change in time; the test exceeded by
  // the larger factor names the upset.
  double worst = 1.0;
  SyncEvent event = SyncEvent::kNone;
  for (std::size_t i = 1; i < bank_.size(); ++i) {
    const auto slope_i = slope_threshold(i, *th);
    if (!slope_i) continue;
    const double offset_i = offset_threshold(i, now_t, *slope_i, *th);
    const MaxSepSolution& si = bank_[i].solver.solution();
    const double slope_ratio = std::fabs(si.slope - s0.slope) / (*slope_i + *slope0);
    const double offset_ratio =
        std::fabs(si.midline_at(now_t) - s0.midline_at(now_t)) / (offset_i + offset0);
    if (slope_ratio > worst) {
      worst = slope_ratio;
      event = SyncEvent::kSkewChange;
      stats_.last_detector = static_cast<int>(i);
    }
    if (offset_ratio > worst) {
      worst = offset_ratio;
      event = SyncEvent::kSmallReset;
      stats_.last_detector = static_cast<int>(i);
    }
  }
  return event;
}

void TicSyncPlus::restart_after_upset(SyncEvent cause) {
  // Rapid re-initialisation (sec. 8.2.3): after a reset the oscillators still run at
  // the old rates, so keep the previous slope until the new E_0 has either converged
  // past it or clearly disagrees with it. After a frequency change the old slope is
  // known wrong, by about the slope difference that revealed the change: it only
  // bridges until E_0 has enough exchanges to be judged, with that difference added to
  // its uncertainty. (The detecting window's own slope is no better a bridge: it often
  // straddles the upset, and an offset step taken for a frequency change gives it any
  // slope at all.)
  prior_skew_.reset();
  prior_until_judged_ = false;
  if (last_model_) {
    prior_skew_ = last_model_->skew;
    prior_skew_bound_ = last_skew_bound_;
    if (cause == SyncEvent::kSkewChange) {
      prior_until_judged_ = true;
      const int i = stats_.last_detector;
      const auto th = thresholds();
      if (th && i >= 1 && static_cast<std::size_t>(i) < bank_.size() &&
          bank_[static_cast<std::size_t>(i)].solver.has_solution() &&
          bank_[0].solver.has_solution()) {
        const double diff = std::fabs(bank_[static_cast<std::size_t>(i)].solver.solution().slope -
                                      bank_[0].solver.solution().slope);
        const auto th_i = slope_threshold(static_cast<std::size_t>(i), *th);
        prior_skew_bound_ += diff + th_i.value_or(std::numeric_limits<double>::infinity());
      } else {
        prior_skew_bound_ = std::numeric_limits<double>::infinity();
      }
    }
  }
  reset_bank();
  had_upset_ = true;
  since_upset_ = 0;
}

std::optional<double> TicSyncPlus::skew_bound() const {
  const MaxSepWindow& e0 = bank_[0];
  const auto w = delays_.model();
  if (!w || e0.n < 2 || e0.last_t <= e0.first_t) return std::nullopt;
  return maxsep_skew_error_bound_two_sided(e0.n, e0.span_s() / static_cast<double>(e0.n - 1), *w,
                                           opt_.bound_confidence);
}

std::optional<std::pair<ClockModel, ErrorBound>> TicSyncPlus::prior_model() const {
  // The lines of maximum separation for a given slope (Eq. 7.26): pushed apart until
  // they touch the hulls, with the estimate midway, anchored at the latest exchange.
  const double a = *prior_skew_;
  const MaxSepSolver& sv = bank_[0].solver;
  double beta1 = std::numeric_limits<double>::infinity();
  double beta2 = -std::numeric_limits<double>::infinity();
  const std::int64_t t_a = bank_[0].last_t;
  for (const HullPoint& p : sv.upper_bounds().vertices()) {
    beta1 = std::min(beta1, static_cast<double>(p.v) - a * static_cast<double>(p.t - t_a));
  }
  for (const HullPoint& p : sv.lower_bounds().vertices()) {
    beta2 = std::max(beta2, static_cast<double>(p.v) - a * static_cast<double>(p.t - t_a));
  }
  // tau at t_a (relative to the offset origin) is midway between the two lines.
  const ClockModel model = frame_.model_at(t_a, 0.5 * (beta1 + beta2), a);
  // If the true slope were exactly a, the true line would lie between the two lines
  // (every exchange brackets it), so the midway error is at most half their gap. A slope
  // error of up to prior_skew_bound_ moves each constraint by that times its distance from
  // t_a, at most the window's span.
  const double gap = beta1 - beta2;
  // No line of this slope passes between all of E_0's bounds: the data contradict the
  // prior (a frequency change taken for an offset step, say).
  if (!(gap >= 0)) return std::nullopt;
  ErrorBound b;
  const double eps = prior_skew_bound_;
  if (std::isfinite(gap) && std::isfinite(eps)) {
    b.available = true;
    b.confidence = opt_.bound_confidence;
    b.offset_ns = 0.5 * gap + eps * static_cast<double>(t_a - bank_[0].first_t);
    b.slope = eps;
    b.from = b.to = frame_.time_origin() + Duration(t_a);
  }
  return std::make_pair(model, b);
}

UpdateResult TicSyncPlus::update(const Exchange& e) {
  if (!validate(e).empty()) {
    ++stats_.rejected;
    return {UpdateStatus::kInvalid, SyncEvent::kNone};
  }
  // An exchange sent before the one that revealed the last upset (its reply was late)
  // may straddle that upset: it belongs to neither side.
  if (had_upset_ && e.client_send < restart_client_send_) {
    ++stats_.rejected;
    return {UpdateStatus::kOutOfOrder, SyncEvent::kNone};
  }
  auto pts = frame_.locate(e);
  SyncEvent event = SyncEvent::kNone;
  if (!pts) {
    // Readings more than 73 years from the reference: if that persists, the server
    // clock leapt; start again from here. (Steps of any realistic size, forwards or
    // back, make the hulls intersect instead: late points are inserted where they
    // belong.)
    if (++consecutive_out_of_range_ < opt_.out_of_range_limit) {
      ++stats_.rejected;
      return {UpdateStatus::kOutOfRange, SyncEvent::kNone};
    }
    ReferenceFrame fresh;
    fresh.set(e);
    const auto fresh_pts = fresh.points(e);
    if (!fresh_pts) {  // this exchange alone spans more than the hulls can hold
      ++stats_.rejected;
      return {UpdateStatus::kOutOfRange, SyncEvent::kNone};
    }
    restart_after_upset(SyncEvent::kReset);
    restart_client_send_ = e.client_send;
    frame_ = fresh;
    pts = fresh_pts;
    event = SyncEvent::kReset;
    ++stats_.resets;
    stats_.last_detector = -1;
  }
  consecutive_out_of_range_ = 0;
  ++stats_.exchanges;

  const std::size_t gated_before = delays_.tail_gated();
  const bool kept = delays_.add(e);
  const bool held = delays_.tail_gated() > gated_before;
  if (!kept) ++stats_.outliers;
  // Each window counts its "fast" exchanges, so that its thresholds widen when the
  // network slows (window_delay_scaling).
  bool fast = true;
  double delay_s = 0.5e-9 * static_cast<double>(std::max<std::int64_t>(0, e.round_trip().count()));
  const auto w = delays_.model();
  if (w && !held) {
    fast = delay_s <= w->location + w->scale;
    delay_s = std::min(delay_s, w->location + 3 * w->scale);
  } else if (w) {
    // Beyond the tail gate (a held or retransmitted packet, not a slower network: the
    // gate follows the median): like the fit, the scaling describes the body of the
    // delays. Counted, the 20 % of held packets on the live path raised every
    // threshold by a third.
    delay_s = std::numeric_limits<double>::quiet_NaN();
  } else {
    // Before the first fit there is nothing to score the delay against. Counted as it
    // is, one held packet (a reply 100 ms late) among the first exchanges would stay in
    // E_0's mean for good and inflate its thresholds long after (it slowed the detection
    // of frequency changes 2-3x on the live path).
    delay_s = std::numeric_limits<double>::quiet_NaN();
  }
  update_bank(*pts, fast, delay_s);
  if (event == SyncEvent::kNone) {
    event = detect_upsets(bank_[0].last_t);
    if (event != SyncEvent::kNone) {
      if (event == SyncEvent::kReset) ++stats_.resets;
      if (event == SyncEvent::kSkewChange) ++stats_.skew_changes;
      if (event == SyncEvent::kSmallReset) ++stats_.small_resets;
      restart_after_upset(event);
      restart_client_send_ = e.client_send;
      // A held exchange (beyond the tail gate) that revealed a frequency change or a small
      // step would found the new bank on a corridor 100 ms wide; the old line is still
      // within the small upset at this instant, so it is kept until the next exchange.
      if (!(held && event != SyncEvent::kReset)) {
        for (MaxSepWindow& m : bank_) m.add(*pts, fast, delay_s);
      }
    }
  }
  ++since_upset_;

  const MaxSepWindow& e0 = bank_[0];
  const auto bound = skew_bound();
  // E_0's own slope is judged only once it has half of the smallest window, as in the
  // upset tests (slope_threshold): a handful of exchanges, one of them held, can give
  // any slope at all while the error model, which assumes modelled delays, calls it good.
  const bool e0_judged = e0.n >= std::max<std::size_t>(3, opt_.min_window / 2);
  if (prior_skew_ && e0.solver.has_solution() && e0_judged) {
    if (prior_until_judged_) {
      prior_skew_.reset();
    } else if (bound) {
      const double disagreement = std::fabs(e0.solver.solution().slope - *prior_skew_);
      if (*bound < disagreement || *bound < prior_skew_bound_) prior_skew_.reset();
    }
  }
  prior_bound_.reset();
  std::optional<std::pair<ClockModel, ErrorBound>> prior;
  if (prior_skew_ && e0.n == 0) {
    // Only just restarted, without this exchange: the previous line stands, unbounded.
    prior_bound_ = ErrorBound{};
    if (event == SyncEvent::kNone && !kept) event = SyncEvent::kOutlier;
    return {UpdateStatus::kAccepted, event};
  }
  if (prior_skew_) {
    prior = prior_model();
    if (!prior) prior_skew_.reset();
  }
  if (prior) {
    last_model_ = prior->first;
    prior_bound_ = prior->second;
  } else if (e0.solver.has_solution()) {
    last_model_ = midline_model(frame_, e0.solver.solution());
    last_skew_bound_ = bound.value_or(std::numeric_limits<double>::infinity());
  } else {
    last_model_.reset();
  }
  if (event == SyncEvent::kNone && !kept) event = SyncEvent::kOutlier;
  return {UpdateStatus::kAccepted, event};
}

std::optional<ClockModel> TicSyncPlus::model() const { return last_model_; }

ErrorBound TicSyncPlus::error_bound() const {
  if (prior_bound_) return *prior_bound_;
  return window_error_bound(bank_[0], frame_, delays_, opt_.bound_confidence, opt_.path_asymmetry);
}

SyncStatus TicSyncPlus::status() const {
  if (!model()) return SyncStatus::kUnsynchronised;
  if (had_upset_ && since_upset_ < opt_.min_window) return SyncStatus::kUpsetRecovering;
  const ErrorBound b = error_bound();
  const ServerTime latest = frame_.time_origin() + Duration(bank_[0].last_t);
  if (!b.available || b.at(latest) > opt_.synchronised_bound_ns) return SyncStatus::kConverging;
  return SyncStatus::kSynchronised;
}

}  // namespace chronoscan::sync
